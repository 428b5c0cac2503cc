//! Stepping a scenario: one [`Frame`] per sensor revolution.
//!
//! Each frame casts `steps × lasers` rays per sensor (57,888 for two VLP-16 at 10 Hz) in
//! parallel over azimuth columns. Every random draw of a column comes from its own ChaCha8
//! stream seeded by (scenario seed, frame, sensor, column), so frames are bit-identical
//! whatever the number of threads and whatever order frames are computed in.

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use crate::body::BodyMotion;
use crate::lidar::{Firing, FrameRays, Model};
use crate::motion::{attitude, ground_pose, Motion};
use crate::scan::{to_f32, Rig, World};
use crate::scenario::{Attitude, PoseError, Scenario, Vlp16};
use crate::sensor_errors::Unit;
use crate::streams::STREAM_POSE;
use crate::world::{footprint, Placed, Scene};

pub use crate::frame::{Frame, MoverTruth, Scan};
pub use crate::scan::{reflectivity_reading, CALIBRATED_RANGE_M, EDGE_M, PATH_SAMPLES};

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

/// Reflectivity of the ego vehicle's body (car paint).
pub const EGO_REFLECTIVITY: f32 = 0.3;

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
        let place_movers = |t: f64, out: &mut Vec<Placed>| self.place_movers(t, out);
        let ego_pose = |t: f64| self.ego_pose(t);
        let world = World {
            scene: &self.scene,
            seed: self.scenario.seed,
            ego_body: self.ego_body.as_ref(),
            place_movers: &place_movers,
            ego_pose: &ego_pose,
        };
        let scans = (0..self.sensors.len())
            .into_par_iter()
            .map(|s| {
                let k = models
                    .iter()
                    .position(|&m| m == self.sensors[s].firing.model);
                let (rays, column_ego) = &clocks[k.unwrap_or(0)];
                let sensor = &self.sensors[s];
                let rig = Rig {
                    params: &sensor.params,
                    mount: sensor.mount,
                    firing: sensor.firing,
                    unit: sensor.unit.as_ref(),
                };
                crate::scan::scan(
                    &world,
                    &rig,
                    index,
                    time,
                    s,
                    (&ego, &ego_est),
                    rays,
                    column_ego,
                )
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
}
