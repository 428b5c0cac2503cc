//! The seam between simulator and fusion: a simulated scan becomes the plain inputs the
//! fusion takes — points in the world frame as the *estimated* pose places them, and the
//! laser origins — exactly what a recorded scan with a localisation would give.

use dsgrid_sim::{Frame, Scan};
use nalgebra::Point3;

/// A scan as the fusion takes it: world points and the laser origin.
pub type WorldScan = (Vec<Point3<f32>>, [Point3<f32>; 1]);

/// Points and laser origin of a scan in the world frame of the estimated sensor pose.
pub fn estimated_world_points(scan: &Scan) -> WorldScan {
    let pose = &scan.world_from_sensor_estimated;
    let points = scan.points_in_sensor.iter().map(|p| pose * p).collect();
    (points, [pose.translation.vector.into()])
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
