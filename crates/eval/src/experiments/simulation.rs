//! `simulation`: frames, points per scan and simulation time per frame of every bundled
//! scenario at full VLP-16 resolution.

use super::{Context, Experiment};
use crate::output::{f, ExperimentReport, OutDir, Progress};
use crate::{scenarios, simulation, EvalError};

inventory::submit! {
    Experiment {
        id: "simulation",
        title: "Simulation at full VLP-16 resolution",
        thesis: "—",
        runs: "every bundled scenario (20 frames each when quick)",
        order: 0,
        run: |ctx: &Context<'_>| simulation_experiment(ctx, &ctx.out, ctx.quick, ctx.progress),
    }
}

fn simulation_experiment(
    ctx: &Context<'_>,
    out: &OutDir,
    quick: bool,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let mut rows = Vec::new();
    for (name, _) in scenarios::BUNDLED {
        let s = ctx.scenario(name)?;
        let n = if quick {
            20usize.min(s.frame_count())
        } else {
            s.frame_count()
        };
        let done = std::sync::atomic::AtomicU64::new(0);
        rows.push(simulation::summarize(&s, Some(n), &|| {
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(&format!("simulate {name}"), k, n as u64);
        }));
    }
    simulation::write_summaries(&out.root.join(&out.id), &rows)?;
    let mut headline = Vec::new();
    for r in &rows {
        headline.push((
            format!(
                "{}: ms per {}-sensor frame (× real time)",
                r.scenario, r.sensors
            ),
            format!(
                "{} ({})",
                f(r.mean_ms_per_frame, 2),
                f(r.real_time_factor, 1)
            ),
        ));
    }
    Ok(ExperimentReport {
        id: out.id.clone(),
        title: "Simulation at full VLP-16 resolution".into(),
        figures: vec![],
        headline,
        notes: vec!["Frames, points per scan and simulation time per frame of every bundled scenario: simulation/summary.csv.".into()],
        claims: Vec::new(),
        skipped: None,
    })
}
