//! Velodyne geometry and firing timing (METHOD.md §1, thesis App. C, the sensors' manuals).
//!
//! The sensor spins clockwise seen from above. One *firing cycle* fires every laser once, in
//! laser-id order at the model's offsets ([`Model::firing_us`]: 2.304 µs apart on the
//! VLP-16, 1.152 µs on the HDL-32E, in pairs 2.304 µs apart on the VLP-32C); the cycles follow
//! each other every [`Firing::cycle_s`] (55.296 µs on the VLP-16 and VLP-32C, 46.08 µs on the
//! HDL-32E) whatever the rotation rate, so the horizontal resolution is
//! 360° · rotation_hz · cycle (0.199° for a VLP-16 at 10 Hz) and a revolution holds
//! 1 / (rotation_hz · cycle) cycles — 1808.45 for a VLP-16 at 10 Hz, not a whole number. The
//! cycles run on from frame to frame: cycle c fires at c · cycle after the first frame's
//! start, and a frame (one revolution) is the cycles that fire within it, so it holds 1808 or
//! 1809 of them and its firing azimuths drift from one turn to the next, as a real sensor's
//! do. Within a cycle each laser's azimuth advances with the rotation, as the real sensor's
//! interpolated azimuths do, and is turned by the laser's azimuth offset (the VLP-32C's
//! ±1.4° and ±4.2°); each laser fires from its own origin, on the sensor's axis at the
//! laser's vertical offset (+11.2 mm for the VLP-16's −15° laser … −11.2 mm for +15°). Every
//! count and time of the firing derives from [`Firing`]; the tables are
//! [`dsgrid_formats::velodyne::model`]'s, the same the decoder reads.
//!
//! Frames: the sensor frame is x forward, y left, z up; azimuth is measured in its xy plane
//! counter-clockwise from +x (REP-103), in radians in [0, 2π). Ring numbers follow the usual
//! Velodyne point type: ordered by elevation, ring 0 the lowest laser.

use std::f64::consts::TAU;

use nalgebra::Vector3;

pub use dsgrid_formats::velodyne::model::vlp16::{
    ELEVATIONS_DEG, FIRING_CYCLE_S, LASERS, LASER_INTERVAL_S,
};
pub use dsgrid_formats::velodyne::Model;

/// Largest range of the sensor, metres.
pub const MAX_RANGE_M: f32 = 100.0;

/// Most lasers of any model (the packet's 32 channels).
pub const MAX_LASERS: usize = 32;

/// Ring (elevation order, 0 = −15°) of each VLP-16 laser id.
pub const RINGS: [u8; LASERS] = {
    let mut rings = [0u8; LASERS];
    let mut k = 0;
    while k < LASERS {
        rings[k] = ((ELEVATIONS_DEG[k] as i32 + 15) / 2) as u8;
        k += 1;
    }
    rings
};

/// Ring (elevation order, 0 = −15°) of a VLP-16 laser id.
pub fn ring_of_laser(laser: usize) -> u8 {
    RINGS[laser]
}

/// Firing timing of one sensor model at a rotation rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Firing {
    /// Rotations per second.
    pub rotation_hz: f64,
    /// The sensor model whose lasers fire.
    pub model: Model,
}

impl Firing {
    /// A VLP-16's timing at `rotation_hz`.
    pub fn new(rotation_hz: f32) -> Firing {
        Firing::of(Model::Vlp16, rotation_hz)
    }

    /// `model`'s timing at `rotation_hz`.
    pub fn of(model: Model, rotation_hz: f32) -> Firing {
        Firing {
            rotation_hz: f64::from(rotation_hz),
            model,
        }
    }

    /// Lasers fired per cycle.
    pub fn lasers(&self) -> usize {
        self.model.lasers().len()
    }

    /// Time between two firing cycles, seconds (55.296 µs on the VLP-16).
    pub fn cycle_s(&self) -> f64 {
        self.model.block_us() * 1e-6 / self.model.sequences_per_block() as f64
    }

    /// Time from a cycle's first firing to laser `laser`'s, seconds.
    pub fn laser_s(&self, laser: usize) -> f64 {
        self.model.firing_us(laser) * 1e-6
    }

    /// Duration of one revolution (one frame) in seconds.
    pub fn revolution_s(&self) -> f64 {
        1.0 / self.rotation_hz
    }

    /// Firing cycles per revolution (1808.45 for a VLP-16 at 10 Hz).
    pub fn cycles_per_revolution(&self) -> f64 {
        self.revolution_s() / self.cycle_s()
    }

    /// Horizontal angle between two cycles in degrees (0.199° for a VLP-16 at 10 Hz).
    pub fn resolution_deg(&self) -> f64 {
        360.0 * self.rotation_hz * self.cycle_s()
    }

    /// The global indices of the cycles of frame `frame`: those that fire in
    /// [frame · T, (frame + 1) · T) after the first frame's start, T one revolution. A cycle
    /// exactly at a frame's start belongs to that frame (within 10⁻⁷ of a cycle: the
    /// boundary is computed in floating point).
    pub fn frame_cycles(&self, frame: usize) -> std::ops::Range<u64> {
        let r = self.cycles_per_revolution();
        let first = |k: usize| (k as f64 * r - 1e-7).ceil().max(0.0) as u64;
        first(frame)..first(frame + 1)
    }

    /// Most cycles any frame holds (⌈cycles per revolution⌉).
    pub fn max_columns(&self) -> usize {
        self.cycles_per_revolution().ceil() as usize
    }

    /// Most rays any frame holds (columns × lasers).
    pub fn rays(&self) -> usize {
        self.max_columns() * self.lasers()
    }

    /// Firing time of laser `laser` of global cycle `cycle`, seconds after the start of
    /// frame `frame`.
    pub fn time_offset(&self, frame: usize, cycle: u64, laser: usize) -> f64 {
        cycle as f64 * self.cycle_s() - frame as f64 * self.revolution_s() + self.laser_s(laser)
    }

    /// Azimuth of the rotation `offset` seconds after a frame's start, radians in [0, 2π):
    /// clockwise rotation from +x (every frame starts at azimuth 0).
    pub fn azimuth_at(&self, offset: f64) -> f64 {
        (-TAU * self.rotation_hz * offset).rem_euclid(TAU)
    }

    /// Unit direction in the sensor frame of laser `laser` fired when the rotation stands at
    /// `azimuth` (its azimuth offset turns it from there).
    pub fn direction(&self, azimuth: f64, laser: usize) -> Vector3<f64> {
        let l = self.model.lasers()[laser];
        let el = f64::from(l.elevation_deg).to_radians();
        let az = azimuth + f64::from(l.azimuth_offset_deg).to_radians();
        Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    }

    /// Height of laser `laser`'s origin above the sensor's origin, metres.
    pub fn vertical_offset(&self, laser: usize) -> f32 {
        self.model.lasers()[laser].vertical_offset_m
    }

    /// Largest distance of a laser's origin from the sensor's origin, metres.
    pub fn origin_spread(&self) -> f32 {
        self.model
            .lasers()
            .iter()
            .map(|l| l.vertical_offset_m.abs())
            .fold(0.0, f32::max)
    }

    /// Ring (elevation order, 0 the lowest) of laser `laser`.
    pub fn ring(&self, laser: usize) -> u8 {
        self.model.ring(laser) as u8
    }
}

/// The rays of one sensor in one frame, column by column (one column per firing cycle):
/// directions, azimuths and firing times, computed with one sine and cosine per column.
#[derive(Debug, Clone)]
pub struct FrameRays {
    /// Global indices of the frame's cycles ([`Firing::frame_cycles`]).
    pub cycles: std::ops::Range<u64>,
    /// Per column: firing time of its first laser after the frame start (s), and the cosine
    /// and sine of the rotation's azimuth then.
    columns: Vec<(f64, f64, f64)>,
    /// Per laser: (time after the column's first laser, cos and sin of its azimuth lag and
    /// offset, cos and sin of its elevation, its azimuth offset in radians).
    lasers: Vec<(f64, f64, f64, f64, f64, f64)>,
    rotation_hz: f64,
}

impl FrameRays {
    /// The rays of frame `frame` under `firing`.
    pub fn new(firing: &Firing, frame: usize) -> FrameRays {
        let cycles = firing.frame_cycles(frame);
        let columns = cycles
            .clone()
            .map(|c| {
                let t = firing.time_offset(frame, c, 0);
                let (s, co) = firing.azimuth_at(t).sin_cos();
                (t, co, s)
            })
            .collect();
        let lasers = firing
            .model
            .lasers()
            .iter()
            .enumerate()
            .map(|(l, laser)| {
                let dt = firing.laser_s(l);
                let offset = f64::from(laser.azimuth_offset_deg).to_radians();
                let (ls, lc) = (-TAU * firing.rotation_hz * dt + offset).sin_cos();
                let (es, ec) = f64::from(laser.elevation_deg).to_radians().sin_cos();
                (dt, lc, ls, ec, es, offset)
            })
            .collect();
        FrameRays {
            cycles,
            columns,
            lasers,
            rotation_hz: firing.rotation_hz,
        }
    }

    /// Columns (firing cycles) in the frame.
    pub fn columns(&self) -> usize {
        self.columns.len()
    }

    /// Lasers per column.
    pub fn lasers(&self) -> usize {
        self.lasers.len()
    }

    /// Firing time of laser `laser` of column `column`, seconds after the frame start.
    pub fn time_offset(&self, column: usize, laser: usize) -> f64 {
        self.columns[column].0 + self.lasers[laser].0
    }

    /// Azimuth of a ray, radians in [0, 2π): the rotation's at its firing time
    /// ([`Firing::azimuth_at`]) turned by the laser's azimuth offset.
    pub fn azimuth(&self, column: usize, laser: usize) -> f64 {
        (-TAU * self.rotation_hz * self.time_offset(column, laser) + self.lasers[laser].5)
            .rem_euclid(TAU)
    }

    /// Unit direction of a ray in the sensor frame.
    pub fn direction(&self, column: usize, laser: usize) -> Vector3<f64> {
        let (_, c0, s0) = self.columns[column];
        let (_, lc, ls, ec, es, _) = self.lasers[laser];
        let (c, s) = (c0 * lc - s0 * ls, s0 * lc + c0 * ls);
        Vector3::new(ec * c, ec * s, es)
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
    fn datasheet_timing_cycles_run_on_across_frames() {
        let f = Firing::new(10.0);
        assert!((f.cycles_per_revolution() - 1_808.449_074).abs() < 1e-6);
        assert!((f.resolution_deg() - 0.199_066).abs() < 1e-6);
        assert_eq!(f.max_columns(), 1809);
        // Frames tile the cycles without gap or overlap and hold 1808 or 1809 of them;
        // 216 frames hold exactly 390,625 (216 · 1e8 / 55,296).
        let mut next = 0;
        let mut counts = std::collections::BTreeMap::new();
        for k in 0..216 {
            let c = f.frame_cycles(k);
            assert_eq!(c.start, next, "frame {k}");
            next = c.end;
            *counts.entry(c.end - c.start).or_insert(0) += 1;
        }
        assert_eq!(next, 390_625);
        assert_eq!(
            counts.keys().copied().collect::<Vec<u64>>(),
            vec![1808, 1809]
        );
        // Frame 216 starts exactly on a cycle: that cycle is its first, at offset 0.
        assert_eq!(f.frame_cycles(216).start, 390_625);
        assert!(f.time_offset(216, 390_625, 0).abs() < 1e-9);
        // The first azimuths drift from turn to turn (cycle 1809 fires 0.449 cycles late
        // into frame 1).
        let c1 = f.frame_cycles(1).start;
        assert_eq!(c1, 1809);
        let az = f.azimuth_at(f.time_offset(1, c1, 0));
        assert!(
            ((TAU - az).to_degrees() - 0.551 * 0.199_066).abs() < 1e-3,
            "{az}"
        );
        // Lasers of a cycle are 2.304 µs apart, consecutive cycles 55.296 µs.
        assert!((f.time_offset(0, 0, 15) - 15.0 * 2.304e-6).abs() < 1e-15);
        assert!((f.time_offset(0, 1, 0) - 55.296e-6).abs() < 1e-15);
        // Other rates: the same cycle period, other resolutions.
        assert!((Firing::new(5.0).resolution_deg() - 0.099_533).abs() < 1e-6);
        assert_eq!(Firing::new(20.0).max_columns(), 905);
    }

    #[test]
    fn every_model_counts_its_rays_and_turns_its_lasers_by_their_offsets() {
        assert_eq!(Firing::new(10.0).rays(), 1809 * 16);
        assert_eq!(Firing::of(Model::Hdl32e, 10.0).rays(), 2171 * 32);
        assert_eq!(Firing::of(Model::Vlp32c, 20.0).rays(), 905 * 32);
        // The lasers' origins: the VLP-16's reach 11.2 mm from the sensor's.
        assert!((Firing::new(10.0).origin_spread() - 0.01123).abs() < 1e-4);
        let hdl = Firing::of(Model::Hdl32e, 10.0);
        let widest = Model::Hdl32e
            .lasers()
            .iter()
            .map(|l| l.vertical_offset_m.abs())
            .fold(0.0, f32::max);
        assert_eq!(hdl.origin_spread(), widest);
        // A VLP-32C laser's ray is the rotation's azimuth turned by its offset (±1.4° or
        // ±4.2°), from the frame's rays and from the firing alone.
        let f = Firing::of(Model::Vlp32c, 10.0);
        let rays = FrameRays::new(&f, 0);
        for laser in [0, 1, 2, 3, 31] {
            let offset = f64::from(Model::Vlp32c.lasers()[laser].azimuth_offset_deg);
            assert!(offset.abs() > 1.0, "laser {laser}: {offset}");
            let rotation = f.azimuth_at(rays.time_offset(7, laser));
            let d = rays.direction(7, laser);
            let az = d.y.atan2(d.x).rem_euclid(TAU);
            let turned = (rotation + offset.to_radians()).rem_euclid(TAU);
            let apart = |a: f64, b: f64| {
                let d = (a - b).abs();
                d.min(TAU - d)
            };
            assert!(apart(az, turned) < 1e-9, "laser {laser}");
            assert!(apart(rays.azimuth(7, laser), turned) < 1e-9);
            assert!((f.direction(rotation, laser) - d).norm() < 1e-12);
        }
    }

    #[test]
    fn frame_rays_follow_the_firing() {
        let f = Firing::new(10.0);
        for frame in [0usize, 1, 7, 215, 216] {
            let rays = FrameRays::new(&f, frame);
            let cycles = f.frame_cycles(frame);
            assert_eq!(rays.columns() as u64, cycles.end - cycles.start);
            for (col, cycle) in cycles.enumerate().step_by(97) {
                for laser in 0..LASERS {
                    let t = f.time_offset(frame, cycle, laser);
                    assert!((rays.time_offset(col, laser) - t).abs() < 1e-12);
                    let az = f.azimuth_at(t);
                    let d = (rays.azimuth(col, laser) - az).abs();
                    assert!(d.min(TAU - d) < 1e-9);
                    let exact = f.direction(az, laser);
                    assert!((rays.direction(col, laser) - exact).norm() < 1e-12);
                }
            }
        }
    }
}
