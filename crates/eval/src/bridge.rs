//! The seam between simulator and fusion: a simulated scan becomes the plain inputs the
//! fusion takes — points in the world frame as the *estimated* pose places them, each at its
//! firing time (deskewed with the sensor's motion over the revolution, as odometry gives
//! it), and the laser origins — exactly what a recorded scan with a localisation would give.

use dsgrid_fusion::deskew::Sweep;
use dsgrid_sim::{Frame, Scan};
use nalgebra::{Isometry3, Point3};

/// A scan as the fusion takes it: world points and the laser origins (one for all where the
/// sensor did not move over the sweep, else one per point).
pub type WorldScan = (Vec<Point3<f32>>, Vec<Point3<f32>>);

/// Points and laser origins of a scan in the world frame of the estimated sensor pose.
pub fn estimated_world_points(scan: &Scan) -> WorldScan {
    placed(scan, scan.world_from_sensor_estimated)
}

/// A scan's points and origins with the sensor at `pose` at the frame time, each return
/// placed at its firing time by the sensor's path over the revolution.
pub fn placed(scan: &Scan, pose: Isometry3<f32>) -> WorldScan {
    let knots = scan.sensor_path.iter().map(|m| pose * m).collect();
    let knots = if scan.sensor_path.is_empty() {
        vec![pose]
    } else {
        knots
    };
    Sweep::from_knots(0.0, scan.sweep_s, knots).place_all(&scan.points_in_sensor, &scan.time_offset)
}

/// Every scan of a frame as [`estimated_world_points`] gives it.
pub fn estimated_scans(frame: &Frame) -> Vec<WorldScan> {
    frame.scans.iter().map(estimated_world_points).collect()
}

/// The scans with the self-filter applied (the same points every algorithm gets).
pub fn self_filtered(
    scans: Vec<WorldScan>,
    filter: &dsgrid_fusion::self_filter::SelfFilter,
) -> Vec<WorldScan> {
    if filter.is_off() {
        return scans;
    }
    scans
        .into_iter()
        .map(|(points, origin)| {
            let (mut kept, mut origins) = (Vec::new(), Vec::new());
            filter.apply(&points, &origin, &mut kept, &mut origins);
            (kept, origin)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_scan_taken_in_a_turn_at_speed_is_placed_where_its_returns_were_measured() {
        // The traffic drive's ego in its 12 m turn at 10 m/s, placed with its true pose at
        // the frame time: deskewed, every return lands where the simulator measured it (its
        // true world point at the firing instant); with the one pose, up to a metre off.
        let mut s = crate::scenarios::bundled("traffic").unwrap().unwrap();
        s.ego.pose_error = dsgrid_sim::scenario::PoseError::None;
        let sim = dsgrid_sim::Simulator::new(&s);
        let frame = sim.frame(70);
        let path = &frame.scans[0].sensor_path;
        let turning = path[path.len() - 1].rotation.angle();
        assert!(turning > 0.05, "{turning}");
        for scan in &frame.scans {
            let (points, origins) = super::placed(scan, scan.world_from_sensor);
            assert_eq!((points.len(), origins.len()), (scan.len(), scan.len()));
            let worst = |placed: &[nalgebra::Point3<f32>]| {
                placed
                    .iter()
                    .zip(&scan.points_in_world)
                    .map(|(p, q)| (p - q).norm())
                    .fold(0.0f32, f32::max)
            };
            let rigid: Vec<_> = scan
                .points_in_sensor
                .iter()
                .map(|p| scan.world_from_sensor * p)
                .collect();
            let (deskewed, one_pose) = (worst(&points), worst(&rigid));
            assert!(deskewed < 0.005 && one_pose > 0.8, "{deskewed} {one_pose}");
            // The origins follow the sensor: the last return's about a metre from the first's.
            let moved = (origins[origins.len() - 1] - origins[0]).norm();
            assert!((0.9..1.2).contains(&moved), "{moved}");
        }
    }

    #[test]
    fn the_sweeps_default_columns_are_the_simulators_firing_cycles() {
        let firing = dsgrid_sim::lidar::Firing::new(10.0);
        assert_eq!(
            dsgrid_fusion::sensor_model::VLP16_COLUMNS,
            firing.max_columns()
        );
        assert_eq!(
            dsgrid_fusion::sensor_model::FreeSpaceParams::default().azimuth_bins,
            firing.max_columns()
        );
    }
}
