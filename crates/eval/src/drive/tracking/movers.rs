//! Tracking every mover of a user scenario (`dsgrid run`).

use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;

use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::plot::{write_figure, PALETTE};
use crate::EvalError;

use super::common::{chart, lighten, series, velocity_cells, write_settings, VELOCITY_COLUMNS};
use super::config::TrackingConfig;
use super::metrics::{mean, rms};
use super::track::{track, Sample, TrackingGrid};

/// Tracks every mover of a user scenario (`dsgrid run`): per frame and mover the true and
/// estimated velocity into `tracking.csv`, speed over time into `speed.png/svg`, the RMS
/// velocity error per mover as headline. The grid is `grid` (the scene's, unless `tc` was
/// given with its own extent; fixed, or following the vehicle). With `bag`, the tracker's cell velocities, clusters
/// and (once per [`crate::bag_sink::MAP_PERIOD_S`]) cell layers go into it every frame.
pub fn movers(
    scenario: &Scenario,
    base: &PipelineConfig,
    tc: &TrackingConfig,
    grid: TrackingGrid,
    out: &OutDir,
    progress: Progress<'_>,
    mut bag: Option<&mut crate::bag_sink::RunBag>,
) -> Result<ExperimentReport, EvalError> {
    crate::dynamic::check_budget(
        &grid.geometry,
        tc.spec().particles(),
        "the tracker's grid and particles",
    )?;
    let pipeline = tc.pipeline(base);
    // The merged config passes the same rules as any other.
    pipeline.validate("the pipeline config with the tracker's free_space")?;
    let mut bag_error = None;
    // The tracking DS map's memory over the run: flat when the grid follows the vehicle.
    let (mut peak_map, mut end_map) = (0usize, 0usize);
    // Per frame the clusters of the cells the labelling rule calls dynamic.
    let mut objects = Vec::new();
    let run = track(
        scenario,
        &pipeline,
        tc.spec(),
        grid,
        None,
        &mut |k, n, frame, mapper| {
            progress("tracking", k as u64 + 1, n as u64);
            end_map = mapper.grid().memory_bytes();
            peak_map = peak_map.max(end_map);
            let cells = tc.label.dynamic_cells(mapper.tracker());
            let clusters = dsgrid_fusion::cluster::cluster_velocities(&cells, &mapper.geometry());
            if let Some(bag) = bag.as_deref_mut() {
                if bag_error.is_none() {
                    let layers = bag.map_due(k, k + 1 == n);
                    bag_error = bag
                        .tracking(frame.time, mapper.grid(), &cells, &clusters, layers)
                        .err();
                }
            }
            objects.extend(clusters.into_iter().map(|c| (k, frame.time, c)));
        },
    );
    if let Some(e) = bag_error {
        return Err(e);
    }
    write_settings(out, &pipeline, tc, None)?;
    let names: Vec<&str> = scenario.movers.iter().map(|m| m.name.as_str()).collect();
    write_tracking(out, &names, &run.samples)?;
    super::objects::write_objects(&out.path("objects.csv"), &objects)?;
    write_figure(
        &out.stem("speed"),
        (1000, 500),
        &chart(
            &format!("Mover speed: {} estimate against truth", tc.tracker.title()),
            "speed (m/s)",
            speed_series(&names, &run.samples, tc.tracker.title()),
        ),
    )?;
    let mut headline: Vec<(String, String)> = names
        .iter()
        .zip(&run.samples)
        .map(|(name, s)| error_after_first_second(name, s))
        .collect();
    headline.push(("mean tracker cycle, ms".into(), f(mean(&run.cycle_ms), 2)));
    headline.push((
        format!(
            "tracking DS map memory ({}), peak / at the end, MiB",
            if grid.follow.is_some() {
                "grid following the vehicle"
            } else {
                "fixed grid"
            }
        ),
        format!(
            "{} / {}",
            f(peak_map as f64 / 1048576.0, 1),
            f(end_map as f64 / 1048576.0, 1)
        ),
    ));
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: format!("{}: velocity tracking", scenario.name),
        figures: vec![out.figure(
            "speed",
            "Fig. 4.9",
            &format!(
                "Speed of every mover: {} estimate (dark) against the scenario's truth (light).",
                tc.tracker.title()
            ),
        )],
        headline,
        notes: vec![format!(
            "Per frame and mover: {id}/tracking.csv; per frame the objects found (clusters of the cells the labelling rule calls dynamic: centroid, velocity, cells, dynamic mass): {id}/objects.csv.",
            id = out.id
        )],
        claims: Vec::new(),
        skipped: None,
    })
}

/// `tracking.csv`: per frame and mover the true and estimated velocity, the particles'
/// spread and whether particles were on the mover.
fn write_tracking(out: &OutDir, names: &[&str], samples: &[Vec<Sample>]) -> Result<(), EvalError> {
    let mut rows = Vec::new();
    for (name, s) in names.iter().zip(samples) {
        for (i, x) in s.iter().enumerate() {
            let mut row = vec![i.to_string(), f(x.time, 3), (*name).to_string()];
            row.extend(velocity_cells(x));
            rows.push(row);
        }
    }
    let mut header = vec!["frame", "time_s", "mover"];
    header.extend(VELOCITY_COLUMNS);
    out.csv("tracking.csv", &header, &rows)
}

/// Per mover two speed lines: the reference (light) and the estimate of `tracker` (dark).
fn speed_series(
    names: &[&str],
    samples: &[Vec<Sample>],
    tracker: &str,
) -> Vec<crate::plot::Series> {
    let mut speed = Vec::new();
    for (m, (name, s)) in names.iter().zip(samples).enumerate() {
        let c = PALETTE[m % PALETTE.len()];
        speed.push(series(
            &format!("{name} reference"),
            s.iter()
                .map(|x| (x.time, x.truth[0].hypot(x.truth[1])))
                .collect(),
            lighten(c),
        ));
        speed.push(series(
            &format!("{name} {tracker}"),
            s.iter()
                .map(|x| (x.time, x.estimate[0].hypot(x.estimate[1])))
                .collect(),
            c,
        ));
    }
    speed
}

/// A mover's headline entry: its RMS velocity error after its first second tracked.
fn error_after_first_second(name: &str, s: &[Sample]) -> (String, String) {
    let err = rms(s
        .iter()
        .filter(|x| x.time >= s[0].time + 1.0)
        .map(|x| (x.estimate[0] - x.truth[0]).hypot(x.estimate[1] - x.truth[1])));
    (
        format!("{name}: RMS velocity error after the first second, m/s"),
        if err.is_nan() {
            "— (the run ends within its first second)".into()
        } else {
            f(err, 3)
        },
    )
}
