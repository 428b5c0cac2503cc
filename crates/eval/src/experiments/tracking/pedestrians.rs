//! `pedestrians` (thesis Fig. 4.8–4.10): speed and heading of three pedestrians, maps with per-cell and clustered velocity arrows.

use dsgrid_fusion::cluster::{cluster_velocities, connected_components};
use dsgrid_fusion::{CellState, PipelineConfig};
use dsgrid_sim::Scenario;

use crate::output::{f, Claim, ExperimentReport, FigureEntry, OutDir, Progress};
use crate::plot::{write_figure, PALETTE};
use crate::render::{self, View};
use crate::verdict::Effect;
use crate::{bridge, EvalError};

use crate::drive::tracking::*;

/// The window around Back's turn in `pedestrians`, seconds.
pub const TURN: (f64, f64) = (7.5, 9.5);

/// Runs behind the lag claim: the experiment's own and `LAG_SEEDS − 1` more.
pub const LAG_SEEDS: usize = 5;

/// The turn lag of the last pedestrian in `LAG_SEEDS − 1` more runs, each with the
/// scenario's and the tracker's seeds moved on by 1, 2, … (in parallel; each run is
/// deterministic, so the list is too).
fn other_seed_lags(
    scenario: &Scenario,
    pipeline: &PipelineConfig,
    tc: &TrackingConfig,
    g: dsgrid_fusion::GridGeometry,
    frames: Option<usize>,
    dt: f64,
) -> Result<Vec<f64>, EvalError> {
    use rayon::prelude::*;
    Ok((1..LAG_SEEDS as u64)
        .into_par_iter()
        .map(|r| {
            let mut s = scenario.clone();
            s.seed = scenario.seed.wrapping_add(r);
            let hbof = dsgrid_fusion::hbof::HbofParams {
                seed: tc.hbof.seed.wrapping_add(r),
                ..tc.hbof
            };
            let spec = dsgrid_fusion::trackers::TrackerSpec::Hbof(hbof);
            let run = track(&s, pipeline, spec, g, frames, &mut |_, _, _, _| {});
            run.samples
                .last()
                .and_then(|m| turn_lag(m, TURN, dt))
                .unwrap_or(f64::NAN)
        })
        .collect())
}

/// Thesis Fig. 4.8–4.10: three pedestrians.
pub fn pedestrians(
    scenario: &Scenario,
    base: &PipelineConfig,
    tc: &TrackingConfig,
    frames: Option<usize>,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let pipeline = tc.pipeline(base);
    let g = tc.geometry();
    let (run, images, clusters_rows) =
        track_and_render(scenario, &pipeline, tc, g, frames, progress);
    write_settings(out, &pipeline, tc, Some(scenario))?;
    let names: Vec<String> = scenario.movers.iter().map(|m| m.name.clone()).collect();
    write_velocity(out, &run, &names, &clusters_rows)?;
    let mut headline = write_speed_heading(out, &run, &names)?;
    let (rise, turn_text, claims) =
        turn_findings(scenario, &pipeline, tc, g, frames, out, &run, &names)?;
    let figures = write_figures(out, &names, &rise, &turn_text, (&images, g.resolution))?;
    headline.push(("mean tracker cycle, ms".into(), f(mean(&run.cycle_ms), 2)));
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Pedestrians: speed and heading".into(),
        figures,
        headline,
        notes: vec!["Per-frame cluster counts (dynamic clusters and objects on the static obstacle map): pedestrians/clusters.csv.".into()],
        claims,
        skipped: None,
    })
}

/// Tracks the pedestrians over `frames` frames; at mid-run renders the map with per-cell
/// and with clustered velocity arrows; per frame counts the dynamic clusters and the static
/// map's objects.
fn track_and_render(
    scenario: &Scenario,
    pipeline: &PipelineConfig,
    tc: &TrackingConfig,
    g: dsgrid_fusion::GridGeometry,
    frames: Option<usize>,
    progress: Progress<'_>,
) -> (TrackRun, Vec<render::Image>, Vec<Vec<String>>) {
    let view = MAP_VIEW;
    let mut images = Vec::new();
    let mut clusters_rows = Vec::new();
    let run = track(
        scenario,
        pipeline,
        tc.spec(),
        g,
        frames,
        &mut |k, n, frame, mapper| {
            let cells = tc.label.dynamic_cells(mapper.tracker());
            let clusters = cluster_velocities(&cells, &g);
            let occupied: Vec<u32> = crate::metrics::ds_states(mapper.grid())
                .iter()
                .enumerate()
                .filter(|(_, s)| **s == CellState::Occupied)
                .map(|(i, _)| i as u32)
                .collect();
            let objects = connected_components(&occupied, &g).len();
            clusters_rows.push(vec![
                k.to_string(),
                f(frame.time, 3),
                clusters.len().to_string(),
                objects.to_string(),
            ]);
            // The map renderings at mid-run.
            if k == n / 2 {
                let points: Vec<_> = frame
                    .scans
                    .iter()
                    .flat_map(|s| bridge::estimated_world_points(s).0)
                    .collect();
                let base_img = render::render(mapper.grid(), &points, &view);
                let mut per_cell = base_img.clone();
                // The tracker lists the cells above its own dynamic threshold.
                for c in &cells {
                    let (ix, iy) = g.cell_of_index(c.index as usize);
                    let (x, y) = g.center_of(ix, iy);
                    let to = (x + 0.5 * c.mean[0], y + 0.5 * c.mean[1]);
                    render::draw_arrow(
                        &mut per_cell,
                        &view,
                        g.resolution,
                        (x, y),
                        to,
                        render::ARROW,
                        false,
                    );
                }
                let mut clustered = base_img;
                for c in &clusters {
                    let (x, y) = (c.centroid[0], c.centroid[1]);
                    let to = (x + 2.0 * c.velocity[0], y + 2.0 * c.velocity[1]);
                    render::draw_arrow(
                        &mut clustered,
                        &view,
                        g.resolution,
                        (x, y),
                        to,
                        render::ARROW,
                        true,
                    );
                }
                images.push(per_cell);
                images.push(clustered);
            }
            progress("pedestrians", k as u64 + 1, n as u64);
        },
    );
    (run, images, clusters_rows)
}

/// `velocity.csv` (per frame and pedestrian) and `clusters.csv`.
fn write_velocity(
    out: &OutDir,
    run: &TrackRun,
    names: &[String],
    clusters_rows: &[Vec<String>],
) -> Result<(), EvalError> {
    let mut rows = Vec::new();
    for (m, s) in run.samples.iter().enumerate() {
        for (i, x) in s.iter().enumerate() {
            let (ts, es) = (
                x.truth[0].hypot(x.truth[1]),
                x.estimate[0].hypot(x.estimate[1]),
            );
            rows.push(vec![
                i.to_string(),
                f(x.time, 3),
                names[m].clone(),
                f(ts, 4),
                f(es, 4),
                f(heading_deg(x.truth), 2),
                f(heading_deg(x.estimate), 2),
                f(x.spread, 4),
                u8::from(x.detected).to_string(),
            ]);
        }
    }
    out.csv(
        "velocity.csv",
        &[
            "frame",
            "time_s",
            "pedestrian",
            "true_speed_mps",
            "est_speed_mps",
            "true_heading_deg",
            "est_heading_deg",
            "particle_spread_mps",
            "detected",
        ],
        &rows,
    )?;
    out.csv(
        "clusters.csv",
        &["frame", "time_s", "dynamic_clusters", "static_map_objects"],
        clusters_rows,
    )
}

/// The speed and heading figures; their RMS errors after 1 s as headline numbers.
fn write_speed_heading(
    out: &OutDir,
    run: &TrackRun,
    names: &[String],
) -> Result<Vec<(String, String)>, EvalError> {
    let mut speed = Vec::new();
    let mut heading = Vec::new();
    let mut headline = Vec::new();
    for (m, s) in run.samples.iter().enumerate() {
        let c = PALETTE[m % PALETTE.len()];
        speed.push(series(
            &format!("{} reference", names[m]),
            s.iter()
                .map(|x| (x.time, x.truth[0].hypot(x.truth[1])))
                .collect(),
            lighten(c),
        ));
        speed.push(series(
            &format!("{} HBOF", names[m]),
            s.iter()
                .map(|x| (x.time, x.estimate[0].hypot(x.estimate[1])))
                .collect(),
            c,
        ));
        heading.push(series(
            &format!("{} reference", names[m]),
            s.iter().map(|x| (x.time, heading_deg(x.truth))).collect(),
            lighten(c),
        ));
        heading.push(series(
            &format!("{} HBOF", names[m]),
            s.iter()
                .filter(|x| x.detected)
                .map(|x| (x.time, heading_deg(x.estimate)))
                .collect(),
            c,
        ));
        let settled: Vec<&Sample> = s.iter().filter(|x| x.time >= 1.0).collect();
        let speed_err = rms(settled
            .iter()
            .map(|x| x.estimate[0].hypot(x.estimate[1]) - x.truth[0].hypot(x.truth[1])));
        let heading_err = rms(settled
            .iter()
            .filter(|x| x.detected)
            .map(|x| angle_diff_deg(heading_deg(x.estimate), heading_deg(x.truth))));
        headline.push((
            format!("{}: RMS speed error after 1 s, m/s", names[m]),
            f(speed_err, 3),
        ));
        headline.push((
            format!("{}: RMS heading error after 1 s, °", names[m]),
            f(heading_err, 1),
        ));
    }
    write_figure(
        &out.stem("speed"),
        (1000, 500),
        &chart("Pedestrian speed", "speed (m/s)", speed),
    )?;
    write_figure(
        &out.stem("heading"),
        (1000, 500),
        &chart("Pedestrian heading", "heading (°)", heading),
    )?;
    Ok(headline)
}

/// The time from which a mover's speed estimate stays within 20 % of its reference to the
/// run's end (frames where it stands are not judged); None when its last frame is off.
pub fn settled_from(s: &[Sample]) -> Option<f64> {
    let off = |x: &Sample| {
        let ts = x.truth[0].hypot(x.truth[1]);
        ts > 0.0 && (x.estimate[0].hypot(x.estimate[1]) - ts).abs() > 0.2 * ts
    };
    match s.iter().rposition(off) {
        None => s.first().map(|x| x.time),
        Some(k) => s.get(k + 1).map(|x| x.time),
    }
}

/// Around Back's turn: each pedestrian's settling time ([`settled_from`]), the turn's RMS speed error (as caption
/// text), and the lag claim over `LAG_SEEDS` runs.
#[allow(clippy::too_many_arguments)]
fn turn_findings(
    scenario: &Scenario,
    pipeline: &PipelineConfig,
    tc: &TrackingConfig,
    g: dsgrid_fusion::GridGeometry,
    frames: Option<usize>,
    out: &OutDir,
    run: &TrackRun,
    names: &[String],
) -> Result<(Vec<String>, String, Vec<Claim>), EvalError> {
    // Settling time: from when on the speed estimate stays within 20 % of the reference (a
    // start-up overshoot above it is not "reaching" it).
    let rise: Vec<String> = run
        .samples
        .iter()
        .zip(names)
        .map(|(s, name)| {
            let t = settled_from(s).map_or("never".to_string(), |t| format!("{t:.1} s"));
            format!("{name} {t}")
        })
        .collect();
    // The turn of the last pedestrian (Back) near t = 8 s.
    let turn = run.samples.last().map(|s| {
        let err = |keep: &dyn Fn(f64) -> bool| {
            rms(s
                .iter()
                .filter(|x| x.time >= 1.0 && keep(x.time))
                .map(|x| x.estimate[0].hypot(x.estimate[1]) - x.truth[0].hypot(x.truth[1])))
        };
        (
            err(&|t| (TURN.0..=TURN.1).contains(&t)),
            err(&|t| !(TURN.0..=TURN.1).contains(&t)),
        )
    });
    let turn_text = match turn {
        Some((a, b)) if a.is_finite() && b.is_finite() => format!(
            " Around {}'s turn ({}–{} s) its RMS speed error is {a:.2} m/s, {b:.2} m/s elsewhere after 1 s.",
            names.last().map_or("", String::as_str),
            TURN.0,
            TURN.1
        ),
        _ => String::new(),
    };
    let mut claims = Vec::new();
    let dt = scenario.frame_period();
    let lag = run.samples.last().and_then(|s| turn_lag(s, TURN, dt));
    if let (Some(lag), Some((a, b))) = (lag, turn.filter(|(a, b)| a.is_finite() && b.is_finite())) {
        // The lag is a whole number of frames near one frame: decided over LAG_SEEDS runs
        // (this one and runs with the scenario's and the tracker's seeds moved on).
        let mut lags = vec![lag];
        lags.extend(other_seed_lags(scenario, pipeline, tc, g, frames, dt)?);
        out.csv(
            "turn_lag.csv",
            &["seed_offset", "lag_s"],
            &lags
                .iter()
                .enumerate()
                .map(|(r, l)| vec![r.to_string(), f(*l, 2)])
                .collect::<Vec<_>>(),
        )?;
        let effect = Effect::over_seeds(&lags, dt);
        claims.push(Claim {
            claim: "quick direction changes are tracked with a lag".into(),
            figure: "Fig. 4.9".into(),
            measured: format!(
                "around {}'s turn ({}–{} s) its velocity estimate is closest to the reference delayed by {}: the margin is one frame (pedestrians/turn_lag.csv); RMS speed error {a:.2} m/s there, {b:.2} m/s elsewhere in the first run",
                names.last().map_or("", String::as_str),
                TURN.0,
                TURN.1,
                effect.describe("s", 2),
            ),
            verdict: effect.verdict(), effects: Vec::new(), });
    }
    Ok((rise, turn_text, claims))
}

/// The window of the two mid-run maps.
const MAP_VIEW: View = View {
    center_x: 10.0,
    center_y: 0.0,
    size_m: 16.0,
    scale: 4,
};

/// The figure entries: speed, heading, and the two mid-run maps (written here).
fn write_figures(
    out: &OutDir,
    names: &[String],
    rise: &[String],
    turn_text: &str,
    (images, resolution): (&[render::Image], f64),
) -> Result<Vec<FigureEntry>, EvalError> {
    let mut figures = vec![
        out.figure("speed", "Fig. 4.9", &format!("Speed of {}: estimate (dark) against reference (light). The speed estimates stay within 20 % of the reference from: {}.{turn_text}", names.join(", "), rise.join(", "))),
        out.figure("heading", "Fig. 4.9", "Heading of the three pedestrians (estimate only where particles sit on the pedestrian): Front walks +y (90°), Middle −y (−90°), Back turns."),
    ];
    if images.len() == 2 {
        for (name, title, arrow, img) in [
            (
                "cell_velocities.png",
                "dynamic cells' velocities",
                "velocity (0.5 s of motion)",
                &images[0],
            ),
            (
                "clustered_velocities.png",
                "objects' velocities",
                "velocity (2 s of motion)",
                &images[1],
            ),
        ] {
            crate::map_figure::write_maps(
                &out.path(name),
                &[(title, img)],
                (&MAP_VIEW, resolution),
                &[(arrow, render::ARROW)],
            )?;
        }
        figures.push(FigureEntry {
            png: format!("{}/cell_velocities.png", out.id),
            thesis: "Fig. 4.8".into(),
            caption: "The map at mid-run with the mean velocity of every dynamic cell as a green line (0.5 s of motion).".into(),
        });
        figures.push(FigureEntry {
            png: format!("{}/clustered_velocities.png", out.id),
            thesis: "Fig. 4.10".into(),
            caption: "The same frame with the velocity distributions clustered to one arrow per object (2 s of motion).".into(),
        });
    }
    Ok(figures)
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "pedestrians",
        title: "Pedestrians: speed, heading, clustered velocities",
        thesis: "Fig. 4.8–4.10",
        runs: "scenario pedestrians with its tracker config (30 frames when quick)",
        order: 100,
        run: |ctx: &crate::experiments::Context<'_>| {
            pedestrians(
                &ctx.scenario("pedestrians")?,
                &ctx.config,
                &ctx.tracker("pedestrians")?,
                ctx.frames(30),
                &ctx.out,
                ctx.progress,
            )
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reference turning at 8 s and an estimate that follows it `delay` frames late.
    fn delayed(delay: i64) -> Vec<Sample> {
        let truth = |k: i64| {
            let t = k as f64 * 0.1;
            let a = if t < 8.0 {
                0.0
            } else {
                (t - 8.0).min(1.0) * 3.0
            };
            [1.2 * a.cos(), 1.2 * a.sin()]
        };
        (0..100)
            .map(|k| Sample {
                time: k as f64 * 0.1,
                truth: truth(k),
                estimate: truth(k - delay),
                detected: true,
                spread: 0.0,
                covariance: [[0.0; 2]; 2],
            })
            .collect()
    }

    /// A start-up overshoot is not settling: the estimate settles where it stays within 20 %.
    #[test]
    fn speed_settles_where_it_stays_within_a_fifth() {
        let at = |time: f64, est: f64| Sample {
            time,
            truth: [0.75, 0.0],
            estimate: [est, 0.0],
            detected: true,
            spread: 0.0,
            covariance: [[0.0; 2]; 2],
        };
        // An overshoot to 2.5 m/s at 0.2 s, off again at 0.4 s, within a fifth from 0.6 s.
        let s = [
            at(0.0, 0.0),
            at(0.2, 2.5),
            at(0.4, 0.3),
            at(0.6, 0.8),
            at(0.8, 0.7),
        ];
        assert_eq!(settled_from(&s), Some(0.6));
        assert_eq!(settled_from(&s[3..]), Some(0.6));
        assert_eq!(settled_from(&[at(0.0, 0.75), at(0.1, 2.0)]), None);
    }

    #[test]
    fn the_lag_is_the_delay_that_best_aligns_estimate_and_reference() {
        for delay in [-3, 0, 2, 5] {
            let lag = turn_lag(&delayed(delay), TURN, 0.1).unwrap();
            assert!((lag - delay as f64 * 0.1).abs() < 1e-9, "{delay}: {lag}");
        }
        // Holds from one frame of lag; an estimate on time or ahead does not.
        let verdict = |d| Effect::single(turn_lag(&delayed(d), TURN, 0.1).unwrap(), 0.1).verdict();
        assert_eq!(verdict(2), crate::verdict::Verdict::Holds);
        assert_eq!(verdict(0), crate::verdict::Verdict::NoDifferent);
        assert_eq!(verdict(-2), crate::verdict::Verdict::DoesNotHold);
        // A run that ends before the window: no lag.
        assert_eq!(turn_lag(&delayed(0)[..60], TURN, 0.1), None);
    }
}
