//! The scenario file schema (RON) and its loader.
//!
//! A scenario describes a world (ground plane and static objects), movers with their
//! trajectories, the ego vehicle with its sensors, and the run's duration and seed.
//! Units: metres, seconds, metres per second; **angles in degrees** (converted to radians
//! where the simulator uses them). Every field that has a default says so; every struct
//! rejects unknown fields, so a misspelt field is an error, not a silent default.
//!
//! The full reference with an example is in the project README ("Scenario format").

use dsgrid_formats::velodyne::Model;
use serde::{Deserialize, Serialize};

pub use crate::sensor_errors::SensorErrors;

/// A complete scenario: what `dsgrid check` validates and `dsgrid simulate` runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short identifier, used in output folder names.
    pub name: String,
    /// Free text describing the scene (default: empty).
    #[serde(default)]
    pub description: String,
    /// Simulated time span in seconds (> 0).
    pub duration: f64,
    /// Time of the first frame in seconds (default 0). A negative start lets an object stand
    /// still before a step at t = 0.
    #[serde(default)]
    pub start_time: f64,
    /// Seed of every random draw of the run (default 0).
    #[serde(default)]
    pub seed: u64,
    /// The static world (default: flat ground at z = 0, no objects).
    #[serde(default)]
    pub world: World,
    /// Moving objects (default: none).
    #[serde(default)]
    pub movers: Vec<Mover>,
    /// The ego vehicle carrying the sensors.
    pub ego: Ego,
    /// The LiDARs mounted on the ego vehicle (at least one).
    pub sensors: Vec<Vlp16>,
}

/// The static world.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Height of the ground's reference plane in metres (default 0).
    #[serde(default)]
    pub ground_height: f32,
    /// The ground's shape and material: slope, camber, relief, curbs (default: a flat
    /// plane of asphalt).
    #[serde(default)]
    pub ground: Ground,
    /// Named static objects (default: none).
    #[serde(default)]
    pub objects: Vec<Object>,
}

/// The ground: the reference plane tilted by `slope`, lowered towards the sides of a road
/// by its `camber`, roughened by seeded `relief`, with `curbs` along the road edges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ground {
    /// Slope of the reference plane as rise per metre along world x and y (default
    /// (0, 0); |each| ≤ 0.3).
    #[serde(default)]
    pub slope: [f32; 2],
    /// The road's crown (default none).
    #[serde(default)]
    pub camber: Option<Camber>,
    /// Seeded multi-scale height noise (default none: smooth).
    #[serde(default)]
    pub relief: Option<Relief>,
    /// Curbs: low steps along the road edges (default none).
    #[serde(default)]
    pub curbs: Vec<Curb>,
    /// Diffuse reflectivity of the surface, 0–1 (default 0.12, asphalt).
    #[serde(default = "default_ground_reflectivity")]
    pub reflectivity: f32,
}

impl Default for Ground {
    fn default() -> Self {
        Ground {
            slope: [0.0, 0.0],
            camber: None,
            relief: None,
            curbs: Vec::new(),
            reflectivity: default_ground_reflectivity(),
        }
    }
}

fn default_ground_reflectivity() -> f32 {
    0.12
}

/// A road's crown: the road rises from its edges, at the reference height, by `slope` per
/// metre towards its centre line (`slope · half_width` at the centre); off the road the
/// ground is the reference plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camber {
    /// A point of the road's centre line, (x, y) in metres.
    pub center: [f32; 2],
    /// Direction of the centre line in degrees, counter-clockwise from +x (default 0).
    #[serde(default)]
    pub heading: f32,
    /// Cross slope, rise per metre (default 0.02, a typical 2 % crown; ≤ 0.2).
    #[serde(default = "default_camber_slope")]
    pub slope: f32,
    /// Half the road's width in metres (> 0).
    pub half_width: f32,
}

fn default_camber_slope() -> f32 {
    0.02
}

/// Seeded height noise: `octaves` layers of value noise, each at half the wavelength and
/// half the amplitude of the one before, scaled so the heights have the stated RMS.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Relief {
    /// RMS height in metres (0–0.5; a road: about 0.01–0.03).
    pub rms: f32,
    /// Wavelength (lattice spacing) of the coarsest layer in metres, 0.05–1000: the
    /// correlation length of the heights.
    pub wavelength: f32,
    /// Layers, 1–8 (default 3): finer texture down to wavelength / 2^(octaves − 1).
    #[serde(default = "default_octaves")]
    pub octaves: u32,
}

fn default_octaves() -> u32 {
    3
}

/// A curb: a step of `height` and `width` along the segment `from`–`to`, standing on the
/// ground at its middle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Curb {
    /// Start of the curb's centre line, (x, y) in metres.
    pub from: [f32; 2],
    /// End of the curb's centre line, (x, y) in metres.
    pub to: [f32; 2],
    /// Height in metres (default 0.12; 0–1).
    #[serde(default = "default_curb_height")]
    pub height: f32,
    /// Width in metres (default 0.3; 0–5).
    #[serde(default = "default_curb_width")]
    pub width: f32,
}

fn default_curb_height() -> f32 {
    0.12
}
fn default_curb_width() -> f32 {
    0.3
}

/// A named static object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// Unique name (unique across objects, movers and sensors).
    pub name: String,
    /// Geometry in the world frame.
    pub shape: Shape,
    /// Reflectivity of the surface (default 0.5): 0–1 the diffuse albedo at the laser's
    /// 905 nm (asphalt ≈ 0.1, concrete ≈ 0.3, foliage ≈ 0.5, white paint ≈ 0.8); 1–2.55 a
    /// retroreflector (signs, plates), reported as 101–255 as the VLP-16 does.
    #[serde(default = "default_reflectivity")]
    pub reflectivity: f32,
}

fn default_reflectivity() -> f32 {
    0.5
}

/// A solid primitive. Coordinates are in the world frame for static objects and in the
/// mover's own frame (origin on the ground under its reference point, x forward) for movers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Shape {
    /// An oriented box (buildings, cars, the moving box).
    Box {
        /// Centre in metres.
        center: [f32; 3],
        /// Half extents along the box's own x, y, z in metres (each > 0).
        half_extents: [f32; 3],
        /// Rotation about the vertical axis in degrees (default 0).
        #[serde(default)]
        yaw: f32,
    },
    /// An upright cylinder (poles, trees, bushes, pedestrians).
    Cylinder {
        /// Centre of the bottom disc in metres.
        base: [f32; 3],
        /// Radius in metres (> 0).
        radius: f32,
        /// Height in metres (> 0).
        height: f32,
    },
    /// An upright cone standing on its base (traffic cones, ~0.3–0.5 m tall).
    Cone {
        /// Centre of the base disc in metres.
        base: [f32; 3],
        /// Base radius in metres (> 0).
        radius: f32,
        /// Height in metres (> 0).
        height: f32,
    },
    /// A capsule: all points within `radius` of the segment `a`–`b`.
    Capsule {
        /// First end of the axis segment in metres.
        a: [f32; 3],
        /// Second end of the axis segment in metres.
        b: [f32; 3],
        /// Radius in metres (> 0).
        radius: f32,
    },
}

/// A moving object: a shape carried along a trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mover {
    /// Unique name; the mover's id in the ground truth is its index in `movers`.
    pub name: String,
    /// Geometry in the mover's own frame.
    pub shape: Shape,
    /// How the mover's frame moves over the ground.
    pub trajectory: Trajectory,
    /// Reflectivity of its surface, as for static objects (default 0.5).
    #[serde(default = "default_reflectivity")]
    pub reflectivity: f32,
}

/// A planar pose on the ground.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose2 {
    /// x in metres.
    pub x: f32,
    /// y in metres.
    pub y: f32,
    /// Heading in degrees, counter-clockwise from +x (default 0).
    #[serde(default)]
    pub yaw: f32,
}

/// One waypoint of a path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// x in metres.
    pub x: f32,
    /// y in metres.
    pub y: f32,
    /// Speed in m/s on the leg that starts here (default: the trajectory's `speed`).
    #[serde(default)]
    pub speed: Option<f32>,
}

/// A trajectory of a mover or of the ego vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Trajectory {
    /// Standing still at a pose.
    Stationary(Pose2),
    /// Piecewise-linear path through waypoints at constant speed per leg, each inner corner
    /// optionally rounded by a circular arc; the heading follows the path. After the last
    /// waypoint the object stands still.
    Waypoints {
        /// At least two waypoints; consecutive ones distinct.
        points: Vec<Waypoint>,
        /// Default speed in m/s (> 0).
        speed: f32,
        /// Radius of the arcs that round the inner corners in metres (default 0: sharp
        /// corners, the heading jumps).
        #[serde(default)]
        turn_radius: f32,
        /// Time in seconds at which the motion starts; before it the object waits at the
        /// first waypoint (default 0).
        #[serde(default)]
        depart: f64,
    },
    /// Per-axis velocity profiles integrated in closed form from a start pose.
    Velocity {
        /// Pose at t = 0.
        start: Pose2,
        /// Velocity along world x over time.
        vx: Profile,
        /// Velocity along world y over time.
        vy: Profile,
        /// Whether the heading turns to the direction of motion (default false: the
        /// object translates and keeps `start.yaw`).
        #[serde(default)]
        face_motion: bool,
    },
}

/// A scalar velocity profile v(t) in m/s; t in seconds of scenario time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Profile {
    /// v(t) = value.
    Constant(f32),
    /// v(t) = offset + amplitude · sin(2π t / period + phase).
    Sine {
        /// Amplitude in m/s.
        amplitude: f32,
        /// Period in seconds (> 0).
        period: f32,
        /// Phase in degrees (default 0).
        #[serde(default)]
        phase: f32,
        /// Constant added in m/s (default 0).
        #[serde(default)]
        offset: f32,
    },
    /// v(t) = offset + amplitude · cos(2π t / period + phase).
    Cosine {
        /// Amplitude in m/s.
        amplitude: f32,
        /// Period in seconds (> 0).
        period: f32,
        /// Phase in degrees (default 0).
        #[serde(default)]
        phase: f32,
        /// Constant added in m/s (default 0).
        #[serde(default)]
        offset: f32,
    },
    /// v(t) = before for t < t0, after for t ≥ t0.
    Step {
        /// Switching time in seconds.
        t0: f64,
        /// Velocity before t0 in m/s (default 0).
        #[serde(default)]
        before: f32,
        /// Velocity from t0 on in m/s.
        after: f32,
    },
}

/// The ego vehicle. Its frame `base_link` lies on the ground below the reference point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ego {
    /// Planar motion of `base_link`.
    pub trajectory: Trajectory,
    /// Roll and pitch of the body (default: level).
    #[serde(default)]
    pub attitude: Attitude,
    /// Error of the pose estimate handed to the fusion (default: none). Rays always use
    /// the true pose.
    #[serde(default)]
    pub pose_error: PoseError,
    /// Whether the estimate is planar — x, y, yaw only, roll and pitch dropped — as a 2-D
    /// localisation reports it (default false). The thesis's roll-in-a-turn failure of the
    /// cubic ground filter (Fig. 4.6) appears with a planar estimate.
    #[serde(default)]
    pub planar_estimate: bool,
    /// The vehicle's own body in `base_link`, which the sensors see where it is in their
    /// view (default none: the sensors see through their vehicle). A box from the bumpers
    /// to the roof is typical; the pipeline's `self_filter` drops its returns.
    #[serde(default)]
    pub body: Option<Shape>,
    /// Distance from the rear axle (under `base_link`) to the front axle, metres (default
    /// 2.7; 0.5–10): with `track`, where the wheels meet the ground, which sets the body's
    /// height and its road-induced pitch and roll.
    #[serde(default = "default_wheelbase")]
    pub wheelbase: f32,
    /// Distance between the left and right wheels, metres (default 1.6; 0.5–5).
    #[serde(default = "default_track")]
    pub track: f32,
}

fn default_wheelbase() -> f32 {
    2.7
}
fn default_track() -> f32 {
    1.6
}

/// Roll/pitch model of the vehicle body.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Attitude {
    /// Always level.
    #[default]
    Level,
    /// Constant roll and pitch in degrees.
    Constant {
        /// Roll in degrees (positive: left side up).
        roll: f32,
        /// Pitch in degrees (positive: nose down, REP-103).
        pitch: f32,
    },
    /// The body rolls with the lateral acceleration v·ω of the path (thesis Fig. 4.6):
    /// roll = gain · a_lat, clamped to ±max, instantly (an idealisation: a step in the
    /// path's curvature steps the roll between two frames).
    LateralAcceleration {
        /// Roll per lateral acceleration in degrees per m/s² (≥ 0).
        gain: f32,
        /// Largest roll magnitude in degrees (> 0).
        max: f32,
    },
    /// A body on springs (see [`Suspension`]): roll and pitch follow the lateral and
    /// longitudinal acceleration through a damped second-order lag, plus vibration.
    Suspension(Suspension),
}

/// The suspension model of `Attitude::Suspension` (the simulator's `body` module).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suspension {
    /// Steady-state roll per lateral acceleration, degrees per m/s² (default 0.4, a
    /// passenger car's ~4°/g; 0–5). Positive: the body rolls outwards.
    #[serde(default = "default_roll_gain")]
    pub roll_gain: f32,
    /// Steady-state pitch per longitudinal acceleration, degrees per m/s² (default 0.25;
    /// 0–5): nose up when speeding up, down when braking.
    #[serde(default = "default_pitch_gain")]
    pub pitch_gain: f32,
    /// Natural frequency of the body's roll and pitch, Hz (default 1.5; 0.3–10).
    #[serde(default = "default_body_hz")]
    pub frequency_hz: f32,
    /// Damping ratio (default 0.5; 0.05–2).
    #[serde(default = "default_damping")]
    pub damping: f32,
    /// Vibration of the body (default none).
    #[serde(default)]
    pub vibration: Option<Vibration>,
}

/// Body vibration: per axis, seeded sines in a frequency band with a stated total RMS.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vibration {
    /// RMS of roll and of pitch, degrees (default 0.03; 0–2).
    #[serde(default = "default_vibration_rms")]
    pub rms_deg: f32,
    /// Frequency band (low, high) in Hz (default (8, 20); 0 < low ≤ high ≤ 200).
    #[serde(default = "default_vibration_band")]
    pub band_hz: [f32; 2],
}

fn default_roll_gain() -> f32 {
    0.4
}
fn default_pitch_gain() -> f32 {
    0.25
}
fn default_body_hz() -> f32 {
    1.5
}
fn default_damping() -> f32 {
    0.5
}
fn default_vibration_rms() -> f32 {
    0.03
}
fn default_vibration_band() -> [f32; 2] {
    [8.0, 20.0]
}

/// Error model of the estimated ego pose.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum PoseError {
    /// The estimate equals the truth.
    #[default]
    None,
    /// Independent Gaussian error per frame.
    Gaussian {
        /// Standard deviation of x and y in metres (≥ 0).
        position_std: f32,
        /// Standard deviation of the heading in degrees (≥ 0).
        yaw_std: f32,
    },
    /// Random-walk drift: the error accumulates Gaussian increments every frame.
    RandomWalk {
        /// Position diffusion in m/√s (≥ 0).
        position_std: f32,
        /// Heading diffusion in degrees/√s (≥ 0).
        yaw_std: f32,
    },
}

impl PoseError {
    /// (position, heading) standard deviations — metres and degrees per frame for
    /// `Gaussian`, per √s for `RandomWalk` — or None without an error.
    pub fn stds(&self) -> Option<(f32, f32)> {
        match *self {
            PoseError::None => None,
            PoseError::Gaussian {
                position_std,
                yaw_std,
            }
            | PoseError::RandomWalk {
                position_std,
                yaw_std,
            } => Some((position_std, yaw_std)),
        }
    }
}

/// How the intensity value of a return is formed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Intensity {
    /// The VLP-16's calibrated reflectivity (default): a diffuse surface of reflectivity
    /// ρ ≤ 1 seen at incidence θ and range r reads 100 · ρ · |cos θ| · min(1, (50 m / r)²)
    /// — calibrated, so independent of range, up to 50 m, and falling off as an
    /// uncalibrated return beyond — rounded to 0–100; a retroreflector (ρ > 1) reads
    /// 100 · ρ, up to 255, at any incidence.
    #[default]
    Reflectivity,
    /// The same value for every return (0–255).
    Constant(f32),
    /// 255 · |cos(incidence angle)|: bright when the beam hits a surface head-on.
    Incidence,
}

/// A Velodyne VLP-16 mounted on the ego vehicle (METHOD.md §1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vlp16 {
    /// Unique name, used in output file names.
    pub name: String,
    /// The Velodyne model: `"VLP-16"` (default), `"HDL-32E"` or `"VLP-32C"` — its lasers,
    /// their origins and firing timing, and the packets a pcap export carries.
    #[serde(
        default,
        with = "velodyne_model",
        skip_serializing_if = "velodyne_model::is_default"
    )]
    pub model: Model,
    /// Position of the sensor origin in `base_link` in metres (z > 0: above the ground).
    pub position: [f32; 3],
    /// Roll of the mount in degrees (default 0).
    #[serde(default)]
    pub roll: f32,
    /// Pitch of the mount in degrees (default 0; positive tilts the sensor forward-down).
    #[serde(default)]
    pub pitch: f32,
    /// Yaw of the mount in degrees (default 0).
    #[serde(default)]
    pub yaw: f32,
    /// Rotation rate in Hz, 5–20 (default 10). All sensors of a scenario share it.
    #[serde(default = "default_rotation_hz")]
    pub rotation_hz: f32,
    /// Standard deviation of the white Gaussian range noise in metres (default 0.006): at
    /// 0 m and head-on where `errors` is on (it grows with range and incidence there), at
    /// every range where it is off.
    #[serde(default = "default_range_noise")]
    pub range_noise_std: f32,
    /// Shortest range reported in metres (default 0.5, the VLP-16's hard cut).
    #[serde(default = "default_min_range")]
    pub min_range: f32,
    /// Longest range reported in metres, ≤ 100 (default 100).
    #[serde(default = "default_max_range")]
    pub max_range: f32,
    /// Probability that a return is lost, in [0, 1) (default 0).
    #[serde(default)]
    pub dropout: f32,
    /// Cast every ray at its own firing time, with the ego and movers where they are then,
    /// as a real sensor sees them (default true). `false` is an idealisation — the world
    /// frozen at the frame time, as in the thesis — and every point's `time` is then 0.
    #[serde(default = "default_skew")]
    pub skew: bool,
    /// Intensity model (default `Reflectivity`).
    #[serde(default)]
    pub intensity: Intensity,
    /// The unit's structured errors (default: fitted to real VLP-16 captures, see
    /// [`SensorErrors`]); `None` for an ideal sensor with white noise only.
    #[serde(default = "SensorErrors::fitted")]
    pub errors: Option<SensorErrors>,
}

/// A [`Model`] in a scenario file by its name (`"HDL-32E"`).
mod velodyne_model {
    use dsgrid_formats::velodyne::Model;
    use serde::{de::Error, Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(model: &Model, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(model.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Model, D::Error> {
        let name = String::deserialize(d)?;
        Model::parse(&name).ok_or_else(|| {
            let known: Vec<&str> = Model::ALL.iter().map(|m| m.name()).collect();
            D::Error::custom(format!(
                "unknown Velodyne model `{name}`: expected one of {}",
                known.join(", ")
            ))
        })
    }

    pub fn is_default(model: &Model) -> bool {
        *model == Model::default()
    }
}

fn default_skew() -> bool {
    true
}
fn default_rotation_hz() -> f32 {
    10.0
}
fn default_range_noise() -> f32 {
    0.0035
}
fn default_min_range() -> f32 {
    0.5
}
fn default_max_range() -> f32 {
    100.0
}

impl Scenario {
    /// Serialises the scenario back to pretty RON (used to record the resolved input).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("a Scenario always serialises")
    }

    /// Common rotation rate of the sensors in Hz.
    pub fn rotation_hz(&self) -> f32 {
        self.sensors.first().map_or(10.0, |s| s.rotation_hz)
    }

    /// Time between frames (one revolution) in seconds: the `dt` of every per-frame filter.
    pub fn frame_period(&self) -> f64 {
        1.0 / f64::from(self.rotation_hz())
    }

    /// Number of frames (revolutions) the scenario spans.
    pub fn frame_count(&self) -> usize {
        (self.duration * f64::from(self.rotation_hz()) + 1e-9).floor() as usize
    }
}
