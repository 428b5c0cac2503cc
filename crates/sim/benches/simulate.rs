//! Criterion benchmarks of the simulator.
//!
//! `frame/urban_static` — one two-sensor frame (2 × 1809 × 16 rays) of the bundled street
//! scene at full VLP-16 resolution, at three points of the drive, as bundled: ground relief,
//! crown and curbs, materials, skew. Target: ≤ 5 ms per frame on a 2-core
//! machine. `frame/urban_static_ideal` is the same scene idealised as before the ground relief was modelled — flat
//! ground, no curbs, constant intensity, the world frozen at the frame time — the baseline
//! measured in the same run. `frame/open_ground` is the rig on empty flat ground, the floor
//! set by the per-ray work that does not depend on the scene. `frame/urban_static_hdl32e` and
//! `frame/urban_static_vlp32c` are the bundled scene with both sensors swapped for an HDL-32E
//! (2171 × 32 rays each, 2.4× the VLP-16's) or a VLP-32C (1809 × 32, 2×): their times against
//! `frame/urban_static` in the same run are the cost of the denser sensors.
//! `frame/urban_static_errors_off` is the bundled scene with the sensors' error model off
//! (`errors: None`): `frame/urban_static` against it in the same run is the error model's
//! cost (target ≤ 1.3×).
//! Run: `cargo bench -p dsgrid-sim --bench simulate`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dsgrid_sim::{Scenario, Simulator};

fn bundled(name: &str) -> Scenario {
    let path = format!("{}/../../scenarios/{name}.ron", env!("CARGO_MANIFEST_DIR"));
    Scenario::load(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"))
}

fn frames(c: &mut Criterion) {
    let mut group = c.benchmark_group("frame");
    let mut ideal = bundled("urban_static");
    ideal.world.ground = Default::default();
    for s in &mut ideal.sensors {
        s.skew = false;
        s.intensity = dsgrid_sim::scenario::Intensity::Constant(100.0);
        s.errors = None;
    }
    let mut errors_off = bundled("urban_static");
    for s in &mut errors_off.sensors {
        s.errors = None;
    }
    let with = |model| {
        let mut s = bundled("urban_static");
        for sensor in &mut s.sensors {
            sensor.model = model;
        }
        s
    };
    use dsgrid_sim::lidar::Model;
    for (name, scenario) in [
        ("urban_static", bundled("urban_static")),
        ("urban_static_errors_off", errors_off),
        ("urban_static_hdl32e", with(Model::Hdl32e)),
        ("urban_static_vlp32c", with(Model::Vlp32c)),
        ("urban_static_ideal", ideal),
        ("open_ground", bundled("roll_turn")),
    ] {
        let sim = Simulator::new(&scenario);
        let rays = sim.rays_per_frame() as u64;
        group.throughput(Throughput::Elements(rays));
        let picks = [0, sim.frame_count() / 2, sim.frame_count() - 1];
        group.bench_function(name, |b| {
            let mut k = 0;
            b.iter(|| {
                k += 1;
                sim.frame(picks[k % picks.len()])
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(4));
    targets = frames
}
criterion_main!(benches);
