//! Velodyne VLP-16 geometry and firing timing (SPEC §1, thesis App. C).
//!
//! The sensor spins clockwise seen from above. One *firing sequence* fires the 16 lasers one
//! after the other, 2.304 µs apart, in the order of [`ELEVATIONS_DEG`]; a revolution holds
//! `azimuth_steps(rotation_hz)` sequences: 1800 at 10 Hz (0.2°), 3600 at 5 Hz, 900 at 20 Hz,
//! because the sensor fires at a fixed rate (horizontal resolution = 0.02° · rotation_hz).
//! The real sensor's sequence period is 55.296 µs; here the period is one revolution divided
//! by the number of steps (55.56 µs at 10 Hz) so that one frame is exactly one revolution
//! with an integral number of columns. Within a sequence each laser's azimuth advances with
//! the rotation, as the real sensor's interpolated azimuths do.
//!
//! Frames: the sensor frame is x forward, y left, z up; azimuth is measured in its xy plane
//! counter-clockwise from +x (REP-103), in radians in [0, 2π). Ring numbers follow the usual
//! Velodyne point type: ordered by elevation, ring 0 = −15°, ring 15 = +15°.

use std::f64::consts::TAU;

use nalgebra::Vector3;

/// Number of lasers.
pub const LASERS: usize = 16;

/// Elevation of each laser id in firing order, degrees.
pub const ELEVATIONS_DEG: [f32; LASERS] = [
    -15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0, 15.0,
];

/// Time between two lasers of one firing sequence, seconds.
pub const LASER_INTERVAL_S: f64 = 2.304e-6;

/// Period of one 16-laser firing sequence of the real sensor (two per data block), seconds.
pub const FIRING_CYCLE_S: f64 = 55.296e-6;

/// Largest range of the sensor, metres.
pub const MAX_RANGE_M: f32 = 100.0;

/// Ring (elevation order, 0 = −15°) of each laser id.
pub const RINGS: [u8; LASERS] = {
    let mut rings = [0u8; LASERS];
    let mut k = 0;
    while k < LASERS {
        rings[k] = ((ELEVATIONS_DEG[k] as i32 + 15) / 2) as u8;
        k += 1;
    }
    rings
};

/// Ring (elevation order, 0 = −15°) of a laser id.
pub fn ring_of_laser(laser: usize) -> u8 {
    RINGS[laser]
}

/// Number of azimuth steps (firing sequences) per revolution at a rotation rate:
/// 360° / (0.02° · rotation_hz), i.e. 1800 at 10 Hz.
pub fn azimuth_steps(rotation_hz: f32) -> usize {
    (360.0 / (0.02 * f64::from(rotation_hz))).round() as usize
}

/// Firing timing of one sensor at a rotation rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Firing {
    /// Rotations per second.
    pub rotation_hz: f64,
    /// Firing sequences (azimuth steps) per revolution.
    pub steps: usize,
}

impl Firing {
    /// Timing at `rotation_hz`.
    pub fn new(rotation_hz: f32) -> Firing {
        Firing {
            rotation_hz: f64::from(rotation_hz),
            steps: azimuth_steps(rotation_hz),
        }
    }

    /// Duration of one revolution in seconds.
    pub fn revolution_s(&self) -> f64 {
        1.0 / self.rotation_hz
    }

    /// Rays per revolution (steps × 16).
    pub fn rays(&self) -> usize {
        self.steps * LASERS
    }

    /// Firing time of laser `laser` in column `step`, seconds after the frame start.
    pub fn time_offset(&self, step: usize, laser: usize) -> f64 {
        step as f64 * self.revolution_s() / self.steps as f64 + laser as f64 * LASER_INTERVAL_S
    }

    /// Azimuth of a firing, radians in [0, 2π): clockwise rotation from +x at the frame start.
    pub fn azimuth(&self, step: usize, laser: usize) -> f64 {
        (-TAU * self.rotation_hz * self.time_offset(step, laser)).rem_euclid(TAU)
    }

    /// Unit direction of a firing in the sensor frame.
    pub fn direction(&self, step: usize, laser: usize) -> Vector3<f64> {
        let az = self.azimuth(step, laser);
        let el = f64::from(ELEVATIONS_DEG[laser]).to_radians();
        Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_are_a_permutation_ordered_by_elevation() {
        let mut rings: Vec<u8> = (0..LASERS).map(ring_of_laser).collect();
        assert_eq!(rings[0], 0);
        assert_eq!(rings[1], 8);
        assert_eq!(rings[15], 15);
        rings.sort_unstable();
        assert_eq!(rings, (0..16).collect::<Vec<u8>>());
    }

    #[test]
    fn resolution_scales_with_rotation_rate() {
        assert_eq!(azimuth_steps(10.0), 1800);
        assert_eq!(azimuth_steps(5.0), 3600);
        assert_eq!(azimuth_steps(20.0), 900);
        let f = Firing::new(10.0);
        let step = f.azimuth(0, 0) - f.azimuth(1, 0) + TAU;
        assert!(
            (step.to_degrees() - 0.2).abs() < 1e-9,
            "{}",
            step.to_degrees()
        );
        // The sequence fits well inside one column.
        assert!(f.time_offset(0, 15) < f.time_offset(1, 0));
    }
}
