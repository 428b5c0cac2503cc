//! Criterion benchmark of the LiDAR odometry: registering one two-sensor
//! urban_static frame (both sensors through their mounts, deskewed, above the ground — what
//! `dsgrid run --poses odometry` does) against the local map of the 20 frames before it.
//! Target: ≤ 15 ms per frame on a 2-core machine. Each iteration registers a copy of the
//! odometry's state; `copy_only` measures that copy alone, the baseline to subtract.
//! `nearest` queries a voxel map of those 20 frames with the next frame's points, pruned
//! (`VoxelMap::nearest`) against the exhaustive search of all 27 voxels it replaced
//! (`nearest_exhaustive`, the same answers) in the same run.
//! Run: `cargo bench -p dsgrid-eval --bench odometry`.

use criterion::{criterion_group, criterion_main, Criterion};
use dsgrid_align::odometry::{Odometry, OdometryParams};
use dsgrid_align::voxel::VoxelMap;
use dsgrid_sim::Simulator;
use nalgebra::Point3;

fn frames(c: &mut Criterion) {
    let mut scenario = dsgrid_eval::scenarios::bundled("urban_static")
        .unwrap()
        .unwrap();
    scenario.duration = 3.0;
    let sim = Simulator::new(&scenario);
    let clouds: Vec<(Vec<Point3<f64>>, Vec<f64>)> = (0..sim.frame_count())
        .map(|k| dsgrid_eval::poses::base_link_cloud(&sim.frame(k), None))
        .collect();
    let mut odo = Odometry::new(OdometryParams {
        min_height: Some(dsgrid_eval::poses::ODOMETRY_MIN_HEIGHT_M),
        ..OdometryParams::default()
    });
    let period = scenario.frame_period();
    for (k, (points, times)) in clouds[..20].iter().enumerate() {
        odo.register(points, times, k as f64 * period);
    }
    let (points, times) = &clouds[20];
    let start = 20.0 * period;
    let mut group = c.benchmark_group("odometry");
    group.bench_function("register_two_sensor_frame", |b| {
        b.iter(|| odo.clone().register(points, times, start))
    });
    group.bench_function("copy_only", |b| b.iter(|| odo.clone()));
    group.finish();
    let params = OdometryParams::default();
    let mut map = VoxelMap::new(params.voxel_size, params.max_points_per_voxel);
    for (points, _) in &clouds[..20] {
        map.add(points, &nalgebra::Isometry3::identity());
    }
    let mut group = c.benchmark_group("nearest");
    group.bench_function("pruned", |b| {
        b.iter(|| points.iter().filter_map(|q| map.nearest(q)).count())
    });
    group.bench_function("exhaustive", |b| {
        b.iter(|| {
            points
                .iter()
                .filter_map(|q| map.nearest_exhaustive(q))
                .count()
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = frames
}
criterion_main!(benches);
