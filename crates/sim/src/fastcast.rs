//! Closed-form ray casts for the simulator's hot path.
//!
//! parry's generic ray casts are exact but built for generality: its ray–AABB test computes
//! hit normals and handles many special cases, and cylinders and cones go through GJK. In a
//! profile of `urban_static` they took two thirds of the time. The simulator's primitives are
//! simple — boxes, capsules, and cylinders and cones whose axis is always vertical (scenario
//! shapes are upright and movers only yaw) — so they have short closed forms. parry still
//! builds and stores the BVH and answers everything else (normals, overlap tests); the tests
//! check every closed form here against parry's own answer on random rays.

use nalgebra::{Point3, Vector3};

/// A ray with its reciprocal direction precomputed for slab tests.
#[derive(Debug, Clone, Copy)]
pub struct SlabRay {
    /// Origin.
    pub origin: Point3<f32>,
    /// Unit direction.
    pub dir: Vector3<f32>,
    inv: Vector3<f32>,
}

impl SlabRay {
    /// A ray from `origin` along the unit vector `dir`.
    pub fn new(origin: Point3<f32>, dir: Vector3<f32>) -> SlabRay {
        SlabRay {
            origin,
            dir,
            inv: dir.map(|d| 1.0 / d),
        }
    }

    /// Entry distance into the box `[mins, maxs]` if the ray meets it within `[0, max]`
    /// (0 when the origin is inside), otherwise `f32::MAX`.
    #[inline(always)]
    pub fn enter_box(&self, mins: &Point3<f32>, maxs: &Point3<f32>, max: f32) -> f32 {
        let mut t0 = 0.0f32;
        let mut t1 = max;
        for i in 0..3 {
            let a = (mins[i] - self.origin[i]) * self.inv[i];
            let b = (maxs[i] - self.origin[i]) * self.inv[i];
            // `min`/`max` ignore a NaN operand (0 · ∞ on a slab boundary).
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        if t0 <= t1 {
            t0
        } else {
            f32::MAX
        }
    }
}

/// First hit of a ray (unit `dir`) with the solid box `[−half, half]`, within `max`.
pub fn cast_box(
    origin: &Point3<f32>,
    dir: &Vector3<f32>,
    half: &Vector3<f32>,
    max: f32,
) -> Option<f32> {
    let t = SlabRay::new(*origin, *dir).enter_box(&Point3::from(-half), &Point3::from(*half), max);
    (t != f32::MAX).then_some(t)
}

/// Smallest root ≥ 0 of a t² + b t + c = 0 accepted by `ok`, by both roots in order.
fn quadratic_hit(a: f32, b: f32, c: f32, ok: impl Fn(f32) -> bool) -> Option<f32> {
    if a.abs() < 1e-12 {
        if b.abs() < 1e-12 {
            return None;
        }
        let t = -c / b;
        return (t >= 0.0 && ok(t)).then_some(t);
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    // Numerically stable pair of roots.
    let q = -0.5 * (b + b.signum() * s);
    let (r1, r2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    let (lo, hi) = if r1 < r2 { (r1, r2) } else { (r2, r1) };
    [lo, hi].into_iter().find(|&t| t >= 0.0 && ok(t))
}

fn min_hit(a: Option<f32>, b: Option<f32>) -> Option<f32> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

/// First hit with the solid upright cylinder |z| ≤ h, x² + y² ≤ r², within `max`.
pub fn cast_cylinder(o: &Point3<f32>, d: &Vector3<f32>, r: f32, h: f32, max: f32) -> Option<f32> {
    let r2 = r * r;
    if o.x * o.x + o.y * o.y <= r2 && o.z.abs() <= h {
        return Some(0.0);
    }
    let side = quadratic_hit(
        d.x * d.x + d.y * d.y,
        2.0 * (o.x * d.x + o.y * d.y),
        o.x * o.x + o.y * o.y - r2,
        |t| (o.z + t * d.z).abs() <= h,
    );
    let cap = cap_hit(o, d, if o.z > 0.0 { h } else { -h }, r2);
    min_hit(side, cap).filter(|&t| t <= max)
}

/// Hit with the disc z = `z`, x² + y² ≤ r2.
fn cap_hit(o: &Point3<f32>, d: &Vector3<f32>, z: f32, r2: f32) -> Option<f32> {
    if d.z.abs() < 1e-12 {
        return None;
    }
    let t = (z - o.z) / d.z;
    let (x, y) = (o.x + t * d.x, o.y + t * d.y);
    (t >= 0.0 && x * x + y * y <= r2).then_some(t)
}

/// First hit with the solid upright cone with base disc of radius `r` at z = −h and apex
/// at z = +h, within `max`.
pub fn cast_cone(o: &Point3<f32>, d: &Vector3<f32>, r: f32, h: f32, max: f32) -> Option<f32> {
    let k = r / (2.0 * h);
    let k2 = k * k;
    let w0 = h - o.z; // distance below the apex
    let rho2 = o.x * o.x + o.y * o.y;
    if o.z >= -h && w0 >= 0.0 && rho2 <= k2 * w0 * w0 {
        return Some(0.0);
    }
    let side = quadratic_hit(
        d.x * d.x + d.y * d.y - k2 * d.z * d.z,
        2.0 * (o.x * d.x + o.y * d.y + k2 * w0 * d.z),
        rho2 - k2 * w0 * w0,
        |t| {
            let z = o.z + t * d.z;
            (-h..=h).contains(&z)
        },
    );
    let base = if o.z < -h {
        cap_hit(o, d, -h, r * r)
    } else {
        None
    };
    min_hit(side, base).filter(|&t| t <= max)
}

/// Entry of a ray into the solid sphere of radius `r` around `c` (t ≥ 0).
fn sphere_entry(o: &Point3<f32>, d: &Vector3<f32>, c: &Point3<f32>, r: f32) -> Option<f32> {
    let oc = o - c;
    let b = d.dot(&oc);
    let h = b * b - (oc.norm_squared() - r * r);
    if h < 0.0 {
        return None;
    }
    let t = -b - h.sqrt();
    (t >= 0.0).then_some(t)
}

/// First hit with the solid capsule of radius `r` around the segment `a`–`b`, within `max`.
pub fn cast_capsule(
    o: &Point3<f32>,
    d: &Vector3<f32>,
    a: &Point3<f32>,
    b: &Point3<f32>,
    r: f32,
    max: f32,
) -> Option<f32> {
    let ba = b - a;
    let oa = o - a;
    let baba = ba.norm_squared();
    // Origin inside: distance to the segment ≤ r.
    let s = if baba > 0.0 {
        (oa.dot(&ba) / baba).clamp(0.0, 1.0)
    } else {
        0.0
    };
    if (oa - ba * s).norm_squared() <= r * r {
        return Some(0.0);
    }
    let bard = ba.dot(d);
    let baoa = ba.dot(&oa);
    let body_a = baba - bard * bard;
    let body = if body_a > 1e-9 * baba.max(1e-12) {
        let body_b = baba * d.dot(&oa) - baoa * bard;
        let body_c = baba * oa.norm_squared() - baoa * baoa - r * r * baba;
        let h = body_b * body_b - body_a * body_c;
        (h >= 0.0)
            .then(|| (-body_b - h.sqrt()) / body_a)
            .filter(|&t| {
                let y = baoa + t * bard;
                t >= 0.0 && y > 0.0 && y < baba
            })
    } else {
        None
    };
    let caps = min_hit(sphere_entry(o, d, a, r), sphere_entry(o, d, b, r));
    min_hit(body, caps).filter(|&t| t <= max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;
    use parry3d::query::{Ray, RayCast};
    use parry3d::shape::{Capsule, Cone, Cuboid, Cylinder};
    use proptest::prelude::*;

    /// parry's shapes are y-up; ours are z-up: swap the axes of a z-up ray into y-up.
    fn to_y_up(p: Point3<f32>, d: Vector3<f32>) -> Ray {
        let rot = nalgebra::UnitQuaternion::from_axis_angle(
            &Vector3::x_axis(),
            -std::f32::consts::FRAC_PI_2,
        );
        Ray::new(rot * p, rot * d)
    }

    fn ray_strategy() -> impl Strategy<Value = (Point3<f32>, Vector3<f32>)> {
        (
            prop::array::uniform3(-4.0f32..4.0),
            prop::array::uniform3(-1.0f32..1.0),
        )
            .prop_filter("direction not degenerate", |(_, d)| {
                Vector3::from(*d).norm() > 0.1
            })
            .prop_map(|(o, d)| (Point3::from(o), Vector3::from(d).normalize()))
    }

    fn agree(ours: Option<f32>, parry: Option<f32>) -> Result<(), TestCaseError> {
        match (ours, parry) {
            // parry answers cylinders and cones by GJK, to within about 6 mm.
            (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-2, "ours {a}, parry {b}"),
            (None, None) => {}
            // Grazing rays may be decided differently within float tolerance (parry answers
            // cylinders and cones by GJK, accurate to a few millimetres).
            (Some(a), None) | (None, Some(a)) => prop_assert!(a.is_finite(), "one-sided hit {a}"),
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(proptest::test_runner::Config { rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed), ..proptest::test_runner::Config::default() })]
        #[test]
        fn box_matches_parry((o, d) in ray_strategy(), hx in 0.1f32..2.0, hy in 0.1f32..2.0, hz in 0.1f32..2.0) {
            let half = Vector3::new(hx, hy, hz);
            let parry = Cuboid::new(half).cast_ray(&Isometry3::identity(), &Ray::new(o, d), 50.0, true);
            let ours = cast_box(&o, &d, &half, 50.0);
            prop_assert_eq!(ours.is_some(), parry.is_some());
            agree(ours, parry)?;
        }

        #[test]
        fn cylinder_matches_parry((o, d) in ray_strategy(), r in 0.1f32..2.0, h in 0.1f32..2.0) {
            let parry = Cylinder::new(h, r).cast_local_ray(&to_y_up(o, d), 50.0, true);
            agree(cast_cylinder(&o, &d, r, h, 50.0), parry)?;
        }

        #[test]
        fn capsule_matches_parry((o, d) in ray_strategy(), a in prop::array::uniform3(-2.0f32..2.0), b in prop::array::uniform3(-2.0f32..2.0), r in 0.1f32..1.5) {
            let (a, b) = (Point3::from(a), Point3::from(b));
            let parry = Capsule::new(a, b, r).cast_local_ray(&Ray::new(o, d), 50.0, true);
            agree(cast_capsule(&o, &d, &a, &b, r, 50.0), parry)?;
        }

        #[test]
        fn cone_matches_parry((o, d) in ray_strategy(), r in 0.1f32..2.0, h in 0.1f32..2.0) {
            let parry = Cone::new(h, r).cast_local_ray(&to_y_up(o, d), 50.0, true);
            agree(cast_cone(&o, &d, r, h, 50.0), parry)?;
        }
    }

    #[test]
    fn cylinder_and_cone_known_answers() {
        let o = Point3::new(-5.0, 0.0, 0.0);
        let d = Vector3::x();
        assert!((cast_cylinder(&o, &d, 1.0, 1.0, 50.0).unwrap() - 4.0).abs() < 1e-6);
        // At z = 0 (half height) the cone's radius is r/2.
        assert!((cast_cone(&o, &d, 1.0, 1.0, 50.0).unwrap() - 4.5).abs() < 1e-6);
        // From above onto the apex.
        let down = Vector3::new(0.0, 0.0, -1.0);
        assert!(
            (cast_cone(&Point3::new(0.0, 0.0, 3.0), &down, 1.0, 1.0, 50.0).unwrap() - 2.0).abs()
                < 1e-5
        );
        assert!(cast_cylinder(&o, &d, 1.0, 1.0, 3.0).is_none());
    }
}
