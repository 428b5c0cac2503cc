//! The comparison's trackers and cases: which trackers run, on which scenes and grids.

use dsgrid_fusion::trackers::TrackerSpec;
use dsgrid_fusion::GridGeometry;
use dsgrid_sim::Scenario;

use crate::EvalError;

use crate::drive::tracking::*;

/// The trackers compared, in table order: (id, label). Besides the three the thesis's
/// question asks about, variants that test the explanations: the HBOF with four times the
/// particles (is the budget what a car lacks?) and twice the acceleration noise (is the lag
/// how fast the velocity hypotheses may change?), and the DS-DOGM without its static layer
/// (the paper's filter, whose particles carry the static mass too: is that what makes it
/// call structure dynamic?).
pub const TRACKERS: [(&str, &str); 6] = [
    ("hbof", "HBOF"),
    ("hbof_cp", "HBOF + cross-punishment"),
    ("hbof_4n", "HBOF, 4 × N"),
    ("hbof_2a", "HBOF, 2 × σ_a"),
    ("dogm", "DS-DOGM"),
    ("dogm_paper", "DS-DOGM without static layer"),
];

/// The trackers of run `r`, in [`TRACKERS`] order: every seed offset by `r`; the DS-DOGM
/// at the HBOF's particle count N, with and without its static layer.
pub(super) fn specs(tc: &TrackingConfig, r: u64) -> [TrackerSpec; 6] {
    let h = dsgrid_fusion::hbof::HbofParams {
        seed: tc.hbof.seed.wrapping_add(r),
        ..tc.hbof
    };
    let d = dsgrid_fusion::dogm::DogmParams {
        particles: tc.hbof.particles,
        seed: tc.dogm.seed.wrapping_add(r),
        ..tc.dogm
    };
    let dogm = TrackerSpec::Dogm(d);
    let dogm_paper = TrackerSpec::Dogm(dsgrid_fusion::dogm::DogmParams {
        static_layer: false,
        ..d
    });
    use dsgrid_fusion::hbof::HbofParams as P;
    [
        TrackerSpec::Hbof(P {
            cross_punishment: false,
            ..h
        }),
        TrackerSpec::Hbof(P {
            cross_punishment: true,
            ..h
        }),
        TrackerSpec::Hbof(P {
            cross_punishment: false,
            particles: 4 * h.particles,
            ..h
        }),
        TrackerSpec::Hbof(P {
            cross_punishment: false,
            accel_std_mps2: 2.0 * h.accel_std_mps2,
            ..h
        }),
        dogm,
        dogm_paper,
    ]
}

/// One case of the comparison.
pub struct Case {
    /// Id in the CSVs.
    pub id: &'static str,
    /// Label in tables and figures.
    pub label: String,
    /// The scene.
    pub scenario: Scenario,
    /// The tracking grid (fixed, or following the vehicle).
    pub grid: TrackingGrid,
    /// Monte-Carlo runs.
    pub runs: usize,
    /// Frames tracked (all when None).
    pub frames: Option<usize>,
    /// A step response (convergence is measured) rather than a continuous motion (lag is).
    pub step: bool,
    /// A step run converges when it does within this time of the step, s: at most
    /// [`CONVERGED_WITHIN_S`], and [`OBSERVED_FOR_S`] before the run's end (0 for
    /// continuous motion).
    pub within_s: f64,
}

/// The cases: the moving box and the pedestrians once each (their own grids), the three
/// step responses `runs` times, and the drive through traffic once (its grid following the
/// vehicle).
pub fn cases(
    (moving_box, box_grid): (Scenario, GridGeometry),
    (pedestrians, walk_grid): (Scenario, GridGeometry),
    (traffic, traffic_grid): (Scenario, TrackingGrid),
    resolution: f64,
    runs: usize,
    frames: Option<usize>,
) -> Result<Vec<Case>, EvalError> {
    let motion = |v: f64| (40.0 / v).min(3.5);
    let step = |id, label: &str, speed: f64, half: [f64; 3], y: f64| -> Result<Case, EvalError> {
        Ok(Case {
            id,
            label: label.into(),
            scenario: step_scene(speed, half, y, motion(speed))?,
            grid: path_grid(speed, motion(speed), y, resolution).into(),
            runs,
            frames: None,
            step: true,
            within_s: CONVERGED_WITHIN_S.min(motion(speed) - OBSERVED_FOR_S),
        })
    };
    Ok(vec![
        Case {
            id: "moving_box",
            label: "moving box (sine)".into(),
            scenario: moving_box,
            grid: box_grid.into(),
            runs: 1,
            frames,
            step: false,
            within_s: 0.0,
        },
        Case {
            id: "pedestrians",
            label: "pedestrians".into(),
            scenario: pedestrians,
            grid: walk_grid.into(),
            runs: 1,
            frames,
            step: false,
            within_s: 0.0,
        },
        step(
            "step_box",
            "0.5 m box, 5 m/s step",
            5.0,
            [0.25, 0.25, 0.5],
            2.0,
        )?,
        step("step_car", "4.5 × 1.8 m car, 5 m/s step", 5.0, CAR, 3.0)?,
        step(
            "step_car_fast",
            "4.5 × 1.8 m car, 15 m/s step",
            15.0,
            CAR,
            3.0,
        )?,
        Case {
            id: "traffic",
            label: "driving 10 m/s through traffic (grid following the vehicle)".into(),
            scenario: traffic,
            grid: traffic_grid,
            runs: 1,
            frames,
            step: false,
            within_s: 0.0,
        },
    ])
}

/// Half extents of the car-sized object, m.
pub const CAR: [f64; 3] = [2.25, 0.9, 0.75];

/// Frames from this time on are scored (the trackers start with no particles; a step
/// starts at t = 0).
pub const SCORED_FROM_S: f64 = 1.0;

/// How many frames after the DS map first reads a cell as known (occupied or free) the cell
/// counts as newly seen (0.5 s at 10 Hz).
pub const YOUNG_FRAMES: usize = 5;

/// Steps of each stretch of the traffic drive the aliasing comparison carries a grid
/// through (2 s at 10 Hz: 20 m at the drive's speed, a third of the grid's length).
pub const ALIASING_HORIZON: usize = 20;

/// A step run converges when it does within this time of the step and stays so to the run's
/// end: the one rule of `comparison.csv`, `convergence.csv`, `step_convergence.csv` and the
/// claims. A run of 3.5 s of motion observes for a second that it stays; a shorter one (the
/// 15 m/s car's 2.7 s, its path kept to 40 m) is judged [`OBSERVED_FOR_S`] before its end.
pub const CONVERGED_WITHIN_S: f64 = 2.5;

/// How long a step run observes that a converged estimate stays converged, s.
pub const OBSERVED_FOR_S: f64 = 1.0;

/// The margin of the convergence claim: a tenth of the runs.
pub const CLAIM_MARGIN: f64 = 0.1;
