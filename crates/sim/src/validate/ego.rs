//! The ego vehicle's rules: its trajectory, attitude and pose error; its wheelbase, track
//! and body (no sensor inside it).

use super::checker::{num, Checker};
use crate::scenario::{Attitude, Scenario};

/// The ego's trajectory, attitude and pose error; whether its trajectory passed.
pub(super) fn motion(c: &mut Checker, s: &Scenario) -> bool {
    let ego_ok = c.trajectory("ego.trajectory", &s.ego.trajectory);
    match s.ego.attitude {
        Attitude::Level => {}
        Attitude::Constant { roll, pitch } => {
            c.range("ego.attitude.roll", roll, -45.0, 45.0, "a roll within ±45°");
            c.range(
                "ego.attitude.pitch",
                pitch,
                -45.0,
                45.0,
                "a pitch within ±45°",
            );
        }
        Attitude::LateralAcceleration { gain, max } => {
            c.range(
                "ego.attitude.gain",
                gain,
                0.0,
                10.0,
                "a gain in [0, 10] °/(m/s²)",
            );
            c.range(
                "ego.attitude.max",
                max,
                1e-6,
                45.0,
                "a largest roll in (0, 45]°",
            );
        }
        Attitude::Suspension(sp) => {
            let p = "ego.attitude";
            c.range(
                &format!("{p}.roll_gain"),
                sp.roll_gain,
                0.0,
                5.0,
                "a gain in [0, 5] °/(m/s²)",
            );
            c.range(
                &format!("{p}.pitch_gain"),
                sp.pitch_gain,
                0.0,
                5.0,
                "a gain in [0, 5] °/(m/s²)",
            );
            c.range(
                &format!("{p}.frequency_hz"),
                sp.frequency_hz,
                0.3,
                10.0,
                "a frequency in [0.3, 10] Hz",
            );
            c.range(
                &format!("{p}.damping"),
                sp.damping,
                0.05,
                2.0,
                "a damping ratio in [0.05, 2]",
            );
            if let Some(v) = sp.vibration {
                c.range(
                    &format!("{p}.vibration.rms_deg"),
                    v.rms_deg,
                    0.0,
                    2.0,
                    "an RMS in [0, 2]°",
                );
                let [lo, hi] = v.band_hz;
                if c.range(
                    &format!("{p}.vibration.band_hz.0"),
                    lo,
                    1e-3,
                    200.0,
                    "a frequency in (0, 200] Hz",
                ) && c.range(
                    &format!("{p}.vibration.band_hz.1"),
                    hi,
                    1e-3,
                    200.0,
                    "a frequency in (0, 200] Hz",
                ) && hi < lo
                {
                    c.fail(
                        format!("{p}.vibration.band_hz"),
                        format!("expected low ≤ high, found ({}, {})", num(lo), num(hi)),
                    );
                }
            }
        }
    }
    if let Some((position_std, yaw_std)) = s.ego.pose_error.stds() {
        c.range(
            "ego.pose_error.position_std",
            position_std,
            0.0,
            100.0,
            "a standard deviation in [0, 100] m",
        );
        c.range(
            "ego.pose_error.yaw_std",
            yaw_std,
            0.0,
            180.0,
            "a standard deviation in [0, 180]°",
        );
    }
    ego_ok
}

/// The ego's wheelbase, track and body.
pub(super) fn vehicle(c: &mut Checker, s: &Scenario) {
    c.range(
        "ego.wheelbase",
        s.ego.wheelbase,
        0.5,
        10.0,
        "a wheelbase in [0.5, 10] m",
    );
    c.range("ego.track", s.ego.track, 0.5, 5.0, "a track in [0.5, 5] m");
    if let Some(body) = &s.ego.body {
        if c.shape("ego.body", body) && c.errors.is_empty() {
            let placed = crate::world::Placed::from_shape(body);
            for (i, l) in s.sensors.iter().enumerate() {
                let p = nalgebra::Point3::from(l.position);
                if placed.contains(&p) {
                    c.fail(
                        format!("sensors[{i}].position"),
                        "the sensor is inside the ego's body (ego.body): mount it on or above the body",
                    );
                }
            }
        }
    }
}
