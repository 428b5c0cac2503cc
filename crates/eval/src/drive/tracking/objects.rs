//! The objects a tracker found, per frame: its dynamic cells' clusters as a CSV table
//! (`dsgrid run` on a scenario writes `objects.csv`, on a recording `tracking.csv`).

use std::path::Path;

use dsgrid_fusion::cluster::Cluster;

use crate::EvalError;

/// Writes `clusters` — (frame, time, cluster) in frame order — to `path` (atomically): per
/// row the frame, its time, the cluster's number in the frame, its dynamic-mass-weighted
/// centroid (m) and mean velocity (m/s), its cells and its dynamic mass.
pub fn write_objects(path: &Path, clusters: &[(usize, f64, Cluster)]) -> Result<(), EvalError> {
    let mut csv = String::from("frame,time_s,cluster,x_m,y_m,vx_mps,vy_mps,cells,dynamic_mass\n");
    let mut k_in_frame = (usize::MAX, 0);
    for (frame, t, c) in clusters {
        if k_in_frame.0 != *frame {
            k_in_frame = (*frame, 0);
        }
        csv.push_str(&format!(
            "{frame},{t:.6},{},{:.3},{:.3},{:.3},{:.3},{},{:.4}\n",
            k_in_frame.1,
            c.centroid[0],
            c.centroid[1],
            c.velocity[0],
            c.velocity[1],
            c.cells.len(),
            c.mass
        ));
        k_in_frame.1 += 1;
    }
    dsgrid_io::temp::write_atomic(path, csv.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Clusters are numbered within their frame, one row each, the numbers as written.
    #[test]
    fn clusters_are_numbered_within_their_frame() {
        let c = |x: f64| Cluster {
            cells: vec![1, 2],
            velocity: [1.5, -0.25],
            centroid: [x, 2.0],
            footprint: [x, 2.0, x, 2.0],
            mass: 0.75,
        };
        let dir = std::env::temp_dir().join(format!("dsgrid-objects-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("objects.csv");
        write_objects(
            &path,
            &[(0, 0.0, c(1.0)), (0, 0.0, c(2.0)), (3, 0.3, c(4.0))],
        )
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[2], "0,0.000000,1,2.000,2.000,1.500,-0.250,2,0.7500");
        assert!(lines[3].starts_with("3,0.300000,0,4.000,"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
