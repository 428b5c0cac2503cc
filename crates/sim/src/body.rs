//! Body attitude from a suspension model (`Attitude::Suspension`).
//!
//! **The concept.** A car body rolls and pitches on its springs: in a turn the lateral
//! acceleration a_lat = v·ω rolls it outwards, when it speeds up the longitudinal
//! acceleration a_long = dv/dt squats it nose-up, when it brakes it dives. Each angle follows
//! its steady-state value K·a through a damped second-order lag,
//! φ'' + 2ζω₀φ' + ω₀²φ = ω₀²·K·a(t),
//! so a step in a(t) — entering a circular arc — rolls the body within a few tenths of a
//! second instead of between two frames. The accelerations are clamped to
//! ±[`MAX_ACCELERATION`], so a trajectory's idealised jump in speed (full speed from
//! standstill) pitches the body as a short 1 g pulse would. On top rides a vibration: per axis a sum of
//! [`VIBRATION_TONES`] sines with seeded frequencies uniform in the stated band and seeded
//! phases, scaled to the stated RMS.
//!
//! **How.** The lag is integrated once, when the simulator is built, by the classical
//! Runge–Kutta method at [`STEP_S`] over the run (from rest at the first time's steady
//! state), and read by linear interpolation; the vibration is evaluated in closed form. Both
//! depend only on the scenario and its seed, so frames can be simulated in any order.

use std::f64::consts::TAU;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::motion::Motion;
use crate::scenario::Suspension;

/// Integration step of the lag, seconds (100 Hz: 60 steps per period of a 1.5 Hz body).
pub const STEP_S: f64 = 0.01;

/// Largest acceleration the body feels, m/s² (1 g): a trajectory's idealised steps in
/// speed (a start from standstill at full speed) would be infinite accelerations; a tyre
/// transmits at most about this much.
pub const MAX_ACCELERATION: f64 = 9.81;

/// Sines per axis of the vibration.
pub const VIBRATION_TONES: usize = 16;

/// Stream tag of the vibration's frequencies and phases.
const STREAM_VIBRATION: u64 = 4;

/// One axis's vibration: (amplitude rad, angular frequency rad/s, phase rad) per tone.
type Tones = Vec<(f64, f64, f64)>;

/// Roll and pitch of the body over a run.
#[derive(Debug, Clone)]
pub struct BodyMotion {
    start: f64,
    /// (roll, pitch) in radians at start + k·STEP_S.
    samples: Vec<[f32; 2]>,
    tones: [Tones; 2],
}

impl BodyMotion {
    /// Integrates the suspension of `ego` from `start` to `end` (seconds); `seed` draws the
    /// vibration.
    pub fn new(s: &Suspension, ego: &Motion, start: f64, end: f64, seed: u64) -> BodyMotion {
        let w0 = TAU * f64::from(s.frequency_hz);
        let zeta = f64::from(s.damping);
        let (k_roll, k_pitch) = (
            f64::from(s.roll_gain).to_radians(),
            f64::from(s.pitch_gain).to_radians(),
        );
        // Steady-state angles at time t: roll outwards in a turn (left turn: left side up,
        // positive roll); nose up when speeding up (negative pitch, REP-103).
        let target = |t: f64| -> [f64; 2] {
            let state = ego.state(t);
            let h = 0.5 * STEP_S;
            let dv = (ego.state(t + h).velocity.norm() - ego.state(t - h).velocity.norm()) / STEP_S;
            let a = |v: f64| v.clamp(-MAX_ACCELERATION, MAX_ACCELERATION);
            [k_roll * a(state.lateral_acceleration()), -k_pitch * a(dv)]
        };
        let accel = |t: f64, x: [f64; 2], v: [f64; 2]| -> [f64; 2] {
            let u = target(t);
            [0, 1].map(|i| w0 * w0 * (u[i] - x[i]) - 2.0 * zeta * w0 * v[i])
        };
        let steps = ((end - start) / STEP_S).ceil().max(0.0) as usize + 2;
        let mut samples = Vec::with_capacity(steps);
        // At rest in the steady state of the first time's turn, level in pitch (a drive that
        // starts at full speed squats from level, as its 1 g start pulse says).
        let first = [
            k_roll
                * ego
                    .state(start)
                    .lateral_acceleration()
                    .clamp(-MAX_ACCELERATION, MAX_ACCELERATION),
            0.0,
        ];
        let (mut x, mut v) = (first, [0.0; 2]);
        for k in 0..steps {
            samples.push(x.map(|a| a as f32));
            // Classical RK4 on (x, v).
            let t = start + k as f64 * STEP_S;
            let h = STEP_S;
            let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
            let a1 = accel(t, x, v);
            let (x2, v2) = (add(x, v, h / 2.0), add(v, a1, h / 2.0));
            let a2 = accel(t + h / 2.0, x2, v2);
            let (x3, v3) = (add(x, v2, h / 2.0), add(v, a2, h / 2.0));
            let a3 = accel(t + h / 2.0, x3, v3);
            let (x4, v4) = (add(x, v3, h), add(v, a3, h));
            let a4 = accel(t + h, x4, v4);
            x = [0, 1].map(|i| x[i] + h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]));
            v = [0, 1].map(|i| v[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]));
        }
        let tones = match &s.vibration {
            None => [Vec::new(), Vec::new()],
            Some(vib) => {
                let mut rng =
                    ChaCha8Rng::seed_from_u64(dsgrid_io::seed::stream(seed, &[STREAM_VIBRATION]));
                // Each sine of amplitude A has RMS A/√2: N of them, A = rms·√(2/N).
                let a = f64::from(vib.rms_deg).to_radians() * (2.0 / VIBRATION_TONES as f64).sqrt();
                let (lo, hi) = (f64::from(vib.band_hz[0]), f64::from(vib.band_hz[1]));
                let mut axis = || -> Tones {
                    (0..VIBRATION_TONES)
                        .map(|_| {
                            let f = if hi > lo {
                                rng.random_range(lo..hi)
                            } else {
                                lo
                            };
                            (a, TAU * f, rng.random_range(0.0..TAU))
                        })
                        .collect()
                };
                [axis(), axis()]
            }
        };
        BodyMotion {
            start,
            samples,
            tones,
        }
    }

    /// (roll, pitch) in radians at time `t` (held at the ends outside the run).
    pub fn at(&self, t: f64) -> (f64, f64) {
        let (r, p) = self.lag(t);
        let vib = |i: usize| -> f64 {
            self.tones[i]
                .iter()
                .map(|&(amp, w, phase)| amp * (w * t + phase).sin())
                .sum()
        };
        (r + vib(0), p + vib(1))
    }

    /// [`BodyMotion::at`] at the `n` times `t0 + k·dt`, the vibration's sines advanced by
    /// rotation from one time to the next (one sine and cosine per tone, not per time: a
    /// frame's firing columns are evenly spaced).
    pub fn at_times(&self, t0: f64, dt: f64, n: usize) -> Vec<(f64, f64)> {
        let mut out: Vec<(f64, f64)> = (0..n).map(|k| self.lag(t0 + k as f64 * dt)).collect();
        for (axis, tones) in self.tones.iter().enumerate() {
            for &(amp, w, phase) in tones {
                let (mut s, mut c) = (w * t0 + phase).sin_cos();
                let (sd, cd) = (w * dt).sin_cos();
                for o in out.iter_mut() {
                    let v = amp * s;
                    if axis == 0 {
                        o.0 += v;
                    } else {
                        o.1 += v;
                    }
                    (s, c) = (s * cd + c * sd, c * cd - s * sd);
                }
            }
        }
        out
    }

    /// The lag's (roll, pitch) at `t`, interpolated.
    fn lag(&self, t: f64) -> (f64, f64) {
        let u = ((t - self.start) / STEP_S).max(0.0);
        let k = (u as usize).min(self.samples.len().saturating_sub(2));
        let f = (u - k as f64).clamp(0.0, 1.0);
        let (a, b) = (self.samples[k], self.samples[k + 1]);
        let lerp = |i: usize| f64::from(a[i]) + f * f64::from(b[i] - a[i]);
        (lerp(0), lerp(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Pose2, Profile, Trajectory, Vibration, Waypoint};

    fn suspension(vibration: Option<Vibration>) -> Suspension {
        Suspension {
            roll_gain: 0.4,
            pitch_gain: 0.25,
            frequency_hz: 1.5,
            damping: 0.5,
            vibration,
        }
    }

    #[test]
    fn entering_an_arc_rolls_the_body_as_a_damped_second_order_step() {
        // Under way at 5 m/s since t = −5 s; at t = 0 10 m before a left arc of radius 10 m:
        // a_lat steps from 0 to v²/R = 2.5 m/s² at t = 2 s.
        let ego = Motion::new(&Trajectory::Waypoints {
            points: vec![
                Waypoint {
                    x: -25.0,
                    y: 0.0,
                    speed: None,
                },
                Waypoint {
                    x: 20.0,
                    y: 0.0,
                    speed: None,
                },
                Waypoint {
                    x: 20.0,
                    y: 40.0,
                    speed: None,
                },
            ],
            speed: 5.0,
            turn_radius: 10.0,
            depart: -5.0,
        });
        let s = suspension(None);
        let body = BodyMotion::new(&s, &ego, 0.0, 4.5, 0);
        let final_roll = 0.4f64.to_radians() * 2.5;
        let (w0, z) = (TAU * 1.5, 0.5f64);
        let wd = w0 * (1.0 - z * z).sqrt();
        for k in 0..40 {
            let t = 0.05 * f64::from(k);
            let expected = if t <= 2.0 {
                0.0
            } else {
                let u = t - 2.0;
                final_roll
                    * (1.0
                        - (-z * w0 * u).exp()
                            * ((wd * u).cos() + z / (1.0 - z * z).sqrt() * (wd * u).sin()))
            };
            let (roll, pitch) = body.at(t);
            // The step is sampled at 10 ms: within a step's worth of the response.
            assert!(
                (roll - expected).abs() < 2e-3 * final_roll.max(1e-3) + 3e-4,
                "t {t}: {roll} vs {expected}"
            );
            assert!(pitch.abs() < 1e-9, "constant speed: no pitch ({pitch})");
        }
        // It overshoots (ζ = 0.5: 16 %) and settles.
        let peak = (0..300)
            .map(|k| body.at(2.0 + 0.005 * f64::from(k)).0)
            .fold(0.0, f64::max);
        assert!(
            (peak / final_roll - 1.163).abs() < 0.01,
            "{}",
            peak / final_roll
        );
        assert!((body.at(4.5).0 / final_roll - 1.0).abs() < 0.02);
    }

    #[test]
    fn speeding_up_squats_and_vibration_has_its_rms() {
        // vx = 5 + 2 sin(2π t / 20): slow enough that the pitch follows −K·dv/dt.
        let ego = Motion::new(&Trajectory::Velocity {
            start: Pose2::default(),
            vx: Profile::Sine {
                amplitude: 2.0,
                period: 20.0,
                phase: 0.0,
                offset: 5.0,
            },
            vy: Profile::Constant(0.0),
            face_motion: false,
        });
        let body = BodyMotion::new(&suspension(None), &ego, 0.0, 30.0, 0);
        for t in [5.0, 10.0, 12.5, 20.0, 27.0] {
            let dv = 2.0 * TAU / 20.0 * (TAU * t / 20.0).cos();
            let expected = -0.25f64.to_radians() * dv;
            let (roll, pitch) = body.at(t);
            // The lag's phase at this slow input, 2ζω/ω₀ = 0.033 rad, is within 5 % of the
            // pitch's amplitude K·0.63 m/s².
            let amplitude = 0.25f64.to_radians() * 2.0 * TAU / 20.0;
            assert!(
                (pitch - expected).abs() < 0.05 * amplitude,
                "t {t}: {pitch} vs {expected}"
            );
            assert!(roll.abs() < 1e-12);
        }
        // Vibration: the stated RMS on both axes, from the seed.
        let vib = Some(Vibration {
            rms_deg: 0.05,
            band_hz: [8.0, 20.0],
        });
        let shaken = BodyMotion::new(&suspension(vib), &ego, 0.0, 30.0, 9);
        let (mut r2, mut p2) = (0.0, 0.0);
        let n = 20_000;
        for k in 0..n {
            let t = 30.0 * f64::from(k) / f64::from(n);
            let (r, p) = shaken.at(t);
            let (r0, p0) = body.at(t);
            r2 += (r - r0).powi(2);
            p2 += (p - p0).powi(2);
        }
        for ms in [r2, p2] {
            let rms = (ms / f64::from(n)).sqrt().to_degrees();
            assert!((rms / 0.05 - 1.0).abs() < 0.2, "{rms}");
        }
        // The series of a frame's columns is the same as pointwise.
        let series = shaken.at_times(3.2, 55.296e-6, 1809);
        for (k, v) in series.iter().enumerate().step_by(101) {
            let (r, p) = shaken.at(3.2 + k as f64 * 55.296e-6);
            assert!((v.0 - r).abs() < 1e-12 && (v.1 - p).abs() < 1e-12, "{k}");
        }
        let again = BodyMotion::new(&suspension(vib), &ego, 0.0, 30.0, 9);
        assert_eq!(again.at(7.3), shaken.at(7.3));
        assert_ne!(
            BodyMotion::new(&suspension(vib), &ego, 0.0, 30.0, 10).at(7.3),
            shaken.at(7.3)
        );
    }
}
