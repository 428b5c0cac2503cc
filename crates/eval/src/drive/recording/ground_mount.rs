//! A sensor's mount height, roll and pitch estimated from its own ground (`height: Auto`).
//!
//! A real sensor's height and attitude on its mount are rarely known to the degree; a map
//! fused with a wrong tilt turns the ground into obstacles on one side and leaves it unseen
//! on the other. The ground is found in the sensor frame over the first [`REVOLUTIONS`]
//! revolutions, of the returns farther than [`MIN_RANGE_M`] (the vehicle's own body is
//! nearer), in three steps, each deterministic (a seeded RANSAC,
//! [`dsgrid_fusion::ground::RansacPlane`]):
//!
//! 1. **The level.** The dominant near-horizontal plane below the sensor (tilt ≤ 20°, so
//!    walls are never taken) gives the direction "up": road, floor and desk tops share it.
//! 2. **The candidates.** Along that direction every return's depth below the sensor is
//!    binned ([`BIN_M`]); each depth within the plausible mount heights
//!    ([`MIN_HEIGHT_M`]–[`MAX_HEIGHT_M`]) whose ±5 cm slab holds the most returns around
//!    it is a candidate plane.
//! 3. **The ground** is the lowest candidate that holds at least [`FLOOR_SHARE`] of the
//!    area of the best-held one (and [`MIN_INLIERS`] returns); a return stands for the
//!    area its horizontal range squared gives, as returns thin out as 1/r² on a plane:
//!    outdoors the road, which holds most, whatever lies below it on a few returns (a
//!    ditch, a ramp, reflections); indoors the floor, below desks, shelves and the table
//!    the sensor stands on, which hold more returns but less area. Its slab's returns are
//!    fitted by least squares, and the returns near that plane once more, for the
//!    ground's own tilt (within [`MAX_RETILT_DEG`] of the level).
//!
//! With the plane n·x = −h (n up, unit), the sensor stands h above it, and n in the sensor
//! frame is Rᵀ·ẑ for the mount rotation R = R_z(yaw)·R_y(pitch)·R_x(roll):
//! n = (−sin pitch, sin roll · cos pitch, cos roll · cos pitch), so pitch = −asin nₓ and
//! roll = atan2(n_y, n_z).

use dsgrid_formats::ros2::VelodynePoint;
use dsgrid_fusion::ground::{Band, Plane, RansacParams, RansacPlane};
use nalgebra::Point3;

/// Revolutions whose returns take part.
pub const REVOLUTIONS: usize = 10;
/// Returns nearer than this (horizontally) are left out, metres.
pub const MIN_RANGE_M: f32 = 1.0;
/// Fewest inliers of an accepted plane.
pub const MIN_INLIERS: usize = 200;
/// Least height of an accepted plane below the sensor, metres: a nearer one is the
/// vehicle or the sensor's own stand.
pub const MIN_HEIGHT_M: f32 = 0.2;
/// Greatest height of an accepted plane below the sensor, metres (a mount on a truck's
/// roof).
pub const MAX_HEIGHT_M: f32 = 4.0;
/// The share of the best-held candidate's area a lower candidate needs to be the ground.
pub const FLOOR_SHARE: f32 = 0.2;
/// The most the ground's own fit may tilt from the level, degrees.
pub const MAX_RETILT_DEG: f32 = 3.0;
/// Depth bins of the candidates, metres.
pub const BIN_M: f32 = 0.02;
/// Half the thickness of a candidate's slab (and the inlier distance), metres.
pub const SLAB_M: f32 = 0.05;

/// The mount the ground gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundMount {
    /// Height of the sensor's origin above the plane, metres.
    pub height: f32,
    /// Roll, degrees.
    pub roll_deg: f32,
    /// Pitch, degrees (positive: tilted forward-down).
    pub pitch_deg: f32,
    /// Returns within the inlier distance of the plane.
    pub inliers: usize,
    /// RMS distance of the inliers from the plane, metres.
    pub rms: f32,
    /// Returns farther than [`MIN_RANGE_M`] and [`MIN_HEIGHT_M`] or more below the sensor.
    pub candidates: usize,
}

/// The RANSAC of steps 1 and 3.
fn ransac(points: &[Point3<f32>], top: f32) -> Option<Plane> {
    let params = RansacParams {
        iterations: 300,
        inlier_distance: SLAB_M,
        sample_size: 4000,
        max_tilt_deg: 20.0,
        fit_max_height: 0.0,
        seed: 0,
    };
    // The fit takes the points up to ground_z + fit_max_height.
    let band = Band {
        ground_z: top,
        ..Band::default()
    };
    RansacPlane { params, band }.fit(points)
}

/// A candidate plane: its depth below the sensor along the level's "down" (the mean of its
/// slab's returns), the returns of its slab and the area they stand for (each return weighted by
/// its horizontal range squared, m²·sr: a sensor's returns thin out as 1/r² on a plane, so
/// a table beside the sensor holds more returns than the floor of the hall, not more area).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    depth: f32,
    returns: usize,
    area: f64,
}

/// The candidates of returns at `depths` (with their horizontal ranges `ranges`), lowest
/// plane first: the local maxima of the slabs' areas.
fn candidates(depths: &[f32], ranges: &[f32]) -> Vec<Candidate> {
    let bins = ((MAX_HEIGHT_M - MIN_HEIGHT_M) / BIN_M).ceil() as usize + 1;
    let mut count = vec![0usize; bins];
    let mut area = vec![0f64; bins];
    let mut sum = vec![0f64; bins];
    for (&d, &r) in depths.iter().zip(ranges) {
        let b = ((d - MIN_HEIGHT_M) / BIN_M).round();
        if (0.0..bins as f32).contains(&b) {
            count[b as usize] += 1;
            area[b as usize] += f64::from(r * r);
            sum[b as usize] += f64::from(d);
        }
    }
    let half = (SLAB_M / BIN_M).round() as usize;
    let around = |b: usize| b.saturating_sub(half)..(b + half + 1).min(bins);
    let slab: Vec<f64> = (0..bins).map(|b| area[around(b)].iter().sum()).collect();
    let mut out: Vec<Candidate> = (0..bins)
        .filter(|&b| {
            let lo = b.saturating_sub(2 * half);
            let hi = (b + 2 * half + 1).min(bins);
            // A maximum of its neighbourhood; of a flat top, the first bin.
            slab[b] > 0.0 && (lo..hi).all(|k| slab[k] < slab[b] || (slab[k] == slab[b] && k >= b))
        })
        .map(|b| {
            let returns: usize = count[around(b)].iter().sum();
            Candidate {
                depth: (sum[around(b)].iter().sum::<f64>() / returns.max(1) as f64) as f32,
                returns,
                area: slab[b],
            }
        })
        .collect();
    out.sort_by(|a, b| b.depth.total_cmp(&a.depth));
    out
}

/// Estimates the mount from revolutions of returns in the sensor frame; `None` where no
/// near-horizontal plane [`MIN_HEIGHT_M`]–[`MAX_HEIGHT_M`] below the sensor holds
/// [`MIN_INLIERS`] returns (say, indoors where the lowest laser meets the walls before the
/// floor).
pub fn estimate<'a>(scans: impl IntoIterator<Item = &'a [VelodynePoint]>) -> Option<GroundMount> {
    let points: Vec<Point3<f32>> = scans
        .into_iter()
        .take(REVOLUTIONS)
        .flatten()
        .map(|p| Point3::from(p.xyz))
        .filter(|p| p.coords.iter().all(|v| v.is_finite()) && p.xy().coords.norm() > MIN_RANGE_M)
        .collect();
    if points.len() < MIN_INLIERS {
        return None;
    }
    // 1. The level, from the dominant plane below the sensor.
    let level = ransac(&points, -MIN_HEIGHT_M)?;
    let down = |p: &Point3<f32>| -level.normal.dot(&p.coords);
    let depths: Vec<f32> = points.iter().map(down).collect();
    let ranges: Vec<f32> = points.iter().map(|p| p.xy().coords.norm()).collect();
    // 2–3. The lowest candidate holding enough of the best-held one's area.
    let found = candidates(&depths, &ranges);
    let best = found.iter().map(|c| c.area).fold(0.0, f64::max);
    let ground = found
        .iter()
        .find(|c| c.returns >= MIN_INLIERS && c.area >= f64::from(FLOOR_SHARE) * best)?;
    // Its slab's returns fitted by least squares, twice (the second time the returns near
    // the first fit), each fit kept within [`MAX_RETILT_DEG`] of the level: a fit of a
    // cluttered floor's slab could tilt through it and put the ground elsewhere under the
    // sensor.
    let mut plane = Plane {
        normal: level.normal,
        offset: -ground.depth,
    };
    let min_cos = MAX_RETILT_DEG.to_radians().cos();
    for _ in 0..2 {
        let near: Vec<&Point3<f32>> = points
            .iter()
            .filter(|p| plane.height(p).abs() <= SLAB_M)
            .collect();
        match Plane::least_squares(&near) {
            Some(fit) if fit.normal.dot(&level.normal) >= min_cos => plane = fit,
            _ => {
                // The level's direction, through the slab's mean.
                let n = near.len().max(1) as f32;
                let mean = near
                    .iter()
                    .fold(0.0, |s, p| s + level.normal.dot(&p.coords))
                    / n;
                plane = Plane {
                    normal: level.normal,
                    offset: mean,
                };
            }
        }
    }
    // Inliers counted over every return below the sensor.
    let low = |p: &&Point3<f32>| p.z <= -MIN_HEIGHT_M;
    let candidates = points.iter().filter(low).count();
    let d: Vec<f32> = points
        .iter()
        .filter(low)
        .map(|p| plane.height(p))
        .filter(|h| h.abs() <= SLAB_M)
        .collect();
    let height = -plane.offset;
    if d.len() < MIN_INLIERS || !(MIN_HEIGHT_M..=MAX_HEIGHT_M).contains(&height) {
        return None;
    }
    let n = plane.normal;
    Some(GroundMount {
        height,
        roll_deg: n.y.atan2(n.z).to_degrees(),
        pitch_deg: -n.x.clamp(-1.0, 1.0).asin().to_degrees(),
        inliers: d.len(),
        rms: (d.iter().map(|h| h * h).sum::<f32>() / d.len() as f32).sqrt(),
        candidates,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    /// A ring of ground returns seen by a sensor `h` above flat ground with a mount
    /// roll and pitch, plus a wall (which must not be taken for the ground).
    fn seen(h: f32, roll: f32, pitch: f32) -> Vec<VelodynePoint> {
        let mount = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, h),
            UnitQuaternion::from_euler_angles(roll.to_radians(), pitch.to_radians(), 0.3),
        );
        let to_sensor = mount.inverse();
        let mut out = Vec::new();
        for i in 0..3000 {
            let a = i as f32 * 0.013;
            let r = 2.0 + (i % 97) as f32 * 0.2;
            let ground = Point3::new(r * a.cos(), r * a.sin(), 0.0);
            out.push(to_sensor * ground);
            let wall = Point3::new(6.0, (i % 60) as f32 * 0.1 - 3.0, (i % 23) as f32 * 0.1);
            out.push(to_sensor * wall);
        }
        out.iter()
            .map(|p| VelodynePoint {
                xyz: [p.x, p.y, p.z],
                intensity: 0.0,
                ring: 0,
                time: 0.0,
            })
            .collect()
    }

    #[test]
    fn the_mount_comes_back_from_the_ground_it_sees() {
        for (h, roll, pitch) in [(1.4, 0.0, 0.0), (1.9, 1.5, -3.0), (0.9, -4.0, 6.0)] {
            let scan = seen(h, roll, pitch);
            let m = estimate([scan.as_slice()]).unwrap();
            assert!((m.height - h).abs() < 1e-3, "{m:?}");
            assert!((m.roll_deg - roll).abs() < 0.05, "{m:?}");
            assert!((m.pitch_deg - pitch).abs() < 0.05, "{m:?}");
            assert!(m.inliers >= 2000 && m.rms < 1e-3, "{m:?}");
        }
    }

    /// Points `p` (world frame, the ground at z = 0) seen by a sensor `h` up with a roll,
    /// pitch and yaw of a few degrees.
    fn sensor_frame(points: &[Point3<f32>], h: f32, roll: f32, pitch: f32) -> Vec<VelodynePoint> {
        let mount = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, h),
            UnitQuaternion::from_euler_angles(roll.to_radians(), pitch.to_radians(), 0.7),
        );
        points
            .iter()
            .map(|p| {
                let q = mount.inverse() * p;
                VelodynePoint {
                    xyz: [q.x, q.y, q.z],
                    intensity: 0.0,
                    ring: 0,
                    time: 0.0,
                }
            })
            .collect()
    }

    /// A seeded stream of numbers in [0, 1).
    fn uniform(state: &mut u64) -> f32 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    fn outdoors_the_road_wins_over_returns_below_it() {
        // An HDL-32E 2.224 m up at an intersection: the road (60 % of the returns), a
        // sidewalk 15 cm up, cars, a building; and 5 % of the returns on a sunken lane
        // 0.8 m below the road (an underpass's ramp), so that the lowest 2 % of the returns
        // are on it, and the road more than 0.5 m above them.
        let mut state = 0x1234_5678_9ABC_DEF1u64;
        let mut world = Vec::new();
        for i in 0..40_000 {
            let a = uniform(&mut state) * std::f32::consts::TAU;
            let r = 3.0 + 17.0 * uniform(&mut state).powi(2);
            let (x, y) = (r * a.cos(), r * a.sin());
            let z = match i % 20 {
                0..=11 => 0.0,
                12..=13 => 0.15,
                14..=15 => 0.3 + 1.2 * uniform(&mut state),
                16..=18 => 8.0 * uniform(&mut state),
                _ => -0.8,
            };
            world.push(Point3::new(x, y, z));
        }
        let scan = sensor_frame(&world, 2.224, 1.0, -1.5);
        let m = estimate([scan.as_slice()]).unwrap();
        assert!((m.height - 2.224).abs() < 0.01, "{m:?}");
        assert!(
            (m.roll_deg - 1.0).abs() < 0.2 && (m.pitch_deg + 1.5).abs() < 0.2,
            "{m:?}"
        );
    }

    #[test]
    fn indoors_the_floor_wins_over_desks_that_hold_more() {
        // A VLP-16 0.295 m over the floor of a hall... and one 1.4 m up in an office whose
        // desk tops (0.75 m) hold three times the floor's returns, under shelves.
        let mut state = 0x0F0F_1234_5555_AAAAu64;
        for (h, floor, desks) in [(0.295f32, 6, 0), (1.4, 2, 6)] {
            let mut world = Vec::new();
            for i in 0..20_000 {
                let a = uniform(&mut state) * std::f32::consts::TAU;
                let r = 1.5 + 12.0 * uniform(&mut state);
                let (x, y) = (r * a.cos(), r * a.sin());
                let k = i % 10;
                let z = if k < floor {
                    0.0
                } else if k < floor + desks {
                    0.75
                } else {
                    // Walls and shelves: anywhere up to the ceiling.
                    3.0 * uniform(&mut state)
                };
                world.push(Point3::new(x, y, z));
            }
            let scan = sensor_frame(&world, h, -0.5, 2.0);
            let m = estimate([scan.as_slice()]).unwrap_or_else(|| panic!("{h}: none"));
            assert!((m.height - h).abs() < 0.01, "{h}: {m:?}");
        }
    }

    #[test]
    fn no_ground_no_estimate() {
        // Only a wall and a few points: nothing near-horizontal with enough returns.
        let wall: Vec<VelodynePoint> = (0..1000)
            .map(|i| VelodynePoint {
                xyz: [5.0, (i % 50) as f32 * 0.1, (i / 50) as f32 * 0.1 - 1.0],
                intensity: 0.0,
                ring: 0,
                time: 0.0,
            })
            .collect();
        assert_eq!(estimate([wall.as_slice()]), None);
        assert_eq!(estimate(std::iter::empty()), None);
    }
}
