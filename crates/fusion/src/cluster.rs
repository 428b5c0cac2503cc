//! Connected components of grid cells (8-connectivity): dynamic cells grouped into objects
//! with their weight-averaged velocity (thesis Fig. 4.10), and the "car counter" on the
//! static obstacle map (App. D).

use crate::grid::GridGeometry;
use crate::tracker::CellVelocity;

/// Groups cells (row-major indices, any order) into 8-connected components; each component
/// is sorted, components are ordered by their first cell.
pub fn connected_components(cells: &[u32], geometry: &GridGeometry) -> Vec<Vec<u32>> {
    let mut sorted: Vec<u32> = cells.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let n = sorted.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let w = geometry.width as i64;
    let h = geometry.height as i64;
    for (i, &c) in sorted.iter().enumerate() {
        let (x, y) = (c as i64 % w, c as i64 / w);
        // Neighbours with a larger index: right, and the row above.
        for (dx, dy) in [(1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                continue;
            }
            let nc = (ny * w + nx) as u32;
            if let Ok(j) = sorted.binary_search(&nc) {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<u32>> = std::collections::BTreeMap::new();
    for (i, &c) in sorted.iter().enumerate() {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(c);
    }
    groups.into_values().collect()
}

/// A cluster of dynamic cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// The cells, sorted.
    pub cells: Vec<u32>,
    /// Dynamic-mass-weighted mean velocity of the cells' estimates, m/s.
    pub velocity: [f64; 2],
    /// Dynamic-mass-weighted centroid, world metres.
    pub centroid: [f64; 2],
    /// Axis-aligned footprint (x_min, y_min, x_max, y_max), world metres.
    pub footprint: [f64; 4],
    /// Total dynamic mass.
    pub mass: f64,
}

/// Clusters cell velocity estimates into objects.
pub fn cluster_velocities(cells: &[CellVelocity], geometry: &GridGeometry) -> Vec<Cluster> {
    let index: Vec<u32> = cells.iter().map(|c| c.index).collect();
    let by_cell: std::collections::HashMap<u32, &CellVelocity> =
        cells.iter().map(|c| (c.index, c)).collect();
    connected_components(&index, geometry)
        .into_iter()
        .map(|group| {
            let (mut m, mut vx, mut vy, mut cx, mut cy) = (0.0, 0.0, 0.0, 0.0, 0.0);
            let mut fp = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
            for c in &group {
                let v = by_cell[c];
                let (ix, iy) = geometry.cell_of_index(*c as usize);
                let (x, y) = geometry.center_of(ix, iy);
                m += v.dynamic_mass;
                vx += v.dynamic_mass * v.mean[0];
                vy += v.dynamic_mass * v.mean[1];
                cx += v.dynamic_mass * x;
                cy += v.dynamic_mass * y;
                let r = geometry.resolution / 2.0;
                fp = [
                    fp[0].min(x - r),
                    fp[1].min(y - r),
                    fp[2].max(x + r),
                    fp[3].max(y + r),
                ];
            }
            let m1 = m.max(1e-12);
            Cluster {
                cells: group,
                velocity: [vx / m1, vy / m1],
                centroid: [cx / m1, cy / m1],
                footprint: fp,
                mass: m,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_with_diagonal_contact_and_row_wrap() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 1.0,
            width: 5,
            height: 4,
        };
        // Object A: (0,0), (1,1) diagonal; object B: (4,0) — not joined to (0,1) across the
        // row end; object C: (3,3).
        let cells = [0, 6, 4, 5 * 3 + 3];
        let comps = connected_components(&cells, &g);
        assert_eq!(comps, vec![vec![0, 6], vec![4], vec![18]]);
        assert_eq!(connected_components(&[], &g).len(), 0);
    }

    #[test]
    fn clusters_carry_mass_weighted_velocity_centroid_and_footprint() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.5,
            width: 10,
            height: 10,
        };
        let cv = |index: u32, m: f64, v: [f64; 2]| CellVelocity {
            index,
            dynamic_mass: m,
            mean: v,
            covariance: [[0.0; 2]; 2],
        };
        // Object A: cells (1,1) and (2,1); object B: cell (7,7).
        let cells = [
            cv(11, 0.75, [2.0, 0.0]),
            cv(12, 0.25, [6.0, 4.0]),
            cv(77, 0.5, [-1.0, 1.0]),
        ];
        let clusters = cluster_velocities(&cells, &g);
        assert_eq!(clusters.len(), 2);
        let a = &clusters[0];
        assert_eq!(a.cells, vec![11, 12]);
        assert!((a.mass - 1.0).abs() < 1e-12);
        assert!((a.velocity[0] - 3.0).abs() < 1e-12 && (a.velocity[1] - 1.0).abs() < 1e-12);
        // Centres (0.75, 0.75) and (1.25, 0.75), weighted 3:1.
        assert!((a.centroid[0] - 0.875).abs() < 1e-12 && (a.centroid[1] - 0.75).abs() < 1e-12);
        assert_eq!(a.footprint, [0.5, 0.5, 1.5, 1.0]);
        assert_eq!(clusters[1].cells, vec![77]);
        assert_eq!(clusters[1].velocity, [-1.0, 1.0]);
    }
}
