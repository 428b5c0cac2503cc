//! The rule checker every section of the scenario's rules writes into: each rule names its
//! field's path and what it expected, and the limits shared by several sections.

use std::collections::HashMap;

use nalgebra::Vector2;

use crate::error::FieldError;
use crate::motion::fillet_tangent;
use crate::scenario::{Pose2, Profile, Shape, Trajectory};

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
pub(super) fn num(v: f32) -> String {
    dsgrid_io::num::found32(v)
}

/// A time or other f64 as a message prints it: `1e308`, not 309 digits; `1.9`, not
/// `1.9000000000000001`.
pub(super) fn num64(v: f64) -> String {
    let r = if v.is_finite() && v.abs() < 1e9 {
        (v * 1e6).round() / 1e6
    } else {
        v
    };
    dsgrid_io::num::readable(r)
}

pub(super) struct Checker {
    pub(super) errors: Vec<FieldError>,
}

impl Checker {
    pub(super) fn fail(&mut self, path: impl Into<String>, rule: impl Into<String>) {
        self.errors.push(FieldError {
            path: path.into(),
            rule: rule.into(),
        });
    }

    /// A scenario time: finite and within a day of t = 0.
    pub(super) fn time(&mut self, path: &str, t: f64) -> bool {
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

    pub(super) fn finite(&mut self, path: &str, v: f32, bound: f32) -> bool {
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

    pub(super) fn coord(&mut self, path: &str, v: f32) -> bool {
        self.finite(path, v, MAX_COORDINATE_M)
    }

    pub(super) fn point(&mut self, path: &str, p: [f32; 3]) -> bool {
        ["x", "y", "z"].iter().zip(p).fold(true, |ok, (axis, v)| {
            self.coord(&format!("{path}.{axis}"), v) && ok
        })
    }

    pub(super) fn positive(&mut self, path: &str, v: f32, bound: f32) -> bool {
        if !self.finite(path, v, bound) {
            return false;
        }
        if v <= 0.0 {
            self.fail(path, format!("expected a size > 0, found {}", num(v)));
            return false;
        }
        true
    }

    pub(super) fn range(&mut self, path: &str, v: f32, lo: f32, hi: f32, what: &str) -> bool {
        if !(v.is_finite() && v >= lo && v <= hi) {
            self.fail(path, format!("expected {what}, found {}", num(v)));
            return false;
        }
        true
    }

    /// A surface reflectivity: 0–1 diffuse, up to 2.55 retroreflective.
    pub(super) fn reflectivity(&mut self, path: &str, v: f32) -> bool {
        self.range(
            path,
            v,
            0.0,
            2.55,
            "a reflectivity in [0, 2.55] (0–1 diffuse, above 1 a retroreflector)",
        )
    }

    /// The ground model's fields.
    pub(super) fn ground(&mut self, path: &str, g: &crate::scenario::Ground) -> bool {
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

    pub(super) fn shape(&mut self, path: &str, shape: &Shape) -> bool {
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

    pub(super) fn pose2(&mut self, path: &str, p: &Pose2) -> bool {
        let a = self.coord(&format!("{path}.x"), p.x);
        let b = self.coord(&format!("{path}.y"), p.y);
        let c = self.finite(&format!("{path}.yaw"), p.yaw, 1.0e4);
        a && b && c
    }

    pub(super) fn speed(&mut self, path: &str, v: f32) -> bool {
        self.range(
            path,
            v,
            f32::MIN_POSITIVE,
            MAX_SPEED_MPS,
            &format!("a speed in (0, {MAX_SPEED_MPS}] m/s"),
        )
    }

    pub(super) fn profile(&mut self, path: &str, p: &Profile) -> bool {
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

    pub(super) fn trajectory(&mut self, path: &str, t: &Trajectory) -> bool {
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

    pub(super) fn names<'a>(&mut self, items: impl Iterator<Item = (String, &'a str)>) {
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
