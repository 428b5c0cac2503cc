//! Trajectories: where a mover or the ego vehicle is at time t, and how fast it moves.
//!
//! Every trajectory is evaluated in closed form (no numerical integration), so the state at
//! any time is exact and independent of the frame rate: velocity profiles are integrated
//! analytically, waypoint paths are parametrised by arc length with constant speed per leg
//! and corners rounded by circular arcs.

use std::f64::consts::TAU;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2};

use crate::scenario::{Attitude, Pose2, Profile, Trajectory};

/// Planar kinematic state of a trajectory at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionState {
    /// Position in metres.
    pub position: Vector2<f64>,
    /// Heading in radians, counter-clockwise from +x.
    pub yaw: f64,
    /// Velocity in m/s.
    pub velocity: Vector2<f64>,
    /// Heading rate in rad/s.
    pub yaw_rate: f64,
}

impl MotionState {
    /// Lateral acceleration v·ω in m/s² (positive in a left turn).
    pub fn lateral_acceleration(&self) -> f64 {
        self.velocity.norm() * self.yaw_rate
    }
}

impl Profile {
    /// Velocity v(t) in m/s.
    pub fn value(&self, t: f64) -> f64 {
        match *self {
            Profile::Constant(v) => f64::from(v),
            Profile::Sine {
                amplitude,
                period,
                phase,
                offset,
            } => f64::from(offset) + f64::from(amplitude) * (omega(period) * t + rad(phase)).sin(),
            Profile::Cosine {
                amplitude,
                period,
                phase,
                offset,
            } => f64::from(offset) + f64::from(amplitude) * (omega(period) * t + rad(phase)).cos(),
            Profile::Step { t0, before, after } => f64::from(if t < t0 { before } else { after }),
        }
    }

    /// Acceleration dv/dt in m/s² (zero for steps except at the jump).
    pub fn derivative(&self, t: f64) -> f64 {
        match *self {
            Profile::Constant(_) | Profile::Step { .. } => 0.0,
            Profile::Sine {
                amplitude,
                period,
                phase,
                ..
            } => f64::from(amplitude) * omega(period) * (omega(period) * t + rad(phase)).cos(),
            Profile::Cosine {
                amplitude,
                period,
                phase,
                ..
            } => -f64::from(amplitude) * omega(period) * (omega(period) * t + rad(phase)).sin(),
        }
    }

    /// Displacement ∫₀ᵗ v(s) ds in metres (negative t integrates backwards).
    pub fn integral(&self, t: f64) -> f64 {
        match *self {
            Profile::Constant(v) => f64::from(v) * t,
            Profile::Sine {
                amplitude,
                period,
                phase,
                offset,
            } => {
                let (w, p) = (omega(period), rad(phase));
                f64::from(offset) * t + f64::from(amplitude) / w * (p.cos() - (w * t + p).cos())
            }
            Profile::Cosine {
                amplitude,
                period,
                phase,
                offset,
            } => {
                let (w, p) = (omega(period), rad(phase));
                f64::from(offset) * t + f64::from(amplitude) / w * ((w * t + p).sin() - p.sin())
            }
            Profile::Step { t0, before, after } => {
                f64::from(before) * (t.min(t0) - 0f64.min(t0))
                    + f64::from(after) * (t.max(t0) - 0f64.max(t0))
            }
        }
    }
}

fn omega(period: f32) -> f64 {
    TAU / f64::from(period)
}

fn rad(deg: f32) -> f64 {
    f64::from(deg).to_radians()
}

/// One piece of a waypoint path.
#[derive(Debug, Clone, Copy)]
enum Piece {
    Line {
        start: Vector2<f64>,
        direction: Vector2<f64>,
    },
    Arc {
        center: Vector2<f64>,
        radius: f64,
        start_angle: f64,
        /// +1 counter-clockwise (left turn), −1 clockwise.
        turn: f64,
    },
}

#[derive(Debug, Clone, Copy)]
struct Timed {
    piece: Piece,
    length: f64,
    speed: f64,
    /// Time since departure at which this piece begins.
    begin: f64,
}

/// A waypoint path compiled into lines and arcs with their timing.
#[derive(Debug, Clone)]
pub struct Path {
    pieces: Vec<Timed>,
    depart: f64,
    start: Vector2<f64>,
    end: Vector2<f64>,
    first_yaw: f64,
    last_yaw: f64,
}

/// Tangent length of the arc of radius `r` that rounds a corner between unit directions
/// `d_in` and `d_out`; `None` when the corner is straight.
pub(crate) fn fillet_tangent(d_in: Vector2<f64>, d_out: Vector2<f64>, r: f64) -> Option<f64> {
    let turn = d_in.perp(&d_out).atan2(d_in.dot(&d_out)).abs();
    (turn > 1e-9 && r > 0.0).then(|| r * (turn / 2.0).tan())
}

impl Path {
    /// Builds the path; the points, speeds and radius must have passed validation
    /// (distinct consecutive points, positive speeds, arcs that fit their legs).
    pub fn new(points: &[(Vector2<f64>, f64)], turn_radius: f64, depart: f64) -> Path {
        let n = points.len();
        let dirs: Vec<Vector2<f64>> = (0..n - 1)
            .map(|i| (points[i + 1].0 - points[i].0).normalize())
            .collect();
        // Tangent length cut off both ends of each inner corner.
        let cut: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 || i == n - 1 {
                    0.0
                } else {
                    fillet_tangent(dirs[i - 1], dirs[i], turn_radius).unwrap_or(0.0)
                }
            })
            .collect();
        let mut pieces = Vec::new();
        let mut begin = 0.0;
        let mut push = |piece: Piece, length: f64, speed: f64, pieces: &mut Vec<Timed>| {
            if length > 1e-12 {
                pieces.push(Timed {
                    piece,
                    length,
                    speed,
                    begin,
                });
                begin += length / speed;
            }
        };
        for i in 0..n - 1 {
            let (p, speed) = points[i];
            let d = dirs[i];
            let leg = (points[i + 1].0 - p).norm();
            let start = p + d * cut[i];
            push(
                Piece::Line {
                    start,
                    direction: d,
                },
                leg - cut[i] - cut[i + 1],
                speed,
                &mut pieces,
            );
            if i + 1 < n - 1 && cut[i + 1] > 0.0 {
                let d_out = dirs[i + 1];
                let turn = d.perp(&d_out).signum();
                let corner_in = points[i + 1].0 - d * cut[i + 1];
                let normal = Vector2::new(-d.y, d.x) * turn;
                let center = corner_in + normal * turn_radius;
                let start_angle = (corner_in - center).y.atan2((corner_in - center).x);
                let sweep = d.perp(&d_out).atan2(d.dot(&d_out)).abs();
                let arc = Piece::Arc {
                    center,
                    radius: turn_radius,
                    start_angle,
                    turn,
                };
                push(arc, sweep * turn_radius, speed, &mut pieces);
            }
        }
        Path {
            pieces,
            depart,
            start: points[0].0,
            end: points[n - 1].0,
            first_yaw: dirs[0].y.atan2(dirs[0].x),
            last_yaw: dirs[n - 2].y.atan2(dirs[n - 2].x),
        }
    }

    /// Total time from departure to arrival in seconds.
    pub fn travel_time(&self) -> f64 {
        self.pieces
            .last()
            .map_or(0.0, |p| p.begin + p.length / p.speed)
    }

    /// State at scenario time `t`.
    pub fn state(&self, t: f64) -> MotionState {
        let tau = t - self.depart;
        let rest = |position, yaw| MotionState {
            position,
            yaw,
            velocity: Vector2::zeros(),
            yaw_rate: 0.0,
        };
        if tau <= 0.0 || self.pieces.is_empty() {
            return rest(self.start, self.first_yaw);
        }
        if tau >= self.travel_time() {
            return rest(self.end, self.last_yaw);
        }
        let k = self.pieces.partition_point(|p| p.begin <= tau) - 1;
        let timed = &self.pieces[k];
        let s = (tau - timed.begin) * timed.speed;
        match timed.piece {
            Piece::Line { start, direction } => MotionState {
                position: start + direction * s,
                yaw: direction.y.atan2(direction.x),
                velocity: direction * timed.speed,
                yaw_rate: 0.0,
            },
            Piece::Arc {
                center,
                radius,
                start_angle,
                turn,
            } => {
                let angle = start_angle + turn * s / radius;
                let radial = Vector2::new(angle.cos(), angle.sin());
                let tangent = Vector2::new(-radial.y, radial.x) * turn;
                MotionState {
                    position: center + radial * radius,
                    yaw: tangent.y.atan2(tangent.x),
                    velocity: tangent * timed.speed,
                    yaw_rate: turn * timed.speed / radius,
                }
            }
        }
    }
}

/// A trajectory compiled for fast evaluation.
#[derive(Debug, Clone)]
pub enum Motion {
    /// Fixed pose.
    Stationary(MotionState),
    /// Waypoint path.
    Path(Path),
    /// Velocity profiles from a start pose.
    Velocity {
        /// Pose at t = 0.
        start: Pose2,
        /// x profile.
        vx: Profile,
        /// y profile.
        vy: Profile,
        /// Heading follows the velocity.
        face_motion: bool,
    },
}

impl Motion {
    /// Compiles a validated trajectory.
    pub fn new(trajectory: &Trajectory) -> Motion {
        match trajectory {
            Trajectory::Stationary(p) => Motion::Stationary(MotionState {
                position: Vector2::new(f64::from(p.x), f64::from(p.y)),
                yaw: rad(p.yaw),
                velocity: Vector2::zeros(),
                yaw_rate: 0.0,
            }),
            Trajectory::Waypoints {
                points,
                speed,
                turn_radius,
                depart,
            } => {
                let pts: Vec<(Vector2<f64>, f64)> = points
                    .iter()
                    .map(|w| {
                        let v = f64::from(w.speed.unwrap_or(*speed));
                        (Vector2::new(f64::from(w.x), f64::from(w.y)), v)
                    })
                    .collect();
                Motion::Path(Path::new(&pts, f64::from(*turn_radius), *depart))
            }
            Trajectory::Velocity {
                start,
                vx,
                vy,
                face_motion,
            } => Motion::Velocity {
                start: *start,
                vx: *vx,
                vy: *vy,
                face_motion: *face_motion,
            },
        }
    }

    /// State at scenario time `t`.
    pub fn state(&self, t: f64) -> MotionState {
        match self {
            Motion::Stationary(s) => *s,
            Motion::Path(p) => p.state(t),
            Motion::Velocity {
                start,
                vx,
                vy,
                face_motion,
            } => {
                let velocity = Vector2::new(vx.value(t), vy.value(t));
                let position = Vector2::new(
                    f64::from(start.x) + vx.integral(t),
                    f64::from(start.y) + vy.integral(t),
                );
                let speed2 = velocity.norm_squared();
                let (yaw, yaw_rate) = if *face_motion && speed2 > 1e-12 {
                    let accel = Vector2::new(vx.derivative(t), vy.derivative(t));
                    (velocity.y.atan2(velocity.x), velocity.perp(&accel) / speed2)
                } else {
                    (rad(start.yaw), 0.0)
                };
                MotionState {
                    position,
                    yaw,
                    velocity,
                    yaw_rate,
                }
            }
        }
    }
}

/// Roll and pitch in radians of a body in a given motion state (`Suspension`: 0 here; its
/// attitude depends on the history, see `body::BodyMotion`).
pub fn attitude(attitude: &Attitude, state: &MotionState) -> (f64, f64) {
    match *attitude {
        Attitude::Level => (0.0, 0.0),
        Attitude::Constant { roll, pitch } => (rad(roll), rad(pitch)),
        Attitude::LateralAcceleration { gain, max } => {
            let max = rad(max);
            let roll = (rad(gain) * state.lateral_acceleration()).clamp(-max, max);
            (roll, 0.0)
        }
        // Integrated over the run by `body::BodyMotion`, not a function of one state.
        Attitude::Suspension(_) => (0.0, 0.0),
    }
}

/// The 3-D pose of a frame on the ground: translation (x, y, ground height there), rotation
/// yaw · pitch · roll (intrinsic Z-Y-X, REP-103).
pub fn ground_pose(
    state: &MotionState,
    ground_height: f64,
    roll: f64,
    pitch: f64,
) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(state.position.x, state.position.y, ground_height),
        UnitQuaternion::from_euler_angles(roll, pitch, state.yaw),
    )
}
