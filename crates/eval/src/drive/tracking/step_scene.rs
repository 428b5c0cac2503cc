//! The step-response scenes of the tracking experiments: one object at rest that starts
//! moving in +x at t = 0, and the grid over its path.

use dsgrid_fusion::GridGeometry;
use dsgrid_sim::Scenario;

use crate::EvalError;

/// A step-response scene: an object of half extents `half` (m) at rest at (4, y), moving
/// in +x at `speed` from t = 0 for `motion` seconds.
pub fn step_scene(speed: f64, half: [f64; 3], y: f64, motion: f64) -> Result<Scenario, EvalError> {
    let text = format!(
        r#"Scenario(
    name: "cross_punishment_step",
    duration: {duration},
    start_time: -1.0,
    seed: 5,
    movers: [(
        name: "object",
        shape: Box(center: (0, 0, {hz}), half_extents: ({hx}, {hy}, {hz})),
        trajectory: Velocity(start: (x: 4.0, y: {y}), vx: Step(t0: 0.0, after: {speed}), vy: Constant(0.0)),
    )],
    ego: (trajectory: Stationary((x: 0, y: 0))),
    sensors: [
        (name: "front_left", position: (1.2, 0.7, 1.9), pitch: 4.0, yaw: 20.0),
        (name: "front_right", position: (1.2, -0.7, 1.9), pitch: 4.0, yaw: -20.0),
    ],
)"#,
        duration = 1.0 + motion,
        hx = half[0],
        hy = half[1],
        hz = half[2],
    );
    Ok(Scenario::from_bytes(
        text.as_bytes(),
        "cross_punishment step scene",
    )?)
}

/// The grid over a step scene's path.
pub fn path_grid(speed: f64, motion: f64, y: f64, resolution: f64) -> GridGeometry {
    let x1 = 4.0 + speed * motion + 4.0;
    GridGeometry::centered((1.0 + x1) / 2.0, y, x1 - 1.0, 10.0, resolution)
}
