//! Points in a voxel hash: the local map of the odometry (KISS-ICP's "VoxelHashMap") and
//! voxel downsampling.
//!
//! Space is cut into cubes of side `size`; each voxel keeps at most `max_points` points
//! (the first that arrived: later ones add nothing the voxel does not already show). A
//! nearest-neighbour query looks through the 27 voxels around the query's, so it is exact
//! within `size` and a lower bound of the distance beyond.

use std::collections::{HashMap, HashSet};

use foldhash::fast::FixedState;

use nalgebra::{Isometry3, Point3};

/// Integer voxel coordinates.
type Key = (i32, i32, i32);

/// The voxels' hash: foldhash with a fixed seed. A query looks up 27 voxels, and the
/// standard library's SipHash was most of `nearest`'s time; nothing iterates the voxels in
/// hash order where it could change a result (`len` sums, `keep_within` only removes), so
/// the map's results do not depend on the hash.
type Hash = FixedState;

fn key(p: &Point3<f64>, size: f64) -> Key {
    (
        (p.x / size).floor() as i32,
        (p.y / size).floor() as i32,
        (p.z / size).floor() as i32,
    )
}

/// One point per voxel of side `size`: the first of each, in input order (deterministic).
pub fn downsample(points: &[Point3<f64>], size: f64) -> Vec<Point3<f64>> {
    let mut seen = HashSet::with_capacity_and_hasher(points.len() / 4, Hash::default());
    points
        .iter()
        .filter(|p| seen.insert(key(p, size)))
        .copied()
        .collect()
}

/// A voxel hash of points.
#[derive(Debug, Clone)]
pub struct VoxelMap {
    size: f64,
    max_points: usize,
    voxels: HashMap<Key, Vec<Point3<f64>>, Hash>,
}

impl VoxelMap {
    /// An empty map of voxels of side `size` metres holding at most `max_points` each.
    pub fn new(size: f64, max_points: usize) -> VoxelMap {
        VoxelMap {
            size,
            max_points,
            voxels: HashMap::default(),
        }
    }

    /// Whether the map holds no point.
    pub fn is_empty(&self) -> bool {
        self.voxels.is_empty()
    }

    /// Points held.
    pub fn len(&self) -> usize {
        self.voxels.values().map(Vec::len).sum()
    }

    /// Adds `points` transformed by `pose`.
    pub fn add(&mut self, points: &[Point3<f64>], pose: &Isometry3<f64>) {
        for p in points {
            let q = pose * p;
            let v = self.voxels.entry(key(&q, self.size)).or_default();
            if v.len() < self.max_points {
                v.push(q);
            }
        }
    }

    /// Drops the voxels whose first point lies farther than `range` from `origin`.
    pub fn keep_within(&mut self, origin: &Point3<f64>, range: f64) {
        let r2 = range * range;
        self.voxels
            .retain(|_, v| v.first().is_some_and(|p| (p - origin).norm_squared() <= r2));
    }

    /// The nearest held point to `q` among the 27 voxels around it, with its squared
    /// distance; of points at the same distance, the first in the order of the search
    /// without pruning (the voxels by offset −1, 0, 1 in x, then y, then z; a voxel's
    /// points in arrival order).
    ///
    /// The query's own voxel is searched first; a neighbour is then skipped where even its
    /// nearest face is farther than the best point so far (with a slack far above rounding,
    /// so that no point it holds could have been nearer) — exactly what the search of all 27
    /// finds, in a fraction of the distance tests.
    pub fn nearest(&self, q: &Point3<f64>) -> Option<(Point3<f64>, f64)> {
        let (kx, ky, kz) = key(q, self.size);
        // Per axis, the squared distance from q to the voxel at offset −1, 0, +1.
        let face = |c: f64, k: i32| {
            let lo = c - f64::from(k) * self.size;
            let hi = self.size - lo;
            [lo.max(0.0).powi(2), 0.0, hi.max(0.0).powi(2)]
        };
        let (fx, fy, fz) = (face(q.x, kx), face(q.y, ky), face(q.z, kz));
        // (distance², offset index, index in the voxel, point)
        let mut best: Option<(f64, usize, usize, Point3<f64>)> = None;
        let search = |offset: usize, best: &mut Option<(f64, usize, usize, Point3<f64>)>| {
            let (dx, dy, dz) = (offset / 9, offset / 3 % 3, offset % 3);
            let bound = fx[dx] + fy[dy] + fz[dz];
            if best.is_some_and(|b| bound > b.0 + 1e-9 * (1.0 + b.0)) {
                return;
            }
            let k = (kx + dx as i32 - 1, ky + dy as i32 - 1, kz + dz as i32 - 1);
            let Some(v) = self.voxels.get(&k) else {
                return;
            };
            for (j, p) in v.iter().enumerate() {
                let d = (p - q).norm_squared();
                if best.is_none_or(|b| d < b.0 || (d == b.0 && (offset, j) < (b.1, b.2))) {
                    *best = Some((d, offset, j, *p));
                }
            }
        };
        // The own voxel (offset 13) first, then the others in order.
        search(13, &mut best);
        for offset in (0..27).filter(|&o| o != 13) {
            search(offset, &mut best);
        }
        best.map(|(d, _, _, p)| (p, d))
    }

    /// [`VoxelMap::nearest`] without pruning: all 27 voxels in order (the reference the
    /// tests and the benchmark hold it to).
    pub fn nearest_exhaustive(&self, q: &Point3<f64>) -> Option<(Point3<f64>, f64)> {
        let (kx, ky, kz) = key(q, self.size);
        let mut best: Option<(Point3<f64>, f64)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(v) = self.voxels.get(&(kx + dx, ky + dy, kz + dz)) else {
                        continue;
                    };
                    for p in v {
                        let d = (p - q).norm_squared();
                        if best.is_none_or(|(_, b)| d < b) {
                            best = Some((*p, d));
                        }
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pruned_search_finds_what_the_exhaustive_one_does() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for (size, max) in [(1.0, 20), (0.5, 3), (2.0, 1)] {
            let mut m = VoxelMap::new(size, max);
            // Clustered points (a surface's), some on a lattice (exact ties), some scattered.
            let pts: Vec<Point3<f64>> = (0..3000)
                .map(|i| match i % 3 {
                    0 => Point3::new(
                        f64::from(rng.random_range(-8..8)) * 0.25,
                        f64::from(rng.random_range(-8..8)) * 0.25,
                        0.0,
                    ),
                    _ => Point3::new(
                        rng.random_range(-5.0..5.0),
                        rng.random_range(-5.0..5.0),
                        rng.random_range(-1.0..1.0),
                    ),
                })
                .collect();
            m.add(&pts, &Isometry3::identity());
            for i in 0..4000 {
                let q = if i % 4 == 0 {
                    Point3::new(
                        f64::from(rng.random_range(-8..8)) * 0.125,
                        f64::from(rng.random_range(-8..8)) * 0.125,
                        0.125,
                    )
                } else {
                    Point3::new(
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-2.0..2.0),
                    )
                };
                assert_eq!(m.nearest(&q), m.nearest_exhaustive(&q), "{q:?} size {size}");
            }
        }
    }

    #[test]
    fn nearest_neighbours_and_limits() {
        let mut m = VoxelMap::new(1.0, 2);
        let pts = [
            Point3::new(0.1, 0.1, 0.1),
            Point3::new(0.2, 0.1, 0.1),
            Point3::new(0.3, 0.1, 0.1), // a third in the voxel: not kept
            Point3::new(5.5, 0.0, 0.0),
        ];
        m.add(&pts, &Isometry3::identity());
        assert_eq!(m.len(), 3);
        let (p, d) = m.nearest(&Point3::new(0.9, 0.1, 0.1)).unwrap();
        assert_eq!(p, pts[1]);
        assert!((d - 0.49).abs() < 1e-12);
        // A neighbour voxel is searched; two voxels away is not.
        assert!(m.nearest(&Point3::new(4.6, 0.0, 0.0)).is_some());
        assert!(m.nearest(&Point3::new(3.2, 0.0, 0.0)).is_none());
        // Negative coordinates floor, not truncate.
        let mut n = VoxelMap::new(1.0, 5);
        n.add(&[Point3::new(-0.5, -0.5, -0.5)], &Isometry3::identity());
        assert!(n.nearest(&Point3::new(-1.9, -0.5, -0.5)).is_some());
        assert!(n.nearest(&Point3::new(-2.1, -0.5, -0.5)).is_none());
        m.keep_within(&Point3::origin(), 2.0);
        // Pruned and exhaustive searches agree, ties included.
        let mut t = VoxelMap::new(1.0, 20);
        let ties = [
            Point3::new(1.5, 0.5, 0.5),
            Point3::new(-0.5, 0.5, 0.5),
            Point3::new(0.5, 1.5, 0.5),
        ];
        t.add(&ties, &Isometry3::identity());
        let q = Point3::new(0.5, 0.5, 0.5);
        assert_eq!(t.nearest(&q), t.nearest_exhaustive(&q));
        assert_eq!(
            t.nearest(&q).unwrap().0,
            ties[1],
            "the first in search order"
        );
        assert_eq!(m.len(), 2);
        assert_eq!(
            downsample(&pts, 1.0),
            vec![pts[0], pts[3]],
            "the first point of each voxel"
        );
    }
}
