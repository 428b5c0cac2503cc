//! `urban_static` (thesis §4.1, Fig. 4.1, 4.3, ch. 5): the static street mapped by every
//! algorithm against both truths, map renderings, `run.gif`, and DS against Bayes one
//! change at a time (the ablation).

use super::Context;
use crate::drive::mapping;
use crate::output::ExperimentReport;
use crate::EvalError;
use dsgrid_sim::Simulator;

inventory::submit! {
    super::Experiment {
        id: "urban_static",
        title: "Static urban mapping: DS, Z-difference, log-odds and OctoMap",
        thesis: "Fig. 4.1, 4.3, ch. 5",
        runs: "scenario urban_static (30 frames when quick)",
        order: 10,
        run,
    }
}

fn run(ctx: &Context<'_>) -> Result<ExperimentReport, EvalError> {
    let scenario = ctx.scenario("urban_static")?;
    let sim = Simulator::new(&scenario);
    let geometry = mapping::scene_geometry(
        &sim,
        ctx.config.grid.resolution,
        mapping::margin::URBAN_STATIC,
    );
    let n = if ctx.quick { 30 } else { sim.frame_count() };
    let setup = mapping::MappingSetup {
        scenario,
        config: ctx.config,
        geometry,
        frames: Some(n),
        render_frames: vec![n / 4, n / 2, 3 * n / 4, n - 1],
        gif_every: if ctx.quick { 3 } else { 5 },
        poses: Default::default(),
        export_maps: false,
        ablation: true,
    };
    Ok(mapping::run(&setup, &ctx.out, ctx.progress, None, &ctx.meter)?.0)
}
