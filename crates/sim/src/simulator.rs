//! Stepping a scenario: one [`Frame`] per sensor revolution.
//!
//! Each frame casts `steps × lasers` rays per sensor (57,888 for two VLP-16 at 10 Hz) in
//! parallel over azimuth columns. Every random draw of a column comes from its own ChaCha8
//! stream seeded by (scenario seed, frame, sensor, column), so frames are bit-identical
//! whatever the number of threads and whatever order frames are computed in.

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::query::Ray;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use crate::body::BodyMotion;
use crate::lidar::{Firing, FrameRays, Model, MAX_LASERS};
use crate::motion::{attitude, ground_pose, Motion};
use crate::scenario::{Attitude, Intensity, PoseError, Scenario, Vlp16};
use crate::sensor_errors::{echo_power, merge, Echo, Part, SensorErrors, Unit};
use crate::world::{footprint, Hit, Placed, Scene};

/// The returns of one sensor in one frame, struct-of-arrays: index `i` of every vector
/// describes the same point. Points without a return (miss, dropout, out of range) are
/// absent, so the arrays are shorter than the number of rays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scan {
    /// Index of the sensor in the scenario.
    pub sensor: usize,
    /// Name of the sensor.
    pub sensor_name: String,
    /// True sensor pose at the frame time.
    pub world_from_sensor: Isometry3<f32>,
    /// Sensor pose the fusion would use: estimated ego pose × mount.
    pub world_from_sensor_estimated: Isometry3<f32>,
    /// The sensor's true motion over the revolution: its pose at [`PATH_SAMPLES`] even times
    /// from the frame time to [`Scan::sweep_s`] after it, each in the sensor's own frame at
    /// the frame time (the first is the identity) — what odometry with an IMU gives to place
    /// each return at its firing time (`dsgrid_fusion::deskew`). Empty where `skew` is off
    /// (the world frozen at the frame time).
    pub sensor_path: Vec<Isometry3<f32>>,
    /// The revolution's period, s: the time [`Scan::sensor_path`] spans (`time_offset` runs
    /// from 0 to under it).
    pub sweep_s: f32,
    /// Return positions in the world frame (true pose of the firing instant).
    pub points_in_world: Vec<Point3<f32>>,
    /// Return positions in the sensor frame.
    pub points_in_sensor: Vec<Point3<f32>>,
    /// Laser origin in the world frame at the firing instant.
    pub origins_in_world: Vec<Point3<f32>>,
    /// Ring: elevation order, 0 = −15°.
    pub ring: Vec<u8>,
    /// Laser id in firing order.
    pub laser: Vec<u8>,
    /// Azimuth in the sensor frame, radians in [0, 2π), counter-clockwise from +x.
    pub azimuth: Vec<f32>,
    /// Firing time in seconds after the frame time.
    pub time_offset: Vec<f32>,
    /// Measured range in metres (with noise).
    pub range: Vec<f32>,
    /// Intensity 0–255.
    pub intensity: Vec<f32>,
    /// Firing column (cycle) of the return within the frame, from 0.
    pub column: Vec<u16>,
    /// Global index of the frame's first firing cycle ([`crate::lidar::Firing::frame_cycles`]).
    pub first_cycle: u64,
    /// Per column, the azimuth the sensor reports less the rotation's, radians (counter-
    /// clockwise): the encoder's error and jitter ([`crate::sensor_errors`]); empty where the
    /// error model is off. A pcap export writes the reported azimuths.
    pub azimuth_error: Vec<f32>,
}

impl Scan {
    /// Number of returns.
    pub fn len(&self) -> usize {
        self.range.len()
    }

    /// Whether the scan holds no return.
    pub fn is_empty(&self) -> bool {
        self.range.is_empty()
    }
}

/// Ground truth of one mover at the frame time.
#[derive(Debug, Clone, PartialEq)]
pub struct MoverTruth {
    /// Index in the scenario's `movers`.
    pub id: usize,
    /// Name.
    pub name: String,
    /// Pose of the mover's frame (on the ground).
    pub pose: Isometry3<f32>,
    /// Velocity in m/s, world frame.
    pub velocity: Vector3<f32>,
    /// Heading rate in rad/s.
    pub yaw_rate: f32,
    /// Outline of the vertical projection in world x, y (counter-clockwise).
    pub footprint: Vec<Point2<f32>>,
}

/// Everything the simulator produces for one revolution.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame number from 0.
    pub index: usize,
    /// Scenario time of the frame start in seconds.
    pub time: f64,
    /// True pose of `base_link`.
    pub ego_true: Isometry3<f32>,
    /// Estimated pose of `base_link` (what a localisation would report).
    pub ego_estimated: Isometry3<f32>,
    /// One scan per sensor, in scenario order.
    pub scans: Vec<Scan>,
    /// Ground truth of every mover.
    pub movers: Vec<MoverTruth>,
}

struct MoverModel {
    name: String,
    local: Placed,
    outline: Vec<Point2<f32>>,
    motion: Motion,
}

struct SensorRig {
    params: Vlp16,
    mount: Isometry3<f64>,
    firing: Firing,
    /// The unit's fixed errors, where its error model is on.
    unit: Option<Unit>,
}

/// Pose-estimate error of one frame.
#[derive(Debug, Clone, Copy, Default)]
struct PoseOffset {
    dx: f64,
    dy: f64,
    dyaw: f64,
}

/// A compiled scenario that produces frames.
pub struct Simulator {
    scenario: Scenario,
    scene: Scene,
    movers: Vec<MoverModel>,
    ego: Motion,
    attitude: Attitude,
    body: Option<BodyMotion>,
    /// The ego's own body in `base_link` (paint: reflectivity 0.3).
    ego_body: Option<Placed>,
    sensors: Vec<SensorRig>,
    firing: Firing,
    pose_offsets: Vec<PoseOffset>,
}

/// Poses of [`Scan::sensor_path`] over a revolution: 3.1 ms apart at 10 Hz, an IMU's rate.
pub const PATH_SAMPLES: usize = 33;

/// Columns per parallel work item.
const CHUNK_COLUMNS: usize = 60;

/// Random stream tags, so that different uses of the seed never share draws.
const STREAM_RAYS: u64 = 1;
const STREAM_POSE: u64 = 2;
const STREAM_JITTER: u64 = 3;
const STREAM_EDGE: u64 = 4;

/// Neighbouring returns of a ring further apart in range than this, metres, are a depth
/// edge that the beams' footprints may straddle (or one returns and the other not).
pub const EDGE_M: f32 = 0.1;

/// One ray of a column: where it goes, what it hit, its random draws.
#[derive(Debug, Clone, Copy, Default)]
struct Shot {
    dir: Vector3<f32>,
    origin: Point3<f32>,
    hit: Option<Hit>,
    /// Lost by `dropout` (not cast).
    lost: bool,
    /// With the error model: a standard normal draw for the range noise; without it, the
    /// noise in metres.
    noise: f32,
    /// Standard normal draws of the detection threshold and the intensity noise.
    detect: f32,
    glow: f32,
}

/// No share of a footprint beyond an edge.
const NO_PART: Part = Part {
    fraction: 0.0,
    echo: None,
};

/// Whether neighbouring shots `a` and `b` of one laser straddle a depth edge: both hit, more
/// than [`EDGE_M`] apart, or only one hit (a lost shot is no evidence either way).
fn is_edge(a: &Shot, b: &Shot) -> bool {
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
fn standard_normal(h: u64) -> f32 {
    let u1 = ((h >> 32) as f64 + 0.5) / 4_294_967_296.0;
    let u2 = ((h & 0xFFFF_FFFF) as f64 + 0.5) / 4_294_967_296.0;
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// Reflectivity of the ego vehicle's body (car paint).
pub const EGO_REFLECTIVITY: f32 = 0.3;

/// Range up to which the VLP-16's reflectivity is calibrated (independent of range), metres.
pub const CALIBRATED_RANGE_M: f32 = 50.0;

/// The calibrated reflectivity the sensor reports for `hit` at measured range `range`
/// (`Intensity::Reflectivity`): 100 · ρ · |cos θ| · min(1, (50 m / r)²), rounded, for a
/// diffuse surface; 100 · ρ up to 255 for a retroreflector (ρ > 1).
pub fn reflectivity_reading(hit: &crate::world::Hit, range: f32) -> f32 {
    let rho = hit.reflectivity;
    if rho > 1.0 {
        return (100.0 * rho).round().min(255.0);
    }
    let falloff = (CALIBRATED_RANGE_M / range.max(1e-3)).powi(2).min(1.0);
    (100.0 * rho * hit.cos_incidence * falloff)
        .round()
        .clamp(0.0, 100.0)
}

fn to_f32(iso: &Isometry3<f64>) -> Isometry3<f32> {
    iso.cast::<f32>()
}

/// The mount of a sensor: its pose in `base_link`.
pub fn mount_of(s: &Vlp16) -> Isometry3<f32> {
    to_f32(&mount_pose(s))
}

fn mount_pose(s: &Vlp16) -> Isometry3<f64> {
    mount_from(s.position, [s.roll, s.pitch, s.yaw])
}

/// A mount in the scenario's sensor syntax — position in metres, roll, pitch and yaw in
/// degrees — as the pose of the sensor in `base_link` (a recording's sensors use it too).
pub fn mount_from(position: [f32; 3], [roll, pitch, yaw]: [f32; 3]) -> Isometry3<f64> {
    let p = position.map(f64::from);
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_euler_angles(
            f64::from(roll).to_radians(),
            f64::from(pitch).to_radians(),
            f64::from(yaw).to_radians(),
        ),
    )
}

impl Simulator {
    /// Compiles a validated scenario (see [`Scenario::load`]).
    pub fn new(scenario: &Scenario) -> Simulator {
        let units = scenario
            .sensors
            .iter()
            .enumerate()
            .map(|(k, s)| {
                s.errors
                    .as_ref()
                    .map(|e| Unit::draw(e, k, s.model.lasers().len()))
            })
            .collect();
        Simulator::with_units(scenario, units)
    }

    /// This simulator's scenario with another `seed`: what [`Simulator::new`] makes of it,
    /// without drawing again what does not depend on the seed (the units' fixed errors come
    /// from their own `unit_seed`) — for Monte-Carlo runs that differ only in the seed.
    pub fn reseeded(&self, seed: u64) -> Simulator {
        let mut scenario = self.scenario.clone();
        scenario.seed = seed;
        let units = self.sensors.iter().map(|s| s.unit.clone()).collect();
        Simulator::with_units(&scenario, units)
    }

    /// [`Simulator::new`] with each sensor's unit given.
    fn with_units(scenario: &Scenario, units: Vec<Option<Unit>>) -> Simulator {
        let firing = Firing::new(scenario.rotation_hz());
        let sensors = scenario
            .sensors
            .iter()
            .zip(units)
            .map(|(s, unit)| SensorRig {
                params: s.clone(),
                mount: mount_pose(s),
                firing: Firing::of(s.model, s.rotation_hz),
                unit,
            })
            .collect();
        let movers = scenario
            .movers
            .iter()
            .map(|m| MoverModel {
                name: m.name.clone(),
                local: Placed::from_shape(&m.shape).with_reflectivity(m.reflectivity),
                outline: footprint(&m.shape),
                motion: Motion::new(&m.trajectory),
            })
            .collect();
        let mut sim = Simulator {
            scenario: scenario.clone(),
            scene: Scene::new(&scenario.world, scenario.seed),
            movers,
            ego: Motion::new(&scenario.ego.trajectory),
            attitude: scenario.ego.attitude,
            ego_body: scenario
                .ego
                .body
                .as_ref()
                .map(|b| Placed::from_shape(b).with_reflectivity(EGO_REFLECTIVITY)),
            body: match &scenario.ego.attitude {
                Attitude::Suspension(s) => {
                    let ego = Motion::new(&scenario.ego.trajectory);
                    let t0 = scenario.start_time;
                    Some(BodyMotion::new(
                        s,
                        &ego,
                        t0,
                        t0 + scenario.duration,
                        scenario.seed,
                    ))
                }
                _ => None,
            },
            sensors,
            firing,
            pose_offsets: Vec::new(),
        };
        sim.pose_offsets = sim.draw_pose_offsets();
        sim
    }

    /// The scenario being simulated.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The static scene the rays are cast into (ground and objects, built from the
    /// scenario's `world`).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Firing timing of the scenario's first sensor, or of a VLP-16 where it has none. Every
    /// sensor shares its rotation rate and so its revolution, the frame period.
    pub fn firing(&self) -> Firing {
        self.sensors.first().map_or(self.firing, |s| s.firing)
    }

    /// Firing timing of sensor `index` (its model's lasers at the common rotation rate).
    pub fn firing_of(&self, index: usize) -> Firing {
        self.sensors[index].firing
    }

    /// Firing cycles (columns) of sensor `sensor` in frame `frame`.
    pub fn columns_of(&self, sensor: usize, frame: usize) -> u64 {
        let c = self.firing_of(sensor).frame_cycles(frame);
        c.end - c.start
    }

    /// Rays of one frame of every sensor, at most.
    pub fn rays_per_frame(&self) -> usize {
        self.sensors.iter().map(|s| s.firing.rays()).sum()
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.scenario.frame_count()
    }

    /// Scenario time of frame `index`.
    pub fn frame_time(&self, index: usize) -> f64 {
        self.scenario.start_time + index as f64 * self.firing.revolution_s()
    }

    fn draw_pose_offsets(&self) -> Vec<PoseOffset> {
        let n = self.frame_count();
        let seed = self.scenario.seed;
        let draw = |k: usize| -> (f64, f64, f64) {
            let mut rng =
                ChaCha8Rng::seed_from_u64(dsgrid_io::seed::stream(seed, &[STREAM_POSE, k as u64]));
            (
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
            )
        };
        match self.scenario.ego.pose_error {
            PoseError::None => vec![PoseOffset::default(); n],
            PoseError::Gaussian {
                position_std,
                yaw_std,
            } => (0..n)
                .map(|k| {
                    let (a, b, c) = draw(k);
                    let s = f64::from(position_std);
                    PoseOffset {
                        dx: a * s,
                        dy: b * s,
                        dyaw: c * f64::from(yaw_std).to_radians(),
                    }
                })
                .collect(),
            PoseError::RandomWalk {
                position_std,
                yaw_std,
            } => {
                let sqrt_dt = self.firing.revolution_s().sqrt();
                let mut acc = PoseOffset::default();
                (0..n)
                    .map(|k| {
                        if k > 0 {
                            let (a, b, c) = draw(k);
                            acc.dx += a * f64::from(position_std) * sqrt_dt;
                            acc.dy += b * f64::from(position_std) * sqrt_dt;
                            acc.dyaw += c * f64::from(yaw_std).to_radians() * sqrt_dt;
                        }
                        acc
                    })
                    .collect()
            }
        }
    }

    /// True pose of `base_link` at scenario time `t`.
    pub fn ego_pose(&self, t: f64) -> Isometry3<f64> {
        let body = self.body.as_ref().map(|b| b.at(t));
        self.ego_pose_with(t, body)
    }

    /// [`Simulator::ego_pose`] with the suspension's (roll, pitch) at `t` given.
    fn ego_pose_with(&self, t: f64, body: Option<(f64, f64)>) -> Isometry3<f64> {
        let state = self.ego.state(t);
        let (roll, pitch) = body.unwrap_or_else(|| attitude(&self.attitude, &state));
        let (z, road_roll, road_pitch) = self.on_wheels(&state);
        ground_pose(&state, z, roll + road_roll, pitch + road_pitch)
    }

    /// Where the ground puts the body: the height of `base_link` (on the ground under the
    /// rear axle) and the roll and pitch of the plane through the four wheel contacts
    /// (rear axle under `base_link`, front axle `wheelbase` ahead, wheels `track` apart),
    /// on the ground with its relief: uphill is nose up (negative pitch, REP-103), ground
    /// rising to the left is left side up (positive roll).
    fn on_wheels(&self, state: &crate::motion::MotionState) -> (f64, f64, f64) {
        let ground = self.scene.ground();
        let (x, y) = (state.position.x, state.position.y);
        if ground.is_flat() {
            return (ground.base_height(), 0.0, 0.0);
        }
        let (s, c) = state.yaw.sin_cos();
        let (wb, half) = (
            f64::from(self.scenario.ego.wheelbase),
            f64::from(self.scenario.ego.track) / 2.0,
        );
        let at = |ahead: f64, left: f64| {
            ground
                .height(x + ahead * c - left * s, y + ahead * s + left * c)
                .0
        };
        let (rl, rr, fl, fr) = (at(0.0, half), at(0.0, -half), at(wb, half), at(wb, -half));
        let pitch = -((fl + fr - rl - rr) / 2.0 / wb).atan();
        let roll = ((fl + rl - fr - rr) / 2.0 / (2.0 * half)).atan();
        ((rl + rr) / 2.0, roll, pitch)
    }

    fn estimated(&self, true_pose: &Isometry3<f64>, frame: usize) -> Isometry3<f64> {
        let e = self.pose_offsets.get(frame).copied().unwrap_or_default();
        let rotation = if self.scenario.ego.planar_estimate {
            let yaw = true_pose.rotation.euler_angles().2;
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        } else {
            true_pose.rotation
        };
        Isometry3::from_parts(
            Translation3::from(true_pose.translation.vector + Vector3::new(e.dx, e.dy, 0.0)),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), e.dyaw) * rotation,
        )
    }

    /// A mover's frame: on the smooth ground under its reference point, level.
    fn mover_pose(&self, state: &crate::motion::MotionState) -> Isometry3<f64> {
        let (z, _) = self
            .scene
            .ground()
            .smooth(state.position.x, state.position.y);
        ground_pose(state, z, 0.0, 0.0)
    }

    /// The movers' solids placed where they are at time `t` (for ground-truth rasters).
    pub fn movers_at(&self, t: f64) -> Vec<Placed> {
        let mut out = Vec::new();
        self.place_movers(t, &mut out);
        out
    }

    /// Movers placed at time `t` into `out` (cleared first).
    fn place_movers(&self, t: f64, out: &mut Vec<Placed>) {
        out.clear();
        out.extend(self.movers.iter().map(|m| {
            let pose = to_f32(&self.mover_pose(&m.motion.state(t)));
            m.local.moved(&pose)
        }));
    }

    /// Ground truth of all movers at time `t`.
    pub fn mover_truth(&self, t: f64) -> Vec<MoverTruth> {
        self.movers
            .iter()
            .enumerate()
            .map(|(id, m)| {
                let state = m.motion.state(t);
                let pose = to_f32(&self.mover_pose(&state));
                MoverTruth {
                    id,
                    name: m.name.clone(),
                    pose,
                    velocity: Vector3::new(state.velocity.x as f32, state.velocity.y as f32, 0.0),
                    yaw_rate: state.yaw_rate as f32,
                    footprint: m
                        .outline
                        .iter()
                        .map(|p| {
                            let w = pose * Point3::new(p.x, p.y, 0.0);
                            Point2::new(w.x, w.y)
                        })
                        .collect(),
                }
            })
            .collect()
    }

    /// Simulates frame `index` (any order; results do not depend on it).
    pub fn frame(&self, index: usize) -> Frame {
        let time = self.frame_time(index);
        let ego = self.ego_pose(time);
        let ego_est = self.estimated(&ego, index);
        // Sensors of one model share the firing clock: one set of rays, and one ego pose per
        // column, serves them all.
        let mut models: Vec<Model> = Vec::new();
        for s in &self.sensors {
            if !models.contains(&s.firing.model) {
                models.push(s.firing.model);
            }
        }
        let clocks: Vec<(FrameRays, Vec<Isometry3<f64>>)> = models
            .iter()
            .map(|&m| {
                let firing = Firing::of(m, self.scenario.rotation_hz());
                let rays = FrameRays::new(&firing, index);
                let skewed = self
                    .sensors
                    .iter()
                    .any(|s| s.params.skew && s.firing.model == m);
                let column_ego = if skewed {
                    self.column_poses(time, &rays, firing.cycle_s())
                } else {
                    Vec::new()
                };
                (rays, column_ego)
            })
            .collect();
        let scans = (0..self.sensors.len())
            .into_par_iter()
            .map(|s| {
                let k = models
                    .iter()
                    .position(|&m| m == self.sensors[s].firing.model);
                let (rays, column_ego) = &clocks[k.unwrap_or(0)];
                self.scan(index, time, s, (&ego, &ego_est), rays, column_ego)
            })
            .collect();
        Frame {
            index,
            time,
            ego_true: to_f32(&ego),
            ego_estimated: to_f32(&ego_est),
            scans,
            movers: self.mover_truth(time),
        }
    }

    /// The ego's pose at each column's first firing of a frame starting at `time`.
    fn column_poses(&self, time: f64, rays: &FrameRays, cycle_s: f64) -> Vec<Isometry3<f64>> {
        let n = rays.columns();
        let t0 = time + rays.time_offset(0, 0);
        let body = self.body.as_ref().map(|b| b.at_times(t0, cycle_s, n));
        (0..n)
            .into_par_iter()
            .map(|c| {
                let attitude = body.as_ref().map(|b| b[c]);
                self.ego_pose_with(time + rays.time_offset(c, 0), attitude)
            })
            .collect()
    }

    fn scan(
        &self,
        frame: usize,
        time: f64,
        sensor_index: usize,
        (ego, ego_est): (&Isometry3<f64>, &Isometry3<f64>),
        rays: &FrameRays,
        column_ego: &[Isometry3<f64>],
    ) -> Scan {
        let sensor = &self.sensors[sensor_index];
        let p = &sensor.params;
        let steps = rays.columns();
        let firing = sensor.firing;
        let lasers = rays.lasers();
        let direction = |i: usize| rays.direction(i / lasers, i % lasers).cast::<f32>();
        // Each laser fires from its own origin on the sensor's axis.
        let lift: Vec<Vector3<f32>> = (0..lasers)
            .map(|l| Vector3::new(0.0, 0.0, firing.vertical_offset(l)))
            .collect();
        let spread = firing.origin_spread();
        // Lasers that share an azimuth offset form one fan (a plane through the sensor): one
        // BVH traversal each (the VLP-32C has four, the others one).
        let mut fans: Vec<(f32, Vec<usize>)> = Vec::new();
        for (l, laser) in firing.model.lasers().iter().enumerate() {
            match fans.iter_mut().find(|f| f.0 == laser.azimuth_offset_deg) {
                Some(f) => f.1.push(l),
                None => fans.push((laser.azimuth_offset_deg, vec![l])),
            }
        }
        let rings: Vec<u8> = (0..lasers).map(|l| firing.ring(l)).collect();
        let world_from_sensor = to_f32(&(ego * sensor.mount));
        let sweep_s = firing.revolution_s();
        let sensor_path = if p.skew {
            let start = (ego * sensor.mount).inverse();
            let dt = sweep_s / (PATH_SAMPLES - 1) as f64;
            (0..PATH_SAMPLES)
                .map(|k| match k {
                    0 => Isometry3::identity(),
                    _ => to_f32(&(start * self.ego_pose(time + k as f64 * dt) * sensor.mount)),
                })
                .collect()
        } else {
            Vec::new()
        };
        let mut ranges = vec![f32::NAN; steps * lasers];
        let mut intensity = vec![0.0f32; steps * lasers];
        let mut poses = vec![world_from_sensor; if p.skew { steps } else { 0 }];
        let mut frozen_movers = Vec::new();
        if !p.skew {
            self.place_movers(time, &mut frozen_movers);
            frozen_movers.extend(self.ego_body.iter().map(|b| b.moved(&to_f32(ego))));
        }
        // The error model and the unit's fixed errors (drawn where the model is on).
        let model = p.errors.as_ref().zip(sensor.unit.as_ref());
        let want_normal = model.is_some()
            || matches!(p.intensity, Intensity::Incidence | Intensity::Reflectivity);
        let seed = self.scenario.seed;
        // The azimuth each column reports, less the rotation's: the encoder's repeating error
        // and its block's jitter. The rays go where the sensor points; the points are placed
        // at the reported azimuth, as a decoder places them.
        let sequences = firing.model.sequences_per_block() as u64;
        let turned: Vec<f32> = match model {
            Some((e, u)) => {
                let jitter = e.azimuth_jitter_deg.to_radians();
                // A block's reported azimuth is its first cycle's; a decoder interpolates the
                // block's other sequences between it and the next block's.
                let block_turn = |b: u64| {
                    let t = firing.time_offset(frame, b * sequences, 0);
                    let tag = [STREAM_JITTER, sensor_index as u64, b];
                    let z = standard_normal(dsgrid_io::seed::stream(seed, &tag));
                    u.encoder_error(firing.azimuth_at(t) as f32) + jitter * z
                };
                // Each block once: the frame's, and the one after its last.
                let first = rays.cycles.start / sequences;
                let blocks: Vec<f32> = (first..=rays.cycles.end / sequences + 1)
                    .map(block_turn)
                    .collect();
                (0..steps)
                    .map(|c| {
                        let cycle = rays.cycles.start + c as u64;
                        let (b, k) = ((cycle / sequences - first) as usize, cycle % sequences);
                        let w = k as f32 / sequences as f32;
                        blocks[b] + w * (blocks[b + 1] - blocks[b])
                    })
                    .collect()
            }
            None => Vec::new(),
        };
        let turn_of = |c: usize| turned.get(c).copied().unwrap_or(0.0);
        let footprint = model.map(|(e, _)| e).filter(|e| e.has_footprint());
        let reading_at = |hit: &Hit, range: f32| match p.intensity {
            Intensity::Reflectivity => reflectivity_reading(hit, range),
            Intensity::Constant(v) => v,
            Intensity::Incidence => 255.0 * hit.cos_incidence,
        };
        let gain_range = model.map_or(1.0, |(e, _)| e.gain_range_m);
        let echo_of = |hit: &Hit| Echo {
            range: hit.range,
            power: echo_power(hit.reflectivity, hit.cos_incidence, hit.range, gain_range),
            reading: reading_at(hit, hit.range),
        };

        // One column's shots: its rays cast and their draws made; the pose it fired from.
        let column = |step: usize,
                      movers_now: &mut Vec<Placed>,
                      candidates: &mut Vec<u32>|
         -> ([Shot; MAX_LASERS], Isometry3<f32>) {
            let tag = [STREAM_RAYS, frame as u64, sensor_index as u64, step as u64];
            let mut rng = ChaCha8Rng::seed_from_u64(dsgrid_io::seed::stream(seed, &tag));
            let pose = if p.skew {
                let t = time + rays.time_offset(step, 0);
                let ego_t = column_ego[step];
                self.place_movers(t, movers_now);
                let ego_t32 = to_f32(&ego_t);
                movers_now.extend(self.ego_body.iter().map(|b| b.moved(&ego_t32)));
                to_f32(&(ego_t * sensor.mount))
            } else {
                world_from_sensor
            };
            let movers = if p.skew {
                movers_now.as_slice()
            } else {
                frozen_movers.as_slice()
            };
            let origin: Point3<f32> = pose.translation.vector.into();
            let mut shots = [Shot::default(); MAX_LASERS];
            // The draws in laser order, whatever the fans.
            for (laser, shot) in shots[..lasers].iter_mut().enumerate() {
                shot.dir = pose.rotation * rays.direction(step, laser).cast::<f32>();
                shot.origin = origin + pose.rotation * lift[laser];
                shot.lost = p.dropout > 0.0 && rng.random::<f32>() < p.dropout;
                if model.is_some() {
                    shot.noise = rng.sample(StandardNormal);
                    shot.detect = rng.sample(StandardNormal);
                    shot.glow = rng.sample(StandardNormal);
                } else if p.range_noise_std > 0.0 {
                    shot.noise = p.range_noise_std * rng.sample::<f32, _>(StandardNormal);
                }
            }
            let mut fan_dirs = [Vector3::zeros(); MAX_LASERS];
            for (_, members) in &fans {
                for (d, &l) in fan_dirs.iter_mut().zip(members) {
                    *d = shots[l].dir;
                }
                self.scene.fan_candidates(
                    &origin,
                    &fan_dirs[..members.len()],
                    p.max_range,
                    spread,
                    candidates,
                );
                for &laser in members {
                    let shot = &mut shots[laser];
                    if shot.lost {
                        continue;
                    }
                    let ray = Ray::new(shot.origin, shot.dir);
                    shot.hit =
                        self.scene
                            .cast_among(&ray, p.max_range, candidates, movers, want_normal);
                }
            }
            (shots, pose)
        };

        // Neighbouring beams `a` and `b` of one laser across a depth edge: the edge lies
        // somewhere between them (at a seeded uniform share `u` of the angle between them —
        // the firing azimuths drift against the scene from one revolution to the next), and
        // each beam's footprint reaching past it falls on what the other beam hit. No cast:
        // the neighbours already tell what lies beyond.
        let split = |e: &SensorErrors, a: &Shot, b: &Shot, u: f32| -> (Part, Part) {
            let step = a.dir.angle(&b.dir);
            let edge = u * step;
            let width = |s: &Shot, other: &Shot| {
                e.footprint_rad(s.hit.or(other.hit).map_or(p.max_range, |h| h.range))
            };
            let (wa, wb) = (width(a, b), width(b, a));
            let fa = ((0.5 * wa - edge) / wa).clamp(0.0, 0.5);
            let fb = ((0.5 * wb - (step - edge)) / wb).clamp(0.0, 0.5);
            let echo = |s: &Shot| s.hit.map(|h| echo_of(&h));
            (
                Part {
                    fraction: fa,
                    echo: echo(b),
                },
                Part {
                    fraction: fb,
                    echo: echo(a),
                },
            )
        };

        // The returns of column `c` (within the chunk's buffers) from its shots and the
        // footprint shares beyond its edges.
        let resolve = |c: usize,
                       step: usize,
                       shots: &[Shot; MAX_LASERS],
                       parts: &[[Part; 2]; MAX_LASERS],
                       ranges: &mut [f32],
                       intensity: &mut [f32]| {
            for laser in 0..lasers {
                let shot = &shots[laser];
                if shot.lost {
                    continue;
                }
                let out = match model {
                    Some((e, u)) => {
                        let own = shot.hit.map(|h| echo_of(&h));
                        let Some((r, power, reading, share)) =
                            merge(own, &parts[laser], e.mixing_length_m)
                        else {
                            continue;
                        };
                        if !e.detected(power, shot.detect) {
                            continue;
                        }
                        let cos = shot.hit.map_or(1.0, |h| h.cos_incidence);
                        let az = rays.azimuth(step, laser) as f32;
                        let measured = r
                            + u.range_offset(laser, az)
                            + e.noise_std(p.range_noise_std, r, cos) * shot.noise;
                        // The calibrated reading carries the laser's gain and noise; the
                        // idealised modes stay as they are (a constant stays constant).
                        let reading = match p.intensity {
                            Intensity::Reflectivity => (reading * u.gain(laser)
                                + e.intensity_noise * shot.glow)
                                .round()
                                .clamp(0.0, 255.0),
                            Intensity::Constant(v) => v,
                            Intensity::Incidence => reading / share,
                        };
                        (measured, reading)
                    }
                    None => {
                        let Some(hit) = shot.hit else { continue };
                        let measured = hit.range + shot.noise;
                        (measured, reading_at(&hit, measured))
                    }
                };
                if out.0 >= p.min_range && out.0 <= p.max_range {
                    ranges[c * lasers + laser] = out.0;
                    intensity[c * lasers + laser] = out.1;
                }
            }
        };

        let cast_chunk = |chunk: usize,
                          ranges: &mut [f32],
                          intensity: &mut [f32],
                          poses: &mut [Isometry3<f32>]| {
            let mut movers_now = Vec::new();
            let mut candidates = Vec::new();
            let first = chunk * CHUNK_COLUMNS;
            let inner = first..first + ranges.len() / lasers;
            // With a footprint, the columns either side of the chunk are cast too: their
            // edges with the chunk's first and last columns.
            let cast = if footprint.is_some() {
                inner.start.saturating_sub(1)..(inner.end + 1).min(steps)
            } else {
                inner.clone()
            };
            let mut prev: Option<(usize, [Shot; MAX_LASERS], [[Part; 2]; MAX_LASERS])> = None;
            for step in cast {
                let (shots, pose) = column(step, &mut movers_now, &mut candidates);
                if p.skew && inner.contains(&step) {
                    poses[step - first] = pose;
                }
                let mut parts = [[NO_PART; 2]; MAX_LASERS];
                if let (Some(e), Some((_, before, before_parts))) = (footprint, prev.as_mut()) {
                    for l in 0..lasers {
                        let (a, b) = (&before[l], &shots[l]);
                        if is_edge(a, b) {
                            let tag = [
                                STREAM_EDGE,
                                frame as u64,
                                sensor_index as u64,
                                step as u64,
                                l as u64,
                            ];
                            let h = dsgrid_io::seed::stream(seed, &tag);
                            let u = ((h >> 40) as f32 + 0.5) / (1u64 << 24) as f32;
                            (before_parts[l][1], parts[l][0]) = split(e, a, b, u);
                        }
                    }
                }
                if let Some((s, before, before_parts)) = prev.take() {
                    if inner.contains(&s) {
                        resolve(s - first, s, &before, &before_parts, ranges, intensity);
                    }
                }
                prev = Some((step, shots, parts));
            }
            if let Some((s, last, last_parts)) = prev {
                if inner.contains(&s) {
                    resolve(s - first, s, &last, &last_parts, ranges, intensity);
                }
            }
        };
        let chunk_rays = CHUNK_COLUMNS * lasers;
        if p.skew {
            ranges
                .par_chunks_mut(chunk_rays)
                .zip(intensity.par_chunks_mut(chunk_rays))
                .zip(poses.par_chunks_mut(CHUNK_COLUMNS))
                .enumerate()
                .for_each(|(k, ((r, i), q))| cast_chunk(k, r, i, q));
        } else {
            ranges
                .par_chunks_mut(chunk_rays)
                .zip(intensity.par_chunks_mut(chunk_rays))
                .enumerate()
                .for_each(|(k, (r, i))| cast_chunk(k, r, i, &mut []));
        }

        // Assemble the returns: indices of the rays that returned, then every field by an
        // indexed parallel map (exact sizes, no per-point capacity checks).
        let hits: Vec<u32> = (0..ranges.len() as u32)
            .filter(|&i| !ranges[i as usize].is_nan())
            .collect();
        let pose_of = |i: usize| {
            if p.skew {
                &poses[i / lasers]
            } else {
                &world_from_sensor
            }
        };
        // Placed at the reported azimuth: the ray's direction turned about the axis (the
        // turn's sine and cosine once per column).
        let turns: Vec<(f32, f32)> = (0..steps).map(|c| turn_of(c).sin_cos()).collect();
        let in_sensor = |i: usize| {
            let d = direction(i);
            let (s, c) = turns[i / lasers];
            let d = Vector3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z);
            Point3::from(d * ranges[i] + lift[i % lasers])
        };
        let points_in_sensor: Vec<Point3<f32>> =
            hits.par_iter().map(|&i| in_sensor(i as usize)).collect();
        let field = |f: &(dyn Fn(usize) -> f32 + Sync)| -> Vec<f32> {
            hits.par_iter().map(|&i| f(i as usize)).collect()
        };
        Scan {
            sensor: sensor_index,
            sensor_name: p.name.clone(),
            world_from_sensor,
            world_from_sensor_estimated: to_f32(&(ego_est * sensor.mount)),
            sensor_path,
            sweep_s: sweep_s as f32,
            points_in_world: hits
                .par_iter()
                .zip(&points_in_sensor)
                .map(|(&i, p)| pose_of(i as usize) * p)
                .collect(),
            points_in_sensor,
            origins_in_world: hits
                .par_iter()
                .map(|&i| {
                    let (i, pose) = (i as usize, pose_of(i as usize));
                    Point3::from(pose.translation.vector + pose.rotation * lift[i % lasers])
                })
                .collect(),
            ring: hits.iter().map(|&i| rings[i as usize % lasers]).collect(),
            laser: hits.iter().map(|&i| (i as usize % lasers) as u8).collect(),
            azimuth: field(&|i| {
                (rays.azimuth(i / lasers, i % lasers) as f32 + turn_of(i / lasers))
                    .rem_euclid(std::f32::consts::TAU)
            }),
            // Without skew every ray is cast at the frame time, and its time says so.
            time_offset: if p.skew {
                field(&|i| rays.time_offset(i / lasers, i % lasers) as f32)
            } else {
                vec![0.0; hits.len()]
            },
            range: field(&|i| ranges[i]),
            intensity: field(&|i| intensity[i]),
            column: hits.iter().map(|&i| (i as usize / lasers) as u16).collect(),
            first_cycle: rays.cycles.start,
            azimuth_error: turned,
        }
    }
}
