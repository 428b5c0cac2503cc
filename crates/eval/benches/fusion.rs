//! Criterion benchmark of one two-sensor frame through the DS mapping pipeline: ground
//! separation + sensor model + Dempster fusion of 2 × ~16,000 returns (of 2 × 28,800 rays)
//! of `urban_static` into a 60 m × 60 m grid at 0.1 m, in steady state (the grid already
//! holds the previous frames). One benchmark per ground separator, and the Bayesian
//! log-odds baseline on the same labelled points for comparison.
//!
//! Target (issue 3): ≤ 3 ms per frame with the cubic filter on 2 cores.
//! Run: `cargo bench -p dsgrid-eval --bench fusion`.

use criterion::{criterion_group, criterion_main, Criterion};
use dsgrid_eval::{bridge, scenarios};
use dsgrid_fusion::baseline::LogOddsGrid;
use dsgrid_fusion::ground::{CubicFilter, GroundMethod, GroundSeparator};
use dsgrid_fusion::{Pipeline, PipelineConfig};
use dsgrid_sim::Simulator;

type Clouds = Vec<bridge::WorldScan>;

fn frames(c: &mut Criterion) {
    let scenario = scenarios::bundled("urban_static").unwrap().unwrap();
    let sim = Simulator::new(&scenario);
    let mid = sim.frame_count() / 2;
    let clouds: Vec<Clouds> = (mid - 10..=mid)
        .map(|k| {
            sim.frame(k)
                .scans
                .iter()
                .map(bridge::estimated_world_points)
                .collect()
        })
        .collect();
    let ego = sim.frame(mid).ego_true.translation.vector;
    let mut config = PipelineConfig::default();
    config.grid.center_x = f64::from(ego.x);
    config.grid.center_y = f64::from(ego.y);
    let geometry = config.grid.geometry();
    let points: usize = clouds[10].iter().map(|c| c.0.len()).sum();
    eprintln!("frame {mid}: {points} returns in 2 scans");

    let mut group = c.benchmark_group("frame");
    for (name, method) in [
        ("cubic", GroundMethod::Cubic),
        ("ransac", GroundMethod::Ransac),
        ("zdiff", GroundMethod::ZDifference),
    ] {
        config.ground.method = method;
        let mut pipeline = Pipeline::new(&config, geometry);
        for frame in &clouds[..10] {
            for (pts, origin) in frame {
                pipeline.add_scan(pts, origin);
            }
            pipeline.end_cycle();
        }
        group.bench_function(name, |b| {
            b.iter(|| {
                for (pts, origin) in &clouds[10] {
                    pipeline.add_scan(pts, origin);
                }
                pipeline.end_cycle();
            })
        });
    }
    let cubic = CubicFilter::default();
    let mut log_odds = LogOddsGrid::new(geometry, config.log_odds);
    let mut labels = Vec::new();
    group.bench_function("log_odds_cubic", |b| {
        b.iter(|| {
            for (pts, _) in &clouds[10] {
                cubic.separate(pts, &mut labels);
                log_odds.update(pts, &labels);
            }
        })
    });
    group.finish();
}

/// Memory of the locally fixed 1 km × 200 m map at 0.1 m after the whole 60 s drive.
fn map_memory() {
    let scenario = scenarios::bundled("urban_static").unwrap().unwrap();
    let sim = Simulator::new(&scenario);
    let config = PipelineConfig::default();
    let geometry = dsgrid_fusion::GridGeometry {
        origin_x: -400.0,
        origin_y: -100.0,
        resolution: 0.1,
        width: 10_000,
        height: 2_000,
    };
    let mut pipeline = Pipeline::new(&config, geometry);
    for k in 0..sim.frame_count() {
        for scan in &sim.frame(k).scans {
            let (pts, origin) = bridge::estimated_world_points(scan);
            pipeline.add_scan(&pts, &origin);
        }
        pipeline.end_cycle();
    }
    let g = pipeline.grid();
    eprintln!(
        "1 km x 200 m map after the 60 s urban_static drive: {} observed cells ({:.0} m2), {} tiles, {:.1} MB = {:.1} bytes per observed cell (dense f32 triple: {:.0} MB)",
        g.observed_cells(),
        g.observed_cells() as f64 * 0.01,
        g.allocated_tiles(),
        g.memory_bytes() as f64 / 1e6,
        g.memory_bytes() as f64 / g.observed_cells() as f64,
        geometry.len() as f64 * 12.0 / 1e6
    );
}

fn memory(_: &mut Criterion) {
    map_memory();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(4));
    targets = frames, memory
}
criterion_main!(benches);
