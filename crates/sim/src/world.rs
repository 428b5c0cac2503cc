//! The scene geometry and its ray casts.
//!
//! Static objects become parry3d shapes indexed by one parry [`Bvh`] (built once, PLOC
//! strategy, which parry recommends for ray casting). The ground ([`crate::ground`]) is an
//! infinite plane intersected analytically — the most common hit costs a division — or, with
//! slope, crown or relief, a height field met by a bracketed Newton search; curbs are boxes
//! on it, tested directly. Movers are few; they
//! are placed at the query time and tested directly after an AABB check.
//!
//! Why parry and not rapier's query pipeline: a plain parry BVH measured several times faster
//! for the same scene and nothing in the simulator needs rigid-body dynamics — movers follow
//! prescribed trajectories — so rapier3d is not a dependency.

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::bounding_volume::Aabb;
use parry3d::partitioning::{Bvh, BvhBuildStrategy, BvhNode, TraversalAction};
pub use parry3d::query::Ray;
use parry3d::query::RayCast;
use parry3d::shape::{Capsule, Cone, Cuboid, Cylinder, Shape as ParryShape};

use crate::fastcast::{self, SlabRay};
use crate::ground::GroundSurface;
use crate::scenario::{self, Shape};

/// A parry primitive (static dispatch on the hot path).
#[derive(Debug, Clone, Copy)]
pub enum Solid {
    /// Box.
    Cuboid(Cuboid),
    /// Upright cylinder (parry's axis is y; rotated to z by the placement).
    Cylinder(Cylinder),
    /// Upright cone, apex up.
    Cone(Cone),
    /// Capsule around a segment.
    Capsule(Capsule),
}

impl Solid {
    /// The primitive as a parry trait object (for queries other than ray casts).
    pub fn as_parry(&self) -> &dyn ParryShape {
        match self {
            Solid::Cuboid(s) => s,
            Solid::Cylinder(s) => s,
            Solid::Cone(s) => s,
            Solid::Capsule(s) => s,
        }
    }

    /// Ray cast in the primitive's z-up frame (see [`Placed::zup`]), in closed form.
    fn cast_zup(&self, ray: &Ray, max: f32) -> Option<f32> {
        match self {
            Solid::Cuboid(s) => fastcast::cast_box(&ray.origin, &ray.dir, &s.half_extents, max),
            Solid::Cylinder(s) => {
                fastcast::cast_cylinder(&ray.origin, &ray.dir, s.radius, s.half_height, max)
            }
            Solid::Cone(s) => {
                fastcast::cast_cone(&ray.origin, &ray.dir, s.radius, s.half_height, max)
            }
            Solid::Capsule(s) => fastcast::cast_capsule(
                &ray.origin,
                &ray.dir,
                &s.segment.a,
                &s.segment.b,
                s.radius,
                max,
            ),
        }
    }

    /// Outward unit normal at a point `p` on the surface, in the z-up frame, in closed form
    /// (of the face, side, cap or sphere nearest to `p`).
    fn normal_zup(&self, p: &Point3<f32>) -> Vector3<f32> {
        let unit = |v: Vector3<f32>| v.try_normalize(1e-12).unwrap_or_else(Vector3::z);
        match self {
            Solid::Cuboid(s) => {
                let h = s.half_extents;
                let r = [p.x / h.x, p.y / h.y, p.z / h.z].map(f32::abs);
                let axis = if r[0] >= r[1] && r[0] >= r[2] {
                    0
                } else if r[1] >= r[2] {
                    1
                } else {
                    2
                };
                let mut n = Vector3::zeros();
                n[axis] = p[axis].signum();
                n
            }
            Solid::Cylinder(s) => {
                let rho = p.x.hypot(p.y);
                if s.half_height - p.z.abs() < s.radius - rho {
                    Vector3::new(0.0, 0.0, p.z.signum())
                } else {
                    unit(Vector3::new(p.x, p.y, 0.0))
                }
            }
            Solid::Cone(s) => {
                // Side ρ = k (h − z), apex at z = h, base disc at z = −h.
                let k = s.radius / (2.0 * s.half_height);
                let rho = p.x.hypot(p.y);
                let side = (rho - k * (s.half_height - p.z)).abs() / (1.0 + k * k).sqrt();
                if (p.z + s.half_height).abs() < side {
                    -Vector3::z()
                } else if rho < 1e-9 {
                    Vector3::z()
                } else {
                    unit(Vector3::new(p.x / rho, p.y / rho, k))
                }
            }
            Solid::Capsule(s) => {
                let (a, b) = (s.segment.a, s.segment.b);
                let ab = b - a;
                let u = ((p - a).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0);
                unit(p - (a + ab * u))
            }
        }
    }

    fn cast_local_normal(&self, ray: &Ray, max: f32) -> Option<(f32, Vector3<f32>)> {
        let hit = match self {
            Solid::Cuboid(s) => s.cast_local_ray_and_get_normal(ray, max, true),
            Solid::Cylinder(s) => s.cast_local_ray_and_get_normal(ray, max, true),
            Solid::Cone(s) => s.cast_local_ray_and_get_normal(ray, max, true),
            Solid::Capsule(s) => s.cast_local_ray_and_get_normal(ray, max, true),
        }?;
        Some((hit.time_of_impact, hit.normal))
    }
}

/// A primitive placed in some frame.
#[derive(Debug, Clone, Copy)]
pub struct Placed {
    /// The primitive in its own frame.
    pub solid: Solid,
    /// Pose of the primitive's frame.
    pub pose: Isometry3<f32>,
    /// Frame in which the primitive stands upright with z up (equal to `pose` except for
    /// cylinders and cones, whose parry frame is y-up).
    pub zup: Isometry3<f32>,
    /// Bounding box in the placing frame.
    pub aabb: Aabb,
    /// Reflectivity of the surface (see `scenario::Object::reflectivity`).
    pub reflectivity: f32,
}

fn yaw_rotation(deg: f32) -> UnitQuaternion<f32> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians())
}

/// Rotation taking parry's y axis to z.
fn y_to_z() -> UnitQuaternion<f32> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f32::consts::FRAC_PI_2)
}

fn p3(a: [f32; 3]) -> Point3<f32> {
    Point3::new(a[0], a[1], a[2])
}

impl Placed {
    /// Converts a scenario shape (validated: positive sizes) into a placed primitive.
    pub fn from_shape(shape: &Shape) -> Placed {
        let (solid, pose) = match *shape {
            Shape::Box {
                center,
                half_extents,
                yaw,
            } => (
                Solid::Cuboid(Cuboid::new(p3(half_extents).coords)),
                Isometry3::from_parts(p3(center).into(), yaw_rotation(yaw)),
            ),
            Shape::Cylinder {
                base,
                radius,
                height,
            } => (
                Solid::Cylinder(Cylinder::new(height / 2.0, radius)),
                upright(base, height),
            ),
            Shape::Cone {
                base,
                radius,
                height,
            } => (
                Solid::Cone(Cone::new(height / 2.0, radius)),
                upright(base, height),
            ),
            Shape::Capsule { a, b, radius } => (
                Solid::Capsule(Capsule::new(p3(a), p3(b), radius)),
                Isometry3::identity(),
            ),
        };
        Placed::new(solid, pose)
    }

    fn new(solid: Solid, pose: Isometry3<f32>) -> Placed {
        let aabb = solid.as_parry().compute_aabb(&pose);
        let zup = match solid {
            Solid::Cylinder(_) | Solid::Cone(_) => pose * y_to_z().inverse(),
            Solid::Cuboid(_) | Solid::Capsule(_) => pose,
        };
        Placed {
            solid,
            pose,
            zup,
            aabb,
            reflectivity: 0.5,
        }
    }

    /// The same primitive with surface reflectivity `r`.
    pub fn with_reflectivity(mut self, r: f32) -> Placed {
        self.reflectivity = r;
        self
    }

    /// The same primitive carried by a frame at `frame_pose`.
    pub fn moved(&self, frame_pose: &Isometry3<f32>) -> Placed {
        Placed::new(self.solid, frame_pose * self.pose).with_reflectivity(self.reflectivity)
    }

    /// Distance along `ray` to the first hit within `max`, if any.
    pub fn cast(&self, ray: &Ray, max: f32) -> Option<f32> {
        let local = ray.inverse_transform_by(&self.zup);
        self.solid.cast_zup(&local, max)
    }

    /// Like [`Placed::cast`], with the surface normal in the placing frame.
    pub fn cast_with_normal(&self, ray: &Ray, max: f32) -> Option<(f32, Vector3<f32>)> {
        let local = ray.inverse_transform_by(&self.pose);
        let (t, n) = self.solid.cast_local_normal(&local, max)?;
        Some((t, self.pose.rotation * n))
    }

    /// Outward unit normal at a point on the surface (placing frame), in closed form.
    pub fn normal_at(&self, point: &Point3<f32>) -> Vector3<f32> {
        let local = self.zup.inverse_transform_point(point);
        self.zup.rotation * self.solid.normal_zup(&local)
    }

    /// Whether this primitive and `other` overlap.
    pub fn intersects(&self, other: &Placed) -> bool {
        parry3d::query::intersection_test(
            &self.pose,
            self.solid.as_parry(),
            &other.pose,
            other.solid.as_parry(),
        )
        .unwrap_or(false)
    }

    /// Whether a point lies inside (or on) the primitive.
    pub fn contains(&self, point: &Point3<f32>) -> bool {
        self.solid.as_parry().contains_point(&self.pose, point)
    }
}

fn upright(base: [f32; 3], height: f32) -> Isometry3<f32> {
    Isometry3::from_parts(
        Translation3::new(base[0], base[1], base[2] + height / 2.0),
        y_to_z(),
    )
}

/// Ground-plane footprint of a shape in its own frame, as a counter-clockwise polygon
/// (the outline of its vertical projection; round shapes with 16 vertices).
pub fn footprint(shape: &Shape) -> Vec<Point2<f32>> {
    const N: usize = 16;
    let circle = |cx: f32, cy: f32, r: f32| -> Vec<Point2<f32>> {
        (0..N)
            .map(|i| {
                let a = std::f32::consts::TAU * i as f32 / N as f32;
                Point2::new(cx + r * a.cos(), cy + r * a.sin())
            })
            .collect()
    };
    match *shape {
        Shape::Box {
            center,
            half_extents,
            yaw,
        } => {
            let (s, c) = yaw.to_radians().sin_cos();
            [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
                .iter()
                .map(|&(sx, sy)| {
                    let (x, y) = (sx * half_extents[0], sy * half_extents[1]);
                    Point2::new(center[0] + c * x - s * y, center[1] + s * x + c * y)
                })
                .collect()
        }
        Shape::Cylinder { base, radius, .. } | Shape::Cone { base, radius, .. } => {
            circle(base[0], base[1], radius)
        }
        Shape::Capsule { a, b, radius } => {
            // Stadium: half circles around both ends, joined (convex hull of two circles).
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let heading = dy.atan2(dx);
            let half = |cx: f32, cy: f32, from: f32| -> Vec<Point2<f32>> {
                (0..=N / 2)
                    .map(|i| {
                        let ang = from + std::f32::consts::PI * i as f32 / (N / 2) as f32;
                        Point2::new(cx + radius * ang.cos(), cy + radius * ang.sin())
                    })
                    .collect()
            };
            let hf = std::f32::consts::FRAC_PI_2;
            let mut pts = half(b[0], b[1], heading - hf);
            pts.extend(half(a[0], a[1], heading + hf));
            pts
        }
    }
}

/// Reflectivity of curbs (concrete).
pub const CURB_REFLECTIVITY: f32 = 0.3;

/// A curb as a box standing on the smooth ground at its middle.
fn curb(c: &scenario::Curb, ground: &GroundSurface) -> Placed {
    let (a, b) = (c.from, c.to);
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let z = ground.smooth(f64::from(mid[0]), f64::from(mid[1])).0 as f32;
    Placed::from_shape(&Shape::Box {
        center: [mid[0], mid[1], z + c.height / 2.0],
        half_extents: [dx.hypot(dy) / 2.0, c.width / 2.0, c.height / 2.0],
        yaw: dy.atan2(dx).to_degrees(),
    })
}

/// The result of one ray cast.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance from the ray origin in metres.
    pub range: f32,
    /// |cos| of the angle between the ray and the surface normal (1 head-on).
    pub cos_incidence: f32,
    /// Reflectivity of the surface hit.
    pub reflectivity: f32,
}

/// The static scene: the ground surface, its curbs, and BVH-indexed primitives.
#[derive(Debug, Clone)]
pub struct Scene {
    ground: GroundSurface,
    curbs: Vec<Placed>,
    objects: Vec<Placed>,
    bvh: Bvh,
}

impl Scene {
    /// Builds the static scene of a (validated) scenario world; `seed` draws its relief.
    pub fn new(world: &scenario::World, seed: u64) -> Scene {
        let objects: Vec<Placed> = world
            .objects
            .iter()
            .map(|o| Placed::from_shape(&o.shape).with_reflectivity(o.reflectivity))
            .collect();
        let aabbs: Vec<Aabb> = objects.iter().map(|o| o.aabb).collect();
        let ground = GroundSurface::new(world, seed);
        let curbs = world
            .ground
            .curbs
            .iter()
            .map(|c| curb(c, &ground).with_reflectivity(CURB_REFLECTIVITY))
            .collect();
        Scene {
            ground,
            curbs,
            bvh: Bvh::from_leaves(BvhBuildStrategy::Ploc, &aabbs),
            objects,
        }
    }

    /// The ground surface.
    pub fn ground(&self) -> &GroundSurface {
        &self.ground
    }

    /// The curbs, placed on the ground.
    pub fn curbs(&self) -> &[Placed] {
        &self.curbs
    }

    /// The placed static objects, in scenario order.
    pub fn objects(&self) -> &[Placed] {
        &self.objects
    }

    /// Casts `ray` (unit direction) against ground, static objects and `movers`, testing only
    /// the static objects in `candidates` (from
    /// [`Scene::fan_candidates`]).
    pub fn cast_among(
        &self,
        ray: &Ray,
        max_range: f32,
        candidates: &[u32],
        movers: &[Placed],
        want_normal: bool,
    ) -> Option<Hit> {
        self.cast_with(ray, max_range, movers, want_normal, |slab, mut best| {
            let mut found = None;
            for &k in candidates {
                let o = &self.objects[k as usize];
                if slab.enter_box(&o.aabb.mins, &o.aabb.maxs, best) == f32::MAX {
                    continue;
                }
                if let Some(t) = o.cast(ray, best) {
                    best = t;
                    found = Some((k, t));
                }
            }
            found
        })
    }

    /// Collects into `out` (cleared first) every static object that a ray along one of the
    /// unit vectors `dirs` from a point within `spread` of `origin` could hit within
    /// `max_range`, using the BVH.
    ///
    /// A column — the rays of one firing cycle — lies in a plane through the sensor up to the
    /// small azimuth drift within the cycle (and the lasers' azimuth offsets), so the objects
    /// it can hit are those whose box meets that plane, thickened by the drift and the spread
    /// of the lasers' origins, in front of the sensor and within range: typically a handful.
    /// One BVH traversal per column then replaces one per laser.
    pub fn fan_candidates(
        &self,
        origin: &Point3<f32>,
        dirs: &[Vector3<f32>],
        max_range: f32,
        spread: f32,
        out: &mut Vec<u32>,
    ) {
        out.clear();
        let (Some(first), Some(last)) = (
            dirs.iter().min_by(|a, b| a.z.total_cmp(&b.z)),
            dirs.iter().max_by(|a, b| a.z.total_cmp(&b.z)),
        ) else {
            return;
        };
        let normal = first.cross(last);
        let forward = first + last;
        if normal.norm() < 1e-6 || forward.norm() < 1e-6 {
            // Degenerate fan: fall back to every object.
            out.extend(0..self.objects.len() as u32);
            return;
        }
        let normal = normal.normalize();
        let forward = forward.normalize();
        let drift = dirs
            .iter()
            .map(|d| normal.dot(d).abs())
            .fold(0.0f32, f32::max);
        let thickness = drift * max_range + spread + 1e-3;
        let (abs_n, abs_f) = (normal.abs(), forward.abs());
        self.bvh.traverse(|node: &BvhNode| {
            let (mins, maxs) = (node.mins(), node.maxs());
            let half = (maxs - mins) * 0.5;
            let rel = nalgebra::center(&mins, &maxs) - origin;
            let outside = normal.dot(&rel).abs() > half.dot(&abs_n) + thickness
                || forward.dot(&rel) + half.dot(&abs_f) + spread < 0.0
                || (rel.abs() - half).sup(&Vector3::zeros()).norm_squared()
                    > (max_range + spread) * (max_range + spread);
            if outside {
                return TraversalAction::Prune;
            }
            if let Some(leaf) = node.leaf_data() {
                out.push(leaf);
            }
            TraversalAction::Continue
        });
    }

    fn cast_with<'a>(
        &'a self,
        ray: &Ray,
        max_range: f32,
        movers: &'a [Placed],
        want_normal: bool,
        statics: impl FnOnce(&SlabRay, f32) -> Option<(u32, f32)>,
    ) -> Option<Hit> {
        let mut best = max_range;
        // The nearest solid hit so far; its reflectivity and normal are taken once, at the end.
        let mut solid: Option<&Placed> = None;
        let mut ground: Option<f32> = None; // |cos incidence| of a ground hit at `best`
                                            // A flat ground is cast first (a division) and bounds the object search; a shaped
                                            // ground is bounded first by its envelope — the ray is under it by `exit` — and cast
                                            // last, within the nearest object's range (often not at all: a wall is nearer).
        let flat = self.ground.is_flat();
        if flat {
            if let Some((t, cos)) = self.ground.cast(&ray.origin, &ray.dir, best) {
                best = t;
                ground = Some(cos);
            }
        } else if let Some(exit) = self.ground.exit_bound(&ray.origin, &ray.dir) {
            // Slightly beyond, so that a ground hit at the bound itself is not cut off.
            best = best.min(exit * (1.0 + 1e-4) + 1e-4);
        }
        let slab = SlabRay::new(ray.origin, ray.dir);
        let try_solid = |p: &'a Placed, best: &mut f32, solid: &mut Option<&'a Placed>| {
            if slab.enter_box(&p.aabb.mins, &p.aabb.maxs, *best) == f32::MAX {
                return;
            }
            if let Some(t) = p.cast(ray, *best).filter(|&t| t < *best) {
                *best = t;
                *solid = Some(p);
            }
        };
        for c in &self.curbs {
            try_solid(c, &mut best, &mut solid);
        }
        if !self.objects.is_empty() {
            if let Some((leaf, t)) = statics(&slab, best).filter(|&(_, t)| t < best) {
                best = t;
                solid = Some(&self.objects[leaf as usize]);
            }
        }
        for m in movers {
            try_solid(m, &mut best, &mut solid);
        }
        if !flat {
            // Within `best`: nearer than any solid (cast returns t < its bound).
            if let Some((t, cos)) = self.ground.cast(&ray.origin, &ray.dir, best) {
                best = t;
                ground = Some(cos);
                solid = None;
            }
        }
        let (cos_incidence, reflectivity) = match (solid, ground) {
            (Some(p), _) => {
                let cos = if want_normal {
                    p.normal_at(&ray.point_at(best)).dot(&ray.dir).abs()
                } else {
                    1.0
                };
                (cos, p.reflectivity)
            }
            (None, Some(cos)) => (cos, self.ground.reflectivity),
            (None, None) => return None,
        };
        Some(Hit {
            range: best,
            cos_incidence,
            reflectivity,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn closed_form_normals_agree_with_parry() {
        let shapes = [
            Shape::Box {
                center: [1.0, 2.0, 0.8],
                half_extents: [1.5, 0.6, 0.8],
                yaw: 30.0,
            },
            Shape::Cylinder {
                base: [-1.0, 0.5, 0.0],
                radius: 0.7,
                height: 2.0,
            },
            Shape::Cone {
                base: [0.5, -1.0, 0.0],
                radius: 0.9,
                height: 1.2,
            },
            Shape::Capsule {
                a: [-1.0, -1.0, 0.5],
                b: [1.5, 0.5, 1.5],
                radius: 0.4,
            },
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for shape in &shapes {
            let placed = Placed::from_shape(shape);
            let (mut hits, mut agree) = (0, 0);
            for _ in 0..4000 {
                let origin = Point3::new(
                    rng.random_range(-6.0..6.0),
                    rng.random_range(-6.0..6.0),
                    rng.random_range(-1.0..4.0),
                );
                let target = placed.aabb.center()
                    + Vector3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    );
                let dir = (target - origin).normalize();
                let ray = Ray::new(origin, dir);
                let Some((t, n)) = placed.cast_with_normal(&ray, 50.0) else {
                    continue;
                };
                if t == 0.0 {
                    continue;
                }
                hits += 1;
                let ours = placed.normal_at(&ray.point_at(t));
                assert!((ours.norm() - 1.0).abs() < 1e-4);
                // Edges and rims have two normals; away from them they agree.
                if (ours - n).norm() < 5e-2 {
                    agree += 1;
                }
            }
            assert!(hits > 1000, "{shape:?}: {hits}");
            assert!(agree * 100 >= hits * 97, "{shape:?}: {agree} of {hits}");
        }
    }
}
