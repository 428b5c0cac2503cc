//! Criterion benchmark of one two-sensor frame through the DS mapping pipeline: ground
//! separation + sensor model + Dempster fusion of 2 × ~16,000 returns (of 2 × 28,944 rays)
//! of `urban_static` into a 60 m × 60 m grid at 0.1 m, in steady state (the grid already
//! holds the previous frames). One benchmark per ground separator, and the Bayesian
//! log-odds baseline on the same labelled points for comparison.
//!
//! Targets: ≤ 3 ms per frame with the cubic filter on 2 cores; the fault-tolerant
//! model with σ = 0.2 m ≤ 4× the plain cubic frame measured in the same run; the
//! swept free space (`cubic_swept_free_space`) reported against `cubic`, and the log-odds
//! grid's clearing along every beam (`log_odds_cubic_beams`, OctoMap's model) and along
//! the DS sweep (`log_odds_cubic_swept`) against `log_odds_cubic`, and OctoMap's model on
//! the band's voxels (`octomap`).
//! Run: `cargo bench -p dsgrid-eval --bench fusion`.

use criterion::{criterion_group, criterion_main, Criterion};
use dsgrid_eval::{bridge, scenarios};
use dsgrid_fusion::baseline::{LogOddsGrid, LogOddsParams, Misses, OctoMapGrid};
use dsgrid_fusion::ground::{CubicFilter, GroundMethod, GroundSeparator, Label};
use dsgrid_fusion::sensor_model::{self, ScanInput, SensorModel};
use dsgrid_fusion::{Pipeline, PipelineConfig};
use dsgrid_sim::Simulator;

type Clouds = Vec<bridge::WorldScan>;

fn frames(c: &mut Criterion) {
    let scenario = scenarios::bundled("urban_static").unwrap().unwrap();
    let sim = Simulator::new(&scenario);
    let mid = sim.frame_count() / 2;
    let clouds: Vec<Clouds> = (mid - 10..=mid)
        .map(|k| bridge::estimated_scans(&sim.frame(k)))
        .collect();
    let ego = sim.frame(mid).ego_true.translation.vector;
    let mut config = PipelineConfig::default();
    config.grid.center_x = f64::from(ego.x);
    config.grid.center_y = f64::from(ego.y);
    let geometry = config.grid.geometry();
    let points: usize = clouds[10].iter().map(|c| c.0.len()).sum();
    eprintln!("frame {mid}: {points} returns in 2 scans");

    let mut group = c.benchmark_group("frame");
    // The configuration, a pipeline in steady state (10 frames fused), one frame timed.
    let mut bench_frame = |name: &str, config: &PipelineConfig| {
        let mut pipeline = Pipeline::new(config, geometry);
        for frame in &clouds[..10] {
            for (pts, origin) in frame {
                pipeline.add_scan(pts, origin);
            }
            pipeline.end_cycle();
        }
        eprintln!(
            "{name}: {} measured cells in the last scan",
            pipeline.measurement().len()
        );
        group.bench_function(name, |b| {
            b.iter(|| {
                for (pts, origin) in &clouds[10] {
                    pipeline.add_scan(pts, origin);
                }
                pipeline.end_cycle();
            })
        });
    };
    for (name, method) in [
        ("cubic", GroundMethod::Cubic),
        ("ransac", GroundMethod::Ransac),
        ("zdiff", GroundMethod::ZDifference),
    ] {
        config.ground.method = method;
        bench_frame(name, &config);
    }
    // The fault-tolerant model (target: ≤ 4× the plain model, `cubic` above).
    config.ground.method = GroundMethod::Cubic;
    config.use_fault_tolerant = true;
    config.fault_tolerant.sigma = 0.2;
    bench_frame("cubic_fault_tolerant_sigma0.2", &config);
    // The swept free space of the sensor model (its cost against `cubic`).
    config.use_fault_tolerant = false;
    config.sensor_model.free_space = Some(Default::default());
    bench_frame("cubic_swept_free_space", &config);
    config.sensor_model.free_space = None;
    // The sensor models alone on the same labelled scans (no fusion): where the
    // fault-tolerant frame's time goes.
    let cubic = CubicFilter::default();
    let mut label_sets = Vec::new();
    for (pts, _) in &clouds[10] {
        let mut l: Vec<Label> = Vec::new();
        cubic.separate(pts, &mut l);
        label_sets.push(l);
    }
    let plain_model = sensor_model::Vlp16Model {
        params: config.sensor_model,
    };
    let ft_model = sensor_model::FaultTolerant {
        params: config.fault_tolerant,
        model: config.sensor_model,
    };
    let mut measurement = Vec::new();
    for (name, model) in [
        ("model_plain", &plain_model as &dyn SensorModel),
        ("model_fault_tolerant_sigma0.2", &ft_model),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut cells = 0;
                for ((pts, origin), labels) in clouds[10].iter().zip(&label_sets) {
                    let scan = ScanInput {
                        points: pts,
                        labels,
                        origins: origin,
                        ground_z: 0.0,
                    };
                    model.measure(&scan, &geometry, &mut measurement);
                    cells += measurement.len();
                }
                cells
            })
        });
    }
    config.use_fault_tolerant = false;
    // The log-odds grid on the same points: ground cells only (the DS model's
    // information), OctoMap's clearing along every beam, the DS model's swept free space.
    let mut labels = Vec::new();
    for (name, misses) in [
        ("log_odds_cubic", Misses::Cells),
        ("log_odds_cubic_beams", Misses::Beams),
        ("log_odds_cubic_swept", Misses::Swept(Default::default())),
    ] {
        let params = LogOddsParams {
            misses,
            ..config.log_odds
        };
        let mut log_odds = LogOddsGrid::new(geometry, params);
        group.bench_function(name, |b| {
            b.iter(|| {
                for (pts, origin) in &clouds[10] {
                    cubic.separate(pts, &mut labels);
                    log_odds.update(&ScanInput {
                        points: pts,
                        labels: &labels,
                        origins: origin,
                        ground_z: 0.0,
                    });
                }
                log_odds.end_cycle();
            })
        });
    }
    // OctoMap's model on the band's voxels: every return's beam walked in 3-D.
    let mut octomap = OctoMapGrid::new(geometry, &config.ground.band, &config.log_odds);
    for frame in &clouds[..10] {
        for (pts, origin) in frame {
            octomap.update(&ScanInput {
                points: pts,
                labels: &[],
                origins: origin,
                ground_z: 0.0,
            });
        }
    }
    group.bench_function("octomap", |b| {
        b.iter(|| {
            for (pts, origin) in &clouds[10] {
                octomap.update(&ScanInput {
                    points: pts,
                    labels: &[],
                    origins: origin,
                    ground_z: 0.0,
                });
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
