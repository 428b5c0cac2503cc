//! Criterion benchmarks of the cyclic grid tasks on the thesis's largest map: a locally
//! fixed 1 km × 200 m grid at 0.1 m (20 M cells), of which a 600 m × 60 m corridor — about
//! what a drive observes — holds evidence.
//!
//! - `cyclic/decay_lazy`: the decay step as dsgrid does it (O(1), applied on the next read);
//! - `cyclic/decay_dense`: the per-cycle pass over every stored cell it replaces (the
//!   thesis's method, ~1 s per cycle at this size in Fig. 4.14);
//! - `cyclic/export`: the "get grid" pass to a 20 M-cell nav_msgs/OccupancyGrid.
//!
//! Targets: decay ≤ 5 ms amortised, export ≤ 40 ms, on 2 cores.
//! Run: `cargo bench -p dsgrid-fusion --bench grid`.

use criterion::{criterion_group, criterion_main, Criterion};
use dsgrid_fusion::{CellMass, EvidentialGrid, GridGeometry, Mass};

fn corridor_grid() -> EvidentialGrid {
    let g = GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.1,
        width: 10_000,
        height: 2_000,
    };
    let mut grid = EvidentialGrid::new(g, 0.98);
    // 600 m × 60 m corridor through the middle, in strips as a drive would add them.
    for x0 in (0..6_000).step_by(100) {
        let z: Vec<CellMass> = (700..1_300)
            .flat_map(|iy| (x0..x0 + 100).map(move |ix| (iy, ix)))
            .map(|(iy, ix)| CellMass {
                index: (iy * 10_000 + ix) as u32,
                mass: if (ix + iy) % 9 == 0 {
                    Mass::occupied(0.6)
                } else {
                    Mass::free(0.3)
                },
            })
            .collect();
        grid.fuse(&z);
        grid.decay();
    }
    grid
}

fn cyclic(c: &mut Criterion) {
    let mut grid = corridor_grid();
    eprintln!(
        "corridor map: {} observed cells, {} tiles, {:.1} MB, {:.1} bytes per observed cell",
        grid.observed_cells(),
        grid.allocated_tiles(),
        grid.memory_bytes() as f64 / 1e6,
        grid.memory_bytes() as f64 / grid.observed_cells() as f64
    );
    let mut group = c.benchmark_group("cyclic");
    group.bench_function("decay_lazy", |b| b.iter(|| grid.decay()));
    group.sample_size(10);
    group.bench_function("decay_dense", |b| b.iter(|| grid.decay_dense()));
    group.bench_function("export", |b| b.iter(|| grid.to_occupancy_grid()));
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(std::time::Duration::from_secs(5));
    targets = cyclic
}
criterion_main!(benches);
