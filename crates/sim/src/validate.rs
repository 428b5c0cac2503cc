//! Semantic rules of a scenario, checked once when it is loaded.
//!
//! Every violation is reported with its field path (`sensors[1].rotation_hz`) and the rule;
//! all violations are collected, not just the first. Numbers must be finite and inside
//! physically sensible bounds, so nothing downstream can overflow into infinities or NaN.

use std::collections::HashMap;

use nalgebra::{Point3, Vector2};

use crate::error::FieldError;
use crate::motion::fillet_tangent;
use crate::scenario::{Attitude, Intensity, Pose2, Profile, Scenario, Shape, Trajectory};
use crate::simulator::Simulator;

/// Largest coordinate magnitude accepted, metres.
pub const MAX_COORDINATE_M: f32 = 1.0e5;
/// Largest object size accepted, metres.
pub const MAX_SIZE_M: f32 = 1.0e4;
/// Largest speed accepted, m/s.
pub const MAX_SPEED_MPS: f32 = 100.0;
/// Longest scenario accepted, seconds (one day).
pub const MAX_DURATION_S: f64 = 86_400.0;

/// A number as a message prints it (`1e20`, not 21 digits; an infinity with the reason:
/// every scenario number is single precision, where `1e308` reads as infinite).
fn num(v: f32) -> String {
    dsgrid_io::num::found32(v)
}

/// A time or other f64 as a message prints it: `1e308`, not 309 digits; `1.9`, not
/// `1.9000000000000001`.
fn num64(v: f64) -> String {
    let r = if v.is_finite() && v.abs() < 1e9 {
        (v * 1e6).round() / 1e6
    } else {
        v
    };
    dsgrid_io::num::readable(r)
}

struct Checker {
    errors: Vec<FieldError>,
}

impl Checker {
    fn fail(&mut self, path: impl Into<String>, rule: impl Into<String>) {
        self.errors.push(FieldError {
            path: path.into(),
            rule: rule.into(),
        });
    }

    /// A scenario time: finite and within a day of t = 0.
    fn time(&mut self, path: &str, t: f64) -> bool {
        let ok = t.is_finite() && t.abs() <= MAX_DURATION_S;
        if !ok {
            self.fail(
                path,
                format!(
                    "expected a time within ±{} s (a day) of t = 0, found {}",
                    num64(MAX_DURATION_S),
                    num64(t)
                ),
            );
        }
        ok
    }

    fn finite(&mut self, path: &str, v: f32, bound: f32) -> bool {
        if v.is_infinite() {
            self.fail(
                path,
                format!(
                    "expected a finite number of magnitude at most {}, found {}",
                    num(bound),
                    num(v)
                ),
            );
            false
        } else if !v.is_finite() {
            self.fail(path, format!("expected a finite number, found {}", num(v)));
            false
        } else if v.abs() > bound {
            self.fail(
                path,
                format!(
                    "expected a magnitude of at most {}, found {}",
                    num(bound),
                    num(v)
                ),
            );
            false
        } else {
            true
        }
    }

    fn coord(&mut self, path: &str, v: f32) -> bool {
        self.finite(path, v, MAX_COORDINATE_M)
    }

    fn point(&mut self, path: &str, p: [f32; 3]) -> bool {
        ["x", "y", "z"].iter().zip(p).fold(true, |ok, (axis, v)| {
            self.coord(&format!("{path}.{axis}"), v) && ok
        })
    }

    fn positive(&mut self, path: &str, v: f32, bound: f32) -> bool {
        if !self.finite(path, v, bound) {
            return false;
        }
        if v <= 0.0 {
            self.fail(path, format!("expected a size > 0, found {}", num(v)));
            return false;
        }
        true
    }

    fn range(&mut self, path: &str, v: f32, lo: f32, hi: f32, what: &str) -> bool {
        if !(v.is_finite() && v >= lo && v <= hi) {
            self.fail(path, format!("expected {what}, found {}", num(v)));
            return false;
        }
        true
    }

    /// A surface reflectivity: 0–1 diffuse, up to 2.55 retroreflective.
    fn reflectivity(&mut self, path: &str, v: f32) -> bool {
        self.range(
            path,
            v,
            0.0,
            2.55,
            "a reflectivity in [0, 2.55] (0–1 diffuse, above 1 a retroreflector)",
        )
    }

    /// The ground model's fields.
    fn ground(&mut self, path: &str, g: &crate::scenario::Ground) -> bool {
        let mut ok = true;
        for (axis, v) in ["0", "1"].iter().zip(g.slope) {
            ok &= self.range(
                &format!("{path}.slope.{axis}"),
                v,
                -0.3,
                0.3,
                "a slope within ±0.3 (rise per metre)",
            );
        }
        if let Some(cb) = &g.camber {
            let p = format!("{path}.camber");
            ok &= self.coord(&format!("{p}.center.0"), cb.center[0]);
            ok &= self.coord(&format!("{p}.center.1"), cb.center[1]);
            ok &= self.finite(&format!("{p}.heading"), cb.heading, 360.0);
            ok &= self.range(
                &format!("{p}.slope"),
                cb.slope,
                0.0,
                0.2,
                "a cross slope in [0, 0.2]",
            );
            ok &= self.positive(&format!("{p}.half_width"), cb.half_width, 1000.0);
        }
        if let Some(r) = &g.relief {
            let p = format!("{path}.relief");
            ok &= self.range(
                &format!("{p}.rms"),
                r.rms,
                0.0,
                0.5,
                "an RMS height in [0, 0.5] m",
            );
            ok &= self.range(
                &format!("{p}.wavelength"),
                r.wavelength,
                0.05,
                1000.0,
                "a wavelength in [0.05, 1000] m",
            );
            if !(1..=8).contains(&r.octaves) {
                self.fail(
                    format!("{p}.octaves"),
                    format!("expected a count in 1..=8, found {}", r.octaves),
                );
                ok = false;
            }
        }
        for (i, cb) in g.curbs.iter().enumerate() {
            let p = format!("{path}.curbs[{i}]");
            for (name, pt) in [("from", cb.from), ("to", cb.to)] {
                ok &= self.coord(&format!("{p}.{name}.0"), pt[0]);
                ok &= self.coord(&format!("{p}.{name}.1"), pt[1]);
            }
            ok &= self.range(
                &format!("{p}.height"),
                cb.height,
                0.01,
                1.0,
                "a height in [0.01, 1] m",
            );
            ok &= self.range(
                &format!("{p}.width"),
                cb.width,
                0.01,
                5.0,
                "a width in [0.01, 5] m",
            );
            if ok && (cb.from[0] - cb.to[0]).hypot(cb.from[1] - cb.to[1]) < 0.01 {
                self.fail(
                    format!("{p}.to"),
                    "expected an end at least 1 cm from `from`",
                );
                ok = false;
            }
        }
        ok & self.reflectivity(&format!("{path}.reflectivity"), g.reflectivity)
    }

    fn shape(&mut self, path: &str, shape: &Shape) -> bool {
        match *shape {
            Shape::Box {
                center,
                half_extents,
                yaw,
            } => {
                let a = self.point(&format!("{path}.center"), center);
                let b = ["x", "y", "z"]
                    .iter()
                    .zip(half_extents)
                    .fold(true, |ok, (axis, v)| {
                        self.positive(&format!("{path}.half_extents.{axis}"), v, MAX_SIZE_M) && ok
                    });
                let c = self.finite(&format!("{path}.yaw"), yaw, 1.0e4);
                a && b && c
            }
            Shape::Cylinder {
                base,
                radius,
                height,
            }
            | Shape::Cone {
                base,
                radius,
                height,
            } => {
                let a = self.point(&format!("{path}.base"), base);
                let b = self.positive(&format!("{path}.radius"), radius, MAX_SIZE_M);
                let c = self.positive(&format!("{path}.height"), height, MAX_SIZE_M);
                a && b && c
            }
            Shape::Capsule { a, b, radius } => {
                let x = self.point(&format!("{path}.a"), a);
                let y = self.point(&format!("{path}.b"), b);
                let z = self.positive(&format!("{path}.radius"), radius, MAX_SIZE_M);
                x && y && z
            }
        }
    }

    fn pose2(&mut self, path: &str, p: &Pose2) -> bool {
        let a = self.coord(&format!("{path}.x"), p.x);
        let b = self.coord(&format!("{path}.y"), p.y);
        let c = self.finite(&format!("{path}.yaw"), p.yaw, 1.0e4);
        a && b && c
    }

    fn speed(&mut self, path: &str, v: f32) -> bool {
        self.range(
            path,
            v,
            f32::MIN_POSITIVE,
            MAX_SPEED_MPS,
            &format!("a speed in (0, {MAX_SPEED_MPS}] m/s"),
        )
    }

    fn profile(&mut self, path: &str, p: &Profile) -> bool {
        let speed = |c: &mut Checker, field: &str, v: f32| {
            c.range(
                &format!("{path}.{field}"),
                v,
                -MAX_SPEED_MPS,
                MAX_SPEED_MPS,
                &format!("a velocity within ±{MAX_SPEED_MPS} m/s"),
            )
        };
        match *p {
            Profile::Constant(v) => speed(self, "0", v),
            Profile::Sine {
                amplitude,
                period,
                phase,
                offset,
            }
            | Profile::Cosine {
                amplitude,
                period,
                phase,
                offset,
            } => {
                let a = speed(self, "amplitude", amplitude);
                let b = speed(self, "offset", offset);
                let c = self.range(
                    &format!("{path}.period"),
                    period,
                    1e-3,
                    1e6,
                    "a period in [0.001, 1e6] s",
                );
                let d = self.finite(&format!("{path}.phase"), phase, 1.0e4);
                a && b && c && d
            }
            Profile::Step { t0, before, after } => {
                let a = speed(self, "before", before);
                let b = speed(self, "after", after);
                let c = self.time(&format!("{path}.t0"), t0);
                a && b && c
            }
        }
    }

    fn trajectory(&mut self, path: &str, t: &Trajectory) -> bool {
        match t {
            Trajectory::Stationary(p) => self.pose2(&format!("{path}.0"), p),
            Trajectory::Waypoints {
                points,
                speed,
                turn_radius,
                depart,
            } => {
                let mut ok = self.speed(&format!("{path}.speed"), *speed);
                ok &= self.time(&format!("{path}.depart"), *depart);
                ok &= self.range(
                    &format!("{path}.turn_radius"),
                    *turn_radius,
                    0.0,
                    MAX_SIZE_M,
                    "a radius ≥ 0 m",
                );
                if points.len() < 2 {
                    self.fail(
                        format!("{path}.points"),
                        format!("expected at least 2 waypoints, found {}", points.len()),
                    );
                    return false;
                }
                for (i, w) in points.iter().enumerate() {
                    let p = format!("{path}.points[{i}]");
                    ok &= self.coord(&format!("{p}.x"), w.x);
                    ok &= self.coord(&format!("{p}.y"), w.y);
                    if let Some(s) = w.speed {
                        ok &= self.speed(&format!("{p}.speed"), s);
                    }
                }
                if !ok {
                    return false;
                }
                let v: Vec<Vector2<f64>> = points
                    .iter()
                    .map(|w| Vector2::new(f64::from(w.x), f64::from(w.y)))
                    .collect();
                for i in 1..v.len() {
                    if (v[i] - v[i - 1]).norm() < 1e-6 {
                        self.fail(
                            format!("{path}.points[{i}]"),
                            "expected a waypoint distinct from the previous one",
                        );
                        ok = false;
                    }
                }
                if !ok {
                    return false;
                }
                let r = f64::from(*turn_radius);
                if r > 0.0 {
                    for i in 1..v.len() - 1 {
                        let d_in = (v[i] - v[i - 1]).normalize();
                        let d_out = (v[i + 1] - v[i]).normalize();
                        if d_in.dot(&d_out) < -1.0 + 1e-9 {
                            self.fail(
                                format!("{path}.turn_radius"),
                                format!(
                                    "waypoint {i} turns the path straight back (180°): no arc of any radius rounds a reversal; set turn_radius to 0 (a sharp turn) or add a waypoint beside waypoint {i} to turn through"
                                ),
                            );
                            return false;
                        }
                    }
                }
                let cuts: Vec<f64> = (0..v.len())
                    .map(|i| {
                        if i == 0 || i == v.len() - 1 {
                            0.0
                        } else {
                            let d_in = (v[i] - v[i - 1]).normalize();
                            let d_out = (v[i + 1] - v[i]).normalize();
                            fillet_tangent(d_in, d_out, r).unwrap_or(0.0)
                        }
                    })
                    .collect();
                for i in 0..v.len() - 1 {
                    let leg = (v[i + 1] - v[i]).norm();
                    if cuts[i] + cuts[i + 1] > leg + 1e-9 {
                        self.fail(
                            format!("{path}.turn_radius"),
                            format!(
                                "the arcs rounding waypoints {i} and {} need {} m but the leg between them is {} m long: use a smaller radius or farther waypoints",
                                i + 1,
                                num64(cuts[i] + cuts[i + 1]),
                                num64(leg)
                            ),
                        );
                        return false;
                    }
                }
                true
            }
            Trajectory::Velocity { start, vx, vy, .. } => {
                let a = self.pose2(&format!("{path}.start"), start);
                let b = self.profile(&format!("{path}.vx"), vx);
                let c = self.profile(&format!("{path}.vy"), vy);
                a && b && c
            }
        }
    }

    fn names<'a>(&mut self, items: impl Iterator<Item = (String, &'a str)>) {
        let mut seen: HashMap<&str, String> = HashMap::new();
        for (path, name) in items {
            if name.trim().is_empty() {
                self.fail(path, "expected a non-empty name");
            } else if let Some(first) = seen.get(name) {
                self.fail(
                    path,
                    format!("duplicate name \"{name}\" (first used at {first})"),
                );
            } else {
                seen.insert(name, path);
            }
        }
    }
}

/// All rule violations of a parsed scenario (empty when it is valid).
pub fn validate(s: &Scenario) -> Vec<FieldError> {
    let mut c = Checker { errors: Vec::new() };
    // The scenario's name names its output folder, a sensor's its PCD files.
    if let Some(p) = dsgrid_io::name::problem(&s.name) {
        c.fail("name", p);
    }
    for (i, l) in s.sensors.iter().enumerate() {
        if let Some(p) = dsgrid_io::name::problem(&l.name) {
            c.fail(format!("sensors[{i}].name"), p);
        }
    }
    if !(s.duration.is_finite() && s.duration > 0.0 && s.duration <= MAX_DURATION_S) {
        c.fail(
            "duration",
            format!(
                "expected a duration in (0, {MAX_DURATION_S}] s, found {}",
                num64(s.duration)
            ),
        );
    }
    c.time("start_time", s.start_time);
    let ground_ok = c.coord("world.ground_height", s.world.ground_height)
        & c.ground("world.ground", &s.world.ground);
    let mut objects_ok = ground_ok;
    for (i, o) in s.world.objects.iter().enumerate() {
        objects_ok &= c.shape(&format!("world.objects[{i}].shape"), &o.shape);
        c.reflectivity(&format!("world.objects[{i}].reflectivity"), o.reflectivity);
    }
    let mut movers_ok = Vec::new();
    for (i, m) in s.movers.iter().enumerate() {
        let a = c.shape(&format!("movers[{i}].shape"), &m.shape);
        let b = c.trajectory(&format!("movers[{i}].trajectory"), &m.trajectory);
        c.reflectivity(&format!("movers[{i}].reflectivity"), m.reflectivity);
        movers_ok.push(a && b);
    }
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
    let mut sensors_ok = true;
    if s.sensors.is_empty() {
        c.fail("sensors", "expected at least one sensor");
    }
    for (i, l) in s.sensors.iter().enumerate() {
        let p = format!("sensors[{i}]");
        let mut ok = c.point(&format!("{p}.position"), l.position);
        if ok && l.position[2] <= 0.0 {
            c.fail(
                format!("{p}.position.z"),
                format!(
                    "a sensor must be above the ground: expected z > 0 m in base_link, found {}",
                    l.position[2]
                ),
            );
            ok = false;
        }
        for (field, v) in [("roll", l.roll), ("pitch", l.pitch), ("yaw", l.yaw)] {
            ok &= c.finite(&format!("{p}.{field}"), v, 360.0);
        }
        let rate_ok = c.range(
            &format!("{p}.rotation_hz"),
            l.rotation_hz,
            5.0,
            20.0,
            "a rotation rate in [5, 20] Hz (VLP-16)",
        );
        ok &= rate_ok;
        // Compared with the first sensor's only when both passed their own rule.
        let first = s.sensors[0].rotation_hz;
        let first_ok = (5.0..=20.0).contains(&first);
        if i > 0 && rate_ok && first_ok && l.rotation_hz != first {
            c.fail(
                format!("{p}.rotation_hz"),
                format!(
                    "all sensors share one rotation rate (a frame is one revolution): expected {}, found {}",
                    s.sensors[0].rotation_hz, l.rotation_hz
                ),
            );
        }
        ok &= c.range(
            &format!("{p}.range_noise_std"),
            l.range_noise_std,
            0.0,
            1.0,
            "a noise in [0, 1] m",
        );
        let min_ok = c.range(
            &format!("{p}.min_range"),
            l.min_range,
            0.0,
            100.0,
            "a range in [0, 100] m",
        );
        ok &= min_ok;
        let hi = crate::lidar::MAX_RANGE_M;
        let lo = if min_ok { l.min_range } else { 0.0 };
        if !(l.max_range.is_finite() && l.max_range > lo && l.max_range <= hi) {
            let bound = if min_ok {
                format!("min_range = {}", num(lo))
            } else {
                "0".into()
            };
            c.fail(
                format!("{p}.max_range"),
                format!(
                    "expected a range in ({bound}, {hi}] m, found {}",
                    num(l.max_range)
                ),
            );
            ok = false;
        }
        ok &= c.range(
            &format!("{p}.dropout"),
            l.dropout,
            0.0,
            0.999_999,
            "a probability in [0, 1)",
        );
        if let Intensity::Constant(v) = l.intensity {
            ok &= c.range(
                &format!("{p}.intensity.0"),
                v,
                0.0,
                255.0,
                "an intensity in [0, 255]",
            );
        }
        if let Some(e) = &l.errors {
            ok &= sensor_errors(&mut c, &format!("{p}.errors"), e);
        }
        sensors_ok &= ok;
    }
    c.names(
        s.world
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| (format!("world.objects[{i}].name"), o.name.as_str()))
            .chain(
                s.movers
                    .iter()
                    .enumerate()
                    .map(|(i, m)| (format!("movers[{i}].name"), m.name.as_str())),
            )
            .chain(
                s.sensors
                    .iter()
                    .enumerate()
                    .map(|(i, l)| (format!("sensors[{i}].name"), l.name.as_str())),
            ),
    );
    if c.errors.is_empty() && s.frame_count() == 0 {
        c.fail(
            "duration",
            format!(
                "expected at least one revolution ({} s), found {} s",
                1.0 / s.rotation_hz(),
                s.duration
            ),
        );
    }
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
    // Geometric rules need every number to be sane first: a field that failed its own
    // rule is not used by a later one.
    if c.errors.is_empty() && objects_ok {
        geometry(&mut c, s, &movers_ok, ego_ok && sensors_ok);
    }
    c.errors
}

/// Most times at which the geometric rules are checked: every frame of a shorter run,
/// this many evenly spaced frames (first and last included) of a longer one.
pub const GEOMETRY_SAMPLES: usize = 2_000;

/// The frame times the geometric rules look at.
fn sample_times(sim: &Simulator) -> Vec<f64> {
    let n = sim.frame_count();
    if n <= GEOMETRY_SAMPLES {
        (0..n).map(|k| sim.frame_time(k)).collect()
    } else {
        (0..GEOMETRY_SAMPLES)
            .map(|k| sim.frame_time(k * (n - 1) / (GEOMETRY_SAMPLES - 1)))
            .collect()
    }
}

/// Rules on where things are, checked at every frame (sampled, [`GEOMETRY_SAMPLES`]) of the
/// run, each reported once at the first time it breaks: a mover overlapping a static
/// object; a sensor (placed by the ego's full pose, its roll and pitch included) inside a
/// static object, inside a mover or below the ground; the ego's `base_link` (0.1 m above
/// the ground) inside a static object or a mover.
fn geometry(c: &mut Checker, s: &Scenario, movers_ok: &[bool], ego_ok: bool) {
    let sim = Simulator::new(s);
    let world = sim.scene();
    let ground = world.ground();
    let objects = &s.world.objects;
    let mut mover_hit = vec![false; s.movers.len()];
    let mut sensor_hit = vec![false; s.sensors.len()];
    let mut base_hit = false;
    for t in sample_times(&sim) {
        let movers = sim.movers_at(t);
        for (i, m) in s.movers.iter().enumerate() {
            if !movers_ok[i] || mover_hit[i] {
                continue;
            }
            if let Some(k) = world
                .objects()
                .iter()
                .position(|o| o.intersects(&movers[i]))
            {
                mover_hit[i] = true;
                c.fail(
                    format!("movers[{i}].trajectory"),
                    format!(
                        "mover \"{}\" overlaps static object \"{}\" (world.objects[{k}]) at t = {} s",
                        m.name, objects[k].name, num64(t)
                    ),
                );
            }
        }
        if !ego_ok {
            continue;
        }
        let ego = sim.ego_pose(t);
        let inside = |p: &Point3<f32>| -> Option<String> {
            if let Some(k) = world.objects().iter().position(|o| o.contains(p)) {
                return Some(format!(
                    "static object \"{}\" (world.objects[{k}])",
                    objects[k].name
                ));
            }
            let j = movers.iter().position(|m| m.contains(p))?;
            Some(format!("mover \"{}\" (movers[{j}])", s.movers[j].name))
        };
        for (i, l) in s.sensors.iter().enumerate() {
            if sensor_hit[i] {
                continue;
            }
            let p = ego * Point3::from(l.position.map(f64::from));
            let g = ground.height(p.x, p.y).0;
            if p.z <= g {
                sensor_hit[i] = true;
                c.fail(
                    format!("sensors[{i}].position"),
                    format!(
                        "the ego's roll and pitch put the sensor below the ground at t = {} s (z = {:.2} m, ground at {} m)",
                        num64(t), p.z, num64(g)
                    ),
                );
            } else if let Some(what) = inside(&p.cast::<f32>()) {
                sensor_hit[i] = true;
                c.fail(
                    format!("sensors[{i}].position"),
                    format!("the sensor is inside {what} at t = {} s", num64(t)),
                );
            }
        }
        if !base_hit {
            let base = ego.translation.vector;
            let p = Point3::new(base.x as f32, base.y as f32, (base.z + 0.1) as f32);
            if let Some(what) = inside(&p) {
                base_hit = true;
                c.fail(
                    "ego.trajectory",
                    format!("the ego drives through {what} at t = {} s", num64(t)),
                );
            }
        }
    }
}

/// The fields of a sensor's error model: each finite and within the bounds that keep a
/// simulated unit a plausible sensor.
fn sensor_errors(c: &mut Checker, p: &str, e: &crate::sensor_errors::SensorErrors) -> bool {
    let fields: [(&str, f32, f32, f32, &str); 16] = [
        (
            "laser_bias_m",
            e.laser_bias_m,
            0.0,
            1.0,
            "a bias spread in [0, 1] m",
        ),
        (
            "laser_gain",
            e.laser_gain,
            0.0,
            2.0,
            "a log-gain spread in [0, 2]",
        ),
        (
            "noise_per_m",
            e.noise_per_m,
            0.0,
            0.1,
            "a noise growth in [0, 0.1] m per m",
        ),
        (
            "incidence_noise",
            e.incidence_noise,
            0.0,
            10.0,
            "a factor in [0, 10]",
        ),
        (
            "pattern_m",
            e.pattern_m,
            0.0,
            1.0,
            "a pattern spread in [0, 1] m",
        ),
        (
            "pattern_scale_deg",
            e.pattern_scale_deg,
            0.01,
            90.0,
            "a correlation length in [0.01, 90]°",
        ),
        (
            "azimuth_error_deg",
            e.azimuth_error_deg,
            0.0,
            5.0,
            "an azimuth error in [0, 5]°",
        ),
        (
            "azimuth_error_scale_deg",
            e.azimuth_error_scale_deg,
            0.01,
            90.0,
            "a correlation length in [0.01, 90]°",
        ),
        (
            "azimuth_jitter_deg",
            e.azimuth_jitter_deg,
            0.0,
            1.0,
            "a jitter in [0, 1]°",
        ),
        (
            "detection_power",
            e.detection_power,
            0.0,
            1.0,
            "an echo power in [0, 1]",
        ),
        (
            "gain_range_m",
            e.gain_range_m,
            0.0,
            100.0,
            "a range in [0, 100] m",
        ),
        (
            "detection_spread",
            e.detection_spread,
            0.0,
            5.0,
            "a log-spread in [0, 5]",
        ),
        (
            "beam_divergence_mrad",
            e.beam_divergence_mrad,
            0.0,
            50.0,
            "a divergence in [0, 50] mrad",
        ),
        (
            "beam_aperture_m",
            e.beam_aperture_m,
            0.0,
            0.2,
            "an aperture in [0, 0.2] m",
        ),
        (
            "mixing_length_m",
            e.mixing_length_m,
            0.0,
            20.0,
            "a length in [0, 20] m",
        ),
        (
            "intensity_noise",
            e.intensity_noise,
            0.0,
            100.0,
            "a noise in [0, 100] reading units",
        ),
    ];
    let mut ok = true;
    for (name, v, lo, hi, what) in fields {
        ok &= c.range(&format!("{p}.{name}"), v, lo, hi, what);
    }
    ok
}
