//! Points in a voxel hash: the local map of the odometry (KISS-ICP's "VoxelHashMap") and
//! voxel downsampling.
//!
//! Space is cut into cubes of side `size`; each voxel keeps at most `max_points` points
//! (the first that arrived: later ones add nothing the voxel does not already show). A
//! nearest-neighbour query looks through the 27 voxels around the query's, so it is exact
//! within `size` and a lower bound of the distance beyond.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3};

/// Integer voxel coordinates.
type Key = (i32, i32, i32);

fn key(p: &Point3<f64>, size: f64) -> Key {
    (
        (p.x / size).floor() as i32,
        (p.y / size).floor() as i32,
        (p.z / size).floor() as i32,
    )
}

/// One point per voxel of side `size`: the first of each, in input order (deterministic).
pub fn downsample(points: &[Point3<f64>], size: f64) -> Vec<Point3<f64>> {
    let mut seen = std::collections::HashSet::with_capacity(points.len() / 4);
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
    voxels: HashMap<Key, Vec<Point3<f64>>>,
}

impl VoxelMap {
    /// An empty map of voxels of side `size` metres holding at most `max_points` each.
    pub fn new(size: f64, max_points: usize) -> VoxelMap {
        VoxelMap {
            size,
            max_points,
            voxels: HashMap::new(),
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
    /// distance.
    pub fn nearest(&self, q: &Point3<f64>) -> Option<(Point3<f64>, f64)> {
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
        assert_eq!(m.len(), 2);
        assert_eq!(
            downsample(&pts, 1.0),
            vec![pts[0], pts[3]],
            "the first point of each voxel"
        );
    }
}
