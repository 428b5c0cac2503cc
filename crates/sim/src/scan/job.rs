//! A scan's preparation: what the sensor is, where it is, the movers frozen at the frame
//! time (without skew), each column's reported azimuth error; the shot a ray makes.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::lidar::{Firing, FrameRays};
use crate::scenario::{Intensity, Vlp16};
use crate::sensor_errors::{Part, SensorErrors, Unit};
use crate::streams::STREAM_JITTER;
use crate::world::{Hit, Placed, Scene};

/// Columns per parallel work item.
pub(super) const CHUNK_COLUMNS: usize = 60;

/// Neighbouring returns of a ring further apart in range than this, metres, are a depth
/// edge that the beams' footprints may straddle (or one returns and the other not).
pub const EDGE_M: f32 = 0.1;

/// One ray of a column: where it goes, what it hit, its random draws.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Shot {
    pub(super) dir: Vector3<f32>,
    pub(super) origin: Point3<f32>,
    pub(super) hit: Option<Hit>,
    /// Lost by `dropout` (not cast).
    pub(super) lost: bool,
    /// With the error model: a standard normal draw for the range noise; without it, the
    /// noise in metres.
    pub(super) noise: f32,
    /// Standard normal draws of the detection threshold and the intensity noise.
    pub(super) detect: f32,
    pub(super) glow: f32,
}

/// No share of a footprint beyond an edge.
pub(super) const NO_PART: Part = Part {
    fraction: 0.0,
    echo: None,
};

/// Whether neighbouring shots `a` and `b` of one laser straddle a depth edge: both hit, more
/// than [`EDGE_M`] apart, or only one hit (a lost shot is no evidence either way).
#[inline]
pub(super) fn is_edge(a: &Shot, b: &Shot) -> bool {
    if a.lost || b.lost {
        return false;
    }
    match (&a.hit, &b.hit) {
        (Some(x), Some(y)) => (x.range - y.range).abs() > EDGE_M,
        (None, None) => false,
        _ => true,
    }
}

/// A standard normal value from a 64-bit hash (Box–Muller on its two 32-bit halves).
#[inline]
pub(super) fn standard_normal(h: u64) -> f32 {
    let u1 = ((h >> 32) as f64 + 0.5) / 4_294_967_296.0;
    let u2 = ((h & 0xFFFF_FFFF) as f64 + 0.5) / 4_294_967_296.0;
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// What a scan takes of the simulator: the scene, the seed, and the movers and the ego at
/// any time.
pub(crate) struct World<'a> {
    /// The static scene.
    pub scene: &'a Scene,
    /// The scenario's seed.
    pub seed: u64,
    /// The ego's own body in `base_link`, if it has one.
    pub ego_body: Option<&'a Placed>,
    /// The movers placed at a time, into a list (cleared first).
    pub place_movers: &'a (dyn Fn(f64, &mut Vec<Placed>) + Sync),
    /// The ego's true pose at a time.
    pub ego_pose: &'a (dyn Fn(f64) -> Isometry3<f64> + Sync),
}

/// The sensor a scan is of.
pub(crate) struct Rig<'a> {
    /// Its settings.
    pub params: &'a Vlp16,
    /// Its pose in `base_link`.
    pub mount: Isometry3<f64>,
    /// Its model's firing.
    pub firing: Firing,
    /// The unit's fixed errors, where its error model is on.
    pub unit: Option<&'a Unit>,
}

/// One scan being made: everything its columns share.
pub(super) struct ScanJob<'a> {
    pub world: &'a World<'a>,
    pub rig: &'a Rig<'a>,
    pub frame: usize,
    pub time: f64,
    pub sensor_index: usize,
    pub rays: &'a FrameRays,
    /// The ego's pose at each column's first firing (with skew).
    pub column_ego: &'a [Isometry3<f64>],
    pub lasers: usize,
    pub steps: usize,
    /// Each laser's origin on the sensor's axis.
    pub lift: Vec<Vector3<f32>>,
    /// Lasers that share an azimuth offset form one fan (a plane through the sensor): one
    /// BVH traversal each (the VLP-32C has four, the others one).
    pub fans: Vec<(f32, Vec<usize>)>,
    pub spread: f32,
    pub world_from_sensor: Isometry3<f32>,
    /// The error model and the unit's fixed errors (drawn where the model is on).
    pub model: Option<(&'a SensorErrors, &'a Unit)>,
    pub want_normal: bool,
    /// The movers at the frame time (without skew).
    pub frozen_movers: Vec<Placed>,
    /// Each column's reported azimuth less the rotation's (with the error model).
    pub turned: Vec<f32>,
    pub footprint: Option<&'a SensorErrors>,
    pub gain_range: f32,
}

#[inline]
pub(crate) fn to_f32(iso: &Isometry3<f64>) -> Isometry3<f32> {
    iso.cast::<f32>()
}

impl<'a> ScanJob<'a> {
    /// The scan of `rig` in frame `frame` starting at `time`, the ego at `ego`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        world: &'a World<'a>,
        rig: &'a Rig<'a>,
        frame: usize,
        time: f64,
        sensor_index: usize,
        ego: &Isometry3<f64>,
        rays: &'a FrameRays,
        column_ego: &'a [Isometry3<f64>],
    ) -> ScanJob<'a> {
        let p = rig.params;
        let steps = rays.columns();
        let firing = rig.firing;
        let lasers = rays.lasers();
        // Each laser fires from its own origin on the sensor's axis.
        let lift: Vec<Vector3<f32>> = (0..lasers)
            .map(|l| Vector3::new(0.0, 0.0, firing.vertical_offset(l)))
            .collect();
        let spread = firing.origin_spread();
        let mut fans: Vec<(f32, Vec<usize>)> = Vec::new();
        for (l, laser) in firing.model.lasers().iter().enumerate() {
            match fans.iter_mut().find(|f| f.0 == laser.azimuth_offset_deg) {
                Some(f) => f.1.push(l),
                None => fans.push((laser.azimuth_offset_deg, vec![l])),
            }
        }
        let world_from_sensor = to_f32(&(ego * rig.mount));
        let mut frozen_movers = Vec::new();
        if !p.skew {
            (world.place_movers)(time, &mut frozen_movers);
            frozen_movers.extend(world.ego_body.iter().map(|b| b.moved(&to_f32(ego))));
        }
        let model = p.errors.as_ref().zip(rig.unit);
        let want_normal = model.is_some()
            || matches!(p.intensity, Intensity::Incidence | Intensity::Reflectivity);
        let mut job = ScanJob {
            world,
            rig,
            frame,
            time,
            sensor_index,
            rays,
            column_ego,
            lasers,
            steps,
            lift,
            fans,
            spread,
            world_from_sensor,
            model,
            want_normal,
            frozen_movers,
            turned: Vec::new(),
            footprint: model.map(|(e, _)| e).filter(|e| e.has_footprint()),
            gain_range: model.map_or(1.0, |(e, _)| e.gain_range_m),
        };
        job.turned = job.azimuth_errors();
        job
    }

    /// The azimuth each column reports, less the rotation's: the encoder's repeating error
    /// and its block's jitter. The rays go where the sensor points; the points are placed
    /// at the reported azimuth, as a decoder places them.
    fn azimuth_errors(&self) -> Vec<f32> {
        let firing = self.rig.firing;
        let rays = self.rays;
        let sequences = firing.model.sequences_per_block() as u64;
        match self.model {
            Some((e, u)) => {
                let jitter = e.azimuth_jitter_deg.to_radians();
                // A block's reported azimuth is its first cycle's; a decoder interpolates the
                // block's other sequences between it and the next block's.
                let block_turn = |b: u64| {
                    let t = firing.time_offset(self.frame, b * sequences, 0);
                    let tag = [STREAM_JITTER, self.sensor_index as u64, b];
                    let z = standard_normal(dsgrid_io::seed::stream(self.world.seed, &tag));
                    u.encoder_error(firing.azimuth_at(t) as f32) + jitter * z
                };
                // Each block once: the frame's, and the one after its last.
                let first = rays.cycles.start / sequences;
                let blocks: Vec<f32> = (first..=rays.cycles.end / sequences + 1)
                    .map(block_turn)
                    .collect();
                (0..self.steps)
                    .map(|c| {
                        let cycle = rays.cycles.start + c as u64;
                        let (b, k) = ((cycle / sequences - first) as usize, cycle % sequences);
                        let w = k as f32 / sequences as f32;
                        blocks[b] + w * (blocks[b + 1] - blocks[b])
                    })
                    .collect()
            }
            None => Vec::new(),
        }
    }

    /// Column `c`'s reported azimuth error (0 without the error model).
    #[inline]
    pub fn turn_of(&self, c: usize) -> f32 {
        self.turned.get(c).copied().unwrap_or(0.0)
    }

    /// The shot's direction of ray `i` (column-major) in the sensor frame.
    #[inline]
    pub fn direction(&self, i: usize) -> Vector3<f32> {
        self.rays
            .direction(i / self.lasers, i % self.lasers)
            .cast::<f32>()
    }
}
