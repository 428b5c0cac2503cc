//! The ground surface: what the rays meet below the objects, and what the vehicles ride on.
//!
//! **The concept.** The height of the ground at (x, y) is
//! h(x, y) = z₀ + s_x·x + s_y·y + c(x, y) + n(x, y):
//! a reference plane (height z₀, slope s), the road's crown c (the road rises at the cross
//! slope from its edges, at the reference height, to its centre line; 0 off the road — so
//! objects standing off the road at z₀ stand on the ground) and seeded relief
//! n — value noise in `octaves` layers, each at half the wavelength and half the amplitude of
//! the one before, scaled so that n has the scenario's RMS. Each layer interpolates
//! lattice values drawn by [`dsgrid_io::seed::stream`] with the quintic fade 6u⁵ − 15u⁴ + 10u³,
//! so n is smooth (C²) with an exact gradient and bounded: |n| ≤ [`GroundSurface::relief_bound`].
//! Vehicles ride on the *smooth* surface (plane and crown: a suspension does not follow
//! centimetre relief), which also gives their slope-induced pitch and roll.
//!
//! **Ray casts.** A flat ground (no slope, crown or relief) is a plane, intersected
//! analytically. Otherwise the surface lies within an envelope around the tilted plane
//! (below it by at most the relief bound, above by at most the crown's rise plus the bound),
//! which brackets the ray's crossing; a safeguarded Newton iteration (bisection whenever a
//! Newton step leaves the bracket) then finds a point of the ray on the surface to
//! [`HIT_TOLERANCE_M`]. Where a grazing ray crosses the relief more than once inside its
//! bracket the iteration may settle on a later crossing: the hit is then on the surface but
//! behind a crest at most the relief bound high — exact to the noise level, not beyond.

use nalgebra::{Point3, Vector3};

use crate::scenario;

/// Height error of a ground hit: the returned point lies within this of the surface, metres
/// (a thirtieth of the VLP-16's range noise).
pub const HIT_TOLERANCE_M: f64 = 5e-4;

/// Most iterations of the safeguarded Newton search (bisection alone halves a bracket of a
/// few metres to 10⁻⁴ m in about 16).
const MAX_ITERATIONS: usize = 40;

/// Stream tag of the relief's lattice values.
const STREAM_RELIEF: u64 = 3;

/// ⌊u⌋ for |u| < 2⁶³ without a libm call (`f64::floor` is one on baseline x86-64).
fn floor(u: f64) -> i64 {
    let i = u as i64;
    if (i as f64) > u {
        i - 1
    } else {
        i
    }
}

/// Quintic fade 6u⁵ − 15u⁴ + 10u³ and its derivative.
fn fade(u: f64) -> (f64, f64) {
    let u2 = u * u;
    (
        u * u2 * (u * (u * 6.0 - 15.0) + 10.0),
        30.0 * u2 * (u * (u - 2.0) + 1.0),
    )
}

/// ∫₀¹ ((1 − s(u))² + s(u)²) du for the quintic fade s: the mean squared weight per axis
/// of an interpolated lattice value (181/231, exactly).
const FADE_SQUARED_WEIGHT: f64 = 181.0 / 231.0;

/// Seeded value noise in layers (module documentation).
#[derive(Debug, Clone, Copy)]
struct ReliefField {
    seed: u64,
    /// Amplitude of the coarsest layer (lattice values are uniform in ±amplitude).
    amplitude: f64,
    /// 1 / wavelength of the coarsest layer.
    frequency: f64,
    octaves: u32,
    /// Largest |n|: the sum of the layers' amplitudes.
    bound: f64,
}

impl ReliefField {
    fn new(r: &scenario::Relief, seed: u64) -> ReliefField {
        // A layer of amplitude a has variance a²/3 · W² (W the mean squared weight per
        // axis); the layers are independent, amplitudes halving.
        let layers: f64 = (0..r.octaves).map(|k| 0.25f64.powi(k as i32)).sum();
        let unit_variance = FADE_SQUARED_WEIGHT * FADE_SQUARED_WEIGHT / 3.0 * layers;
        let amplitude = f64::from(r.rms) / unit_variance.sqrt();
        ReliefField {
            seed: dsgrid_io::seed::stream(seed, &[STREAM_RELIEF]),
            amplitude,
            frequency: 1.0 / f64::from(r.wavelength),
            octaves: r.octaves,
            bound: (0..r.octaves)
                .map(|k| amplitude * 0.5f64.powi(k as i32))
                .sum(),
        }
    }

    /// Lattice value in [−1, 1] of layer `k` at (i, j): the 32-bit "lowbias32" integer hash
    /// (Wellons 2018) of the lattice point and the layer's seed, 24 bits of it. (The lattice
    /// repeats every 2³² points per axis — far beyond any scene.)
    fn lattice(&self, k: u32, i: i64, j: i64) -> f64 {
        let mut h = (i as u32).wrapping_mul(0x8DA6_B343)
            ^ (j as u32).wrapping_mul(0xD816_3841)
            ^ (self.seed as u32).wrapping_add(k.wrapping_mul(0x9E37_79B9));
        h ^= h >> 16;
        h = h.wrapping_mul(0x7FEB_352D);
        h ^= h >> 15;
        h = h.wrapping_mul(0x846C_A68B);
        h ^= h >> 16;
        f64::from(h >> 8) * (2.0 / f64::from(1u32 << 24)) - 1.0
    }

    /// n(x, y) and its gradient.
    fn eval(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (mut h, mut gx, mut gy) = (0.0, 0.0, 0.0);
        let (mut a, mut f) = (self.amplitude, self.frequency);
        for k in 0..self.octaves {
            let (u, v) = (x * f, y * f);
            let (i, j) = (floor(u), floor(v));
            let (fu, fv) = (u - i as f64, v - j as f64);
            let (v00, v10) = (self.lattice(k, i, j), self.lattice(k, i + 1, j));
            let (v01, v11) = (self.lattice(k, i, j + 1), self.lattice(k, i + 1, j + 1));
            let ((su, du), (sv, dv)) = (fade(fu), fade(fv));
            let (bottom, top) = (v00 + su * (v10 - v00), v01 + su * (v11 - v01));
            h += a * (bottom + sv * (top - bottom));
            gx += a * f * du * ((v10 - v00) + sv * ((v11 - v01) - (v10 - v00)));
            gy += a * f * dv * (top - bottom);
            a *= 0.5;
            f *= 2.0;
        }
        (h, [gx, gy])
    }
}

/// The road's crown in the form the surface evaluates.
#[derive(Debug, Clone, Copy)]
struct Crown {
    center: [f64; 2],
    /// Unit normal of the centre line in the ground plane.
    normal: [f64; 2],
    slope: f64,
    half_width: f64,
}

impl Crown {
    /// The crown's rise c ≥ 0 above the reference plane and its gradient.
    fn eval(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let d = (x - self.center[0]) * self.normal[0] + (y - self.center[1]) * self.normal[1];
        if d.abs() >= self.half_width {
            return (0.0, [0.0, 0.0]);
        }
        let s = -self.slope * d.signum();
        (
            self.slope * (self.half_width - d.abs()),
            [s * self.normal[0], s * self.normal[1]],
        )
    }

    /// The rise at the centre line.
    fn height(&self) -> f64 {
        self.slope * self.half_width
    }
}

/// The ground surface of a scenario (module documentation).
#[derive(Debug, Clone)]
pub struct GroundSurface {
    base: f64,
    slope: [f64; 2],
    crown: Option<Crown>,
    relief: Option<ReliefField>,
    /// Diffuse reflectivity of the surface.
    pub reflectivity: f32,
}

impl GroundSurface {
    /// The ground of a (validated) scenario world; `seed` is the scenario's.
    pub fn new(world: &scenario::World, seed: u64) -> GroundSurface {
        let g = &world.ground;
        GroundSurface {
            base: f64::from(world.ground_height),
            slope: g.slope.map(f64::from),
            crown: g.camber.map(|c| {
                let a = f64::from(c.heading).to_radians();
                Crown {
                    center: c.center.map(f64::from),
                    normal: [-a.sin(), a.cos()],
                    slope: f64::from(c.slope),
                    half_width: f64::from(c.half_width),
                }
            }),
            relief: g.relief.map(|r| ReliefField::new(&r, seed)),
            reflectivity: g.reflectivity,
        }
    }

    /// Whether the ground is the plane z = z₀ (cast analytically).
    pub fn is_flat(&self) -> bool {
        self.slope == [0.0, 0.0] && self.crown.is_none() && self.relief.is_none()
    }

    /// Height of the reference plane z₀.
    pub fn base_height(&self) -> f64 {
        self.base
    }

    /// Largest |relief| in metres (0 without relief).
    pub fn relief_bound(&self) -> f64 {
        self.relief.map_or(0.0, |r| r.bound)
    }

    /// Height of the smooth surface (plane and crown, no relief) and its gradient: what a
    /// vehicle rides on.
    pub fn smooth(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (c, cg) = self.crown.map_or((0.0, [0.0, 0.0]), |c| c.eval(x, y));
        (
            self.base + self.slope[0] * x + self.slope[1] * y + c,
            [self.slope[0] + cg[0], self.slope[1] + cg[1]],
        )
    }

    /// Height of the ground at (x, y) and its gradient.
    pub fn height(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (h, g) = self.smooth(x, y);
        match &self.relief {
            None => (h, g),
            Some(r) => {
                let (n, ng) = r.eval(x, y);
                (h + n, [g[0] + ng[0], g[1] + ng[1]])
            }
        }
    }

    /// A distance along the ray `origin + t·dir` (unit `dir`) by which it is under the
    /// surface's envelope, so has met the ground (`None` if it never goes under it).
    pub fn exit_bound(&self, origin: &Point3<f32>, dir: &Vector3<f32>) -> Option<f32> {
        let (f0, k) = self.above_plane(&origin.coords.map(f64::from), &dir.map(f64::from));
        (k < -1e-12).then(|| ((f0 + self.relief_bound()) / -k).max(0.0) as f32)
    }

    /// The ray's height above the tilted reference plane as f0 + k·t.
    fn above_plane(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> (f64, f64) {
        (
            o.z - (self.base + self.slope[0] * o.x + self.slope[1] * o.y),
            d.z - self.slope[0] * d.x - self.slope[1] * d.y,
        )
    }

    /// First crossing of the ray `origin + t·dir` (unit `dir`) with the ground for
    /// 0 ≤ t < `max_t`: (t, |cos| of the incidence angle).
    pub fn cast(&self, origin: &Point3<f32>, dir: &Vector3<f32>, max_t: f32) -> Option<(f32, f32)> {
        if self.is_flat() {
            if dir.z >= -1e-9 {
                return None;
            }
            let t = (self.base as f32 - origin.z) / dir.z;
            return (0.0..max_t).contains(&t).then_some((t, -dir.z));
        }
        let o = origin.coords.map(f64::from);
        let d = dir.map(f64::from);
        // The ray's height above the surface at t, its derivative, and the gradient there.
        let along =
            |t: f64, (h, g): (f64, [f64; 2])| (o.z + t * d.z - h, d.z - g[0] * d.x - g[1] * d.y, g);
        let at = |t: f64| along(t, self.height(o.x + t * d.x, o.y + t * d.y));
        let at_smooth = |t: f64| along(t, self.smooth(o.x + t * d.x, o.y + t * d.y));
        let (f0, k) = self.above_plane(&o, &d);
        let down = self.relief_bound();
        let up = down + self.crown.map_or(0.0, |c| c.height());
        // Above the envelope until t_enter, below it from t_exit.
        let (enter, exit) = if k < -1e-12 {
            (((f0 - up) / -k).max(0.0), (f0 + down) / -k)
        } else if f0 > up {
            return None;
        } else {
            (0.0, f64::from(max_t))
        };
        let max_t = f64::from(max_t);
        if enter >= max_t {
            return None;
        }
        let (mut a, mut b) = (enter, exit.min(max_t));
        // Above the surface at `enter` and below it at `exit` by the envelope, except where
        // the origin lies inside it or the range ends first.
        if enter == 0.0 && at(0.0).0 <= 0.0 {
            // The origin is under the surface (a sensor is validated to be above it).
            return None;
        }
        if exit > max_t && at(b).0 > 0.0 {
            return None;
        }
        // Start from the smooth surface's crossing (one Newton step from the plane's, exact
        // within a piece of the crown): the relief then moves the root by centimetres.
        let mut t = if k < -1e-12 {
            let t1 = f0 / -k;
            let (r, rp, _) = at_smooth(t1);
            if rp < 0.0 {
                t1 - r / rp
            } else {
                t1
            }
        } else {
            0.5 * (a + b)
        }
        .clamp(a, b);
        let mut gradient = None;
        // Newton while it converges: a step that leaves the bracket, or does not halve the
        // step before the last (Newton cycling on a wavy surface), is a bisection instead.
        let (mut step, mut step_before) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..MAX_ITERATIONS {
            let (f, fp, g) = at(t);
            if f.abs() < HIT_TOLERANCE_M {
                gradient = Some(g);
                break;
            }
            if f > 0.0 {
                a = t;
            } else {
                b = t;
            }
            let newton = t - f / fp;
            let next =
                if fp < 0.0 && newton > a && newton < b && (newton - t).abs() < 0.5 * step_before {
                    newton
                } else {
                    0.5 * (a + b)
                };
            step_before = step;
            step = (next - t).abs();
            t = next;
            if b - a < HIT_TOLERANCE_M {
                break;
            }
        }
        let g = gradient.unwrap_or_else(|| at(t).2);
        let n = Vector3::new(-g[0], -g[1], 1.0).normalize();
        Some((t as f32, n.dot(&d).abs() as f32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(ground: scenario::Ground) -> scenario::World {
        scenario::World {
            ground_height: 0.5,
            ground,
            objects: Vec::new(),
        }
    }

    fn relief(rms: f32, wavelength: f32, octaves: u32) -> GroundSurface {
        GroundSurface::new(
            &world(scenario::Ground {
                relief: Some(scenario::Relief {
                    rms,
                    wavelength,
                    octaves,
                }),
                ..Default::default()
            }),
            7,
        )
    }

    #[test]
    fn the_fade_weight_constant_is_the_integral() {
        let n = 100_000;
        let mean: f64 = (0..n)
            .map(|i| {
                let s = fade((i as f64 + 0.5) / n as f64).0;
                (1.0 - s).powi(2) + s * s
            })
            .sum::<f64>()
            / n as f64;
        assert!((mean - FADE_SQUARED_WEIGHT).abs() < 1e-9, "{mean}");
    }

    #[test]
    fn relief_has_the_stated_rms_its_bound_and_an_exact_gradient() {
        for (rms, wavelength, octaves) in [(0.02, 2.0, 3), (0.05, 0.5, 1), (0.01, 5.0, 6)] {
            let g = relief(rms, wavelength, octaves);
            let (mut sum2, mut n, mut worst) = (0.0, 0usize, 0.0f64);
            for i in 0..300 {
                for j in 0..300 {
                    let (x, y) = (i as f64 * 0.37 - 40.0, j as f64 * 0.41 + 13.0);
                    let (h, grad) = g.height(x, y);
                    let n_xy = h - 0.5;
                    sum2 += n_xy * n_xy;
                    n += 1;
                    worst = worst.max(n_xy.abs());
                    // Central differences agree with the analytic gradient.
                    let e = 1e-6;
                    let dx = (g.height(x + e, y).0 - g.height(x - e, y).0) / (2.0 * e);
                    let dy = (g.height(x, y + e).0 - g.height(x, y - e).0) / (2.0 * e);
                    assert!((dx - grad[0]).abs() < 1e-5 && (dy - grad[1]).abs() < 1e-5);
                }
            }
            let measured = (sum2 / n as f64).sqrt();
            assert!(
                (measured / f64::from(rms) - 1.0).abs() < 0.1,
                "rms {rms}: measured {measured}"
            );
            assert!(worst <= g.relief_bound());
        }
        // Another seed, another field; the same seed, the same one.
        let a = GroundSurface::new(&world(relief_ground()), 7);
        let b = GroundSurface::new(&world(relief_ground()), 8);
        assert_ne!(a.height(3.3, 4.4), b.height(3.3, 4.4));
        assert_eq!(a.height(3.3, 4.4), relief(0.02, 2.0, 3).height(3.3, 4.4));
    }

    fn relief_ground() -> scenario::Ground {
        scenario::Ground {
            relief: Some(scenario::Relief {
                rms: 0.02,
                wavelength: 2.0,
                octaves: 3,
            }),
            ..Default::default()
        }
    }

    #[test]
    fn crown_and_slope_shape_the_smooth_surface() {
        let g = GroundSurface::new(
            &world(scenario::Ground {
                slope: [0.01, 0.0],
                camber: Some(scenario::Camber {
                    center: [0.0, 2.0],
                    heading: 90.0,
                    slope: 0.02,
                    half_width: 4.0,
                }),
                ..Default::default()
            }),
            0,
        );
        // Centre line x = 0 (heading 90°): 8 cm up there, 2 % down to the edges at ±4 m,
        // the reference plane beyond.
        let at = |x: f64| g.smooth(x, 10.0).0 - 0.5 - 0.01 * x;
        // (The scenario's f32 slopes are within 1e-9 of the decimal values.)
        assert!((at(0.0) - 0.08).abs() < 1e-8);
        assert!((at(2.0) - 0.04).abs() < 1e-8 && (at(-3.0) - 0.02).abs() < 1e-8);
        assert!(at(6.0).abs() < 1e-8 && at(-9.0).abs() < 1e-8);
        let (_, grad) = g.smooth(2.0, 10.0);
        assert!((grad[0] - (0.01 - 0.02)).abs() < 1e-8 && grad[1].abs() < 1e-8);
        let (_, grad) = g.smooth(-2.0, 10.0);
        assert!((grad[0] - (0.01 + 0.02)).abs() < 1e-8);
    }

    #[test]
    fn ray_casts_land_on_the_surface() {
        let mut ground = relief_ground();
        ground.slope = [0.02, -0.01];
        ground.camber = Some(scenario::Camber {
            center: [0.0, 0.0],
            heading: 30.0,
            slope: 0.03,
            half_width: 5.0,
        });
        let g = GroundSurface::new(&world(ground), 3);
        let origin = Point3::new(1.0f32, -2.0, 2.4);
        let (mut hits, mut behind_a_crest) = (0, 0);
        for az in 0..1800 {
            for el in [-15.0f32, -9.0, -5.0, -3.0, -1.0, 1.0] {
                let (a, e) = ((az as f32 / 5.0).to_radians(), el.to_radians());
                let dir = Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
                let Some((t, cos)) = g.cast(&origin, &dir, 100.0) else {
                    continue;
                };
                hits += 1;
                let p = origin.coords.map(f64::from) + dir.map(f64::from) * f64::from(t);
                let (h, _) = g.height(p.x, p.y);
                assert!((p.z - h).abs() < 6e-4, "az {az} el {el}: {} vs {h}", p.z);
                assert!(cos > 0.0 && cos <= 1.0);
                // Whether the ray went under the surface before the hit (sampled): a grazing
                // ray's later crossing, behind a crest (module documentation).
                let under = (1..200).any(|s| {
                    let q = origin.coords.map(f64::from)
                        + dir.map(f64::from) * (f64::from(t) * f64::from(s) / 200.0);
                    q.z < g.height(q.x, q.y).0 - 1e-3
                });
                behind_a_crest += usize::from(under);
            }
        }
        // The downward rays within 100 m hit (the −1° ray meets this ground at ~140 m);
        // measured: 41 of 8,072 hits (0.5 %) lie behind a crest, all on this rough
        // (2 cm RMS, 2 m), sloped and crowned ground.
        assert!(hits >= 1800 * 4, "{hits}");
        assert!(behind_a_crest * 100 < hits, "{behind_a_crest} of {hits}");
        // Flat ground: the plane, exactly.
        let flat = GroundSurface::new(&world(scenario::Ground::default()), 0);
        let dir = Vector3::new(0.0f32, 0.6, -0.8);
        let (t, cos) = flat.cast(&origin, &dir, 100.0).unwrap();
        assert!((t - (2.4 - 0.5) / 0.8).abs() < 1e-6 && (cos - 0.8).abs() < 1e-6);
        assert!(flat
            .cast(&origin, &Vector3::new(1.0, 0.0, 0.0), 100.0)
            .is_none());
    }
}
