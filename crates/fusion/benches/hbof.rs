//! Criterion benchmarks of one HBOF cycle:
//!
//! - (a) N = 2·10⁵ particles on a 60 m × 60 m grid at 0.1 m (360,000 cells);
//! - (b) N = 2·10⁶ particles on a 120 m × 120 m grid at 0.1 m (1.44 M cells), the
//!   configuration for which Nuss et al. (2018) report 50 ms per cycle on a GPU;
//!
//! each with cross-punishment off, on (K = 4 sample times per sign, the default) and on with
//! K = 1 (the cheapest space-time hash: two sample times), and `floor_one_keys_pass`, one
//! streaming pass that reads every particle's position and velocity and writes a bucket key
//! (the memory-bandwidth floor of one sample time), `dogm`, the DS-DOGM at the same
//! budget (N persistent particles and N/10 births), `dogm_over_hbof`, the two cycles run in
//! turn so that each pair sees one load of a shared machine (the ratios' median and
//! quartiles printed), and `dogm_follow_one_cell`, its moving grid's shift by one cell on
//! each axis (`hbof_follow_one_cell` the HBOF's, after the
//! cross-punishment-off case). The scene: 0.5 m × 0.5 m objects (one per 36 m²
//! of the central third of the grid) moving at 1–10 m/s in all directions and wrapping
//! around that region, seen with dense free space around them — the measurement every cell
//! in view receives with swept free space on. The tracker runs 20 warm-up cycles first so
//! the particles sit on the objects; then cycles run back to back on one measurement
//! buffer that is moved on in place (only the object cells change; that is timed too, and
//! is microseconds). The mean time of each phase (`Hbof::timings`) is printed after each
//! case.
//!
//! Target: (b) ≤ 50 ms per cycle with cross-punishment off, on this 2-core machine.
//! Run: `cargo bench -p dsgrid-fusion --bench hbof`.

use criterion::{criterion_group, criterion_main, Criterion};
use dsgrid_fusion::dogm::{Dogm, DogmParams, DogmTimings};
use dsgrid_fusion::hbof::{Hbof, HbofParams, StepTimings};
use dsgrid_fusion::tracker::{Tracker, TrackerInput};
use dsgrid_fusion::{CellMass, GridGeometry, Mass};

struct Scene {
    geometry: GridGeometry,
    objects: Vec<([f64; 2], [f64; 2])>,
    lo: f64,
    hi: f64,
}

impl Scene {
    fn new(size: f64) -> Scene {
        let geometry = GridGeometry::centered(0.0, 0.0, size, size, 0.1);
        let (lo, hi) = (-size / 6.0, size / 6.0);
        let count = ((hi - lo) * (hi - lo) / 36.0).round() as usize;
        let objects = (0..count)
            .map(|k| {
                let a = k as f64 * 2.399_963; // golden angle: spread positions and headings
                let r = (k as f64 + 0.5) / count as f64;
                let p = [
                    lo + (hi - lo) * r,
                    lo + (hi - lo) * ((k as f64 * 0.618_034) % 1.0),
                ];
                let speed = 1.0 + 9.0 * ((k * 7 % 10) as f64 / 9.0);
                (p, [speed * a.cos(), speed * a.sin()])
            })
            .collect();
        Scene {
            geometry,
            objects,
            lo,
            hi,
        }
    }

    /// Object cells at time `t`.
    fn object_cells(&self, t: f64) -> Vec<u32> {
        let span = self.hi - self.lo;
        let mut cells = Vec::new();
        for (p, v) in &self.objects {
            let x = self.lo + (p[0] + v[0] * t - self.lo).rem_euclid(span);
            let y = self.lo + (p[1] + v[1] * t - self.lo).rem_euclid(span);
            for dy in -2..=2 {
                for dx in -2..=2 {
                    if let Some(i) = self
                        .geometry
                        .index_of(x + 0.1 * f64::from(dx), y + 0.1 * f64::from(dy))
                    {
                        cells.push(i as u32);
                    }
                }
            }
        }
        cells.sort_unstable();
        cells.dedup();
        cells
    }

    /// Measurement and prior of cycle `k`: free everywhere in view, occupied on the objects;
    /// the prior is free except where the objects were one cycle earlier.
    fn input(&self, k: usize) -> Input {
        let n = self.geometry.len();
        let mut input = Input {
            measurement: (0..n as u32)
                .map(|index| CellMass {
                    index,
                    mass: FREE_Z,
                })
                .collect(),
            prior: vec![FREE_PRIOR; n],
            k,
            now: self.object_cells(k as f64 * 0.1),
            before: self.object_cells((k as f64 - 1.0) * 0.1),
        };
        input
            .now
            .iter()
            .for_each(|&c| input.measurement[c as usize].mass = OCC_Z);
        input
            .before
            .iter()
            .for_each(|&c| input.prior[c as usize] = OCC_PRIOR);
        input
    }

    /// Moves `input` on to the next cycle, touching only the object cells.
    fn advance(&self, input: &mut Input) {
        input.k += 1;
        let next = self.object_cells(input.k as f64 * 0.1);
        input
            .before
            .iter()
            .for_each(|&c| input.prior[c as usize] = FREE_PRIOR);
        input.now.iter().for_each(|&c| {
            input.measurement[c as usize].mass = FREE_Z;
            input.prior[c as usize] = OCC_PRIOR;
        });
        next.iter()
            .for_each(|&c| input.measurement[c as usize].mass = OCC_Z);
        input.before = std::mem::replace(&mut input.now, next);
    }
}

const FREE_Z: Mass = Mass {
    occupied: 0.0,
    free: 0.5,
    unknown: 0.5,
};
const OCC_Z: Mass = Mass {
    occupied: 0.97,
    free: 0.0,
    unknown: 0.03,
};
const FREE_PRIOR: Mass = Mass {
    occupied: 0.0,
    free: 0.9,
    unknown: 0.1,
};
const OCC_PRIOR: Mass = Mass {
    occupied: 0.9,
    free: 0.0,
    unknown: 0.1,
};

/// One cycle's measurement and prior, and the object cells they were made from.
struct Input {
    measurement: Vec<CellMass>,
    prior: Vec<Mass>,
    k: usize,
    now: Vec<u32>,
    before: Vec<u32>,
}

fn bench_case(c: &mut Criterion, name: &str, size: f64, particles: usize) {
    let scene = Scene::new(size);
    let mut group = c.benchmark_group(format!("hbof_cycle/{name}"));
    group.sample_size(10);
    for (label, cross, samples) in [
        ("cross_punishment_off", false, 4),
        ("cross_punishment_on", true, 4),
        ("cross_punishment_on_k1", true, 1),
    ] {
        let params = HbofParams {
            particles,
            cross_punishment: cross,
            punish_samples: samples,
            seed: 1,
            ..Default::default()
        };
        let mut tracker: Option<(Hbof, Input)> = None;
        let mut phases = (StepTimings::default(), 0u32);
        group.bench_function(label, |b| {
            let (t, input) = tracker.get_or_insert_with(|| {
                let (t, input) = warm(Hbof::new(scene.geometry, params), &scene);
                eprintln!(
                    "{name}: {} objects, {} cells, {} particles, {} dynamic cells, cross-punishment {cross} (K = {samples})",
                    scene.objects.len(),
                    scene.geometry.len(),
                    t.particles().len(),
                    t.moving_cells().len()
                );
                (t, input)
            });
            b.iter(|| {
                scene.advance(input);
                t.step(&TrackerInput {
                    measurement: &input.measurement,
                    prior: &input.prior,
                    dt: 0.1,
                });
                let s = t.timings();
                let a = &mut phases.0;
                a.motion += s.motion;
                a.sort += s.sort;
                a.punish += s.punish;
                a.update += s.update;
                a.draw += s.draw;
                phases.1 += 1;
            })
        });
        if label == "cross_punishment_off" {
            if let Some((t, _)) = &tracker {
                floor(&mut group, t, &scene.geometry);
            }
            // The moving grid's shift on the warm HBOF: one cell in x and one in y, back
            // and forth (the static parts of the cells that enter reset, the particles of
            // those that leave unweighted).
            if let Some((t, _)) = tracker.as_mut() {
                follow_case(&mut group, "hbof_follow_one_cell", t);
            }
        }
        let (a, n) = phases;
        if n == 0 {
            continue;
        }
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3 / f64::from(n.max(1));
        eprintln!(
            "{name} {label}: mean phases over {n} cycles: motion {:.1} ms, sort {:.1}, punish {:.1}, update {:.1}, draw {:.1}",
            ms(a.motion), ms(a.sort), ms(a.punish), ms(a.update), ms(a.draw)
        );
    }
    dogm_case(&mut group, &scene, name, particles);
    interleaved_case(&mut group, &scene, name, particles);
    group.finish();
}

/// The DS-DOGM at the HBOF's budget N: ν = N persistent particles, ν_B = N/10 births.
fn dogm_params(particles: usize) -> DogmParams {
    DogmParams {
        particles,
        newborn_particles: particles / 10,
        seed: 1,
        ..Default::default()
    }
}

/// The DS-DOGM on the same scene at the same particle budget (ν = N persistent particles,
/// ν_B = N/10 births, as Nuss et al.'s 2·10⁶ + 2·10⁵), with its phases printed.
fn dogm_case(
    group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    scene: &Scene,
    name: &str,
    particles: usize,
) {
    let params = dogm_params(particles);
    let mut tracker: Option<(Dogm, Input)> = None;
    let mut phases = (DogmTimings::default(), 0u32);
    group.bench_function("dogm", |b| {
        let (t, input) = tracker.get_or_insert_with(|| {
            let (t, input) = warm(Dogm::new(scene.geometry, params), scene);
            eprintln!(
                "{name} dogm: {} particles, {} occupied cells, {} dynamic cells",
                t.particles().len(),
                t.occupied_cells().len(),
                t.moving_cells().len()
            );
            (t, input)
        });
        b.iter(|| {
            scene.advance(input);
            t.step(&TrackerInput {
                measurement: &input.measurement,
                prior: &input.prior,
                dt: 0.1,
            });
            let s = t.timings();
            let a = &mut phases.0;
            a.predict += s.predict;
            a.sort += s.sort;
            a.update += s.update;
            a.resample += s.resample;
            phases.1 += 1;
        })
    });
    // The moving grid's shift: one cell in x and one in y, back and forth, on the warm
    // tracker (the cells that enter are cleared, the occupied cells' list filtered).
    if let Some((t, _)) = tracker.as_mut() {
        follow_case(group, "dogm_follow_one_cell", t);
    }
    let (a, n) = phases;
    if n > 0 {
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3 / f64::from(n);
        eprintln!(
            "{name} dogm: mean phases over {n} cycles: predict {:.1} ms, sort {:.1}, update {:.1}, resample {:.1}",
            ms(a.predict), ms(a.sort), ms(a.update), ms(a.resample)
        );
    }
}

/// A warm tracker: 20 cycles on the scene, so the particles sit on the objects.
fn warm<T: Tracker>(mut t: T, scene: &Scene) -> (T, Input) {
    let mut input = scene.input(0);
    for _ in 0..20 {
        t.step(&TrackerInput {
            measurement: &input.measurement,
            prior: &input.prior,
            dt: 0.1,
        });
        scene.advance(&mut input);
    }
    (t, input)
}

/// One timed cycle of a warm tracker on its moved-on measurement.
fn timed_cycle(t: &mut dyn Tracker, scene: &Scene, input: &mut Input) -> std::time::Duration {
    scene.advance(input);
    let clock = std::time::Instant::now();
    t.step(&TrackerInput {
        measurement: &input.measurement,
        prior: &input.prior,
        dt: 0.1,
    });
    clock.elapsed()
}

/// `dogm_over_hbof`: the DS-DOGM's cycle against the HBOF's (cross-punishment off) at the
/// same budget, the two run in turn, one cycle each (which goes first alternates), so
/// that both see the same load of a shared machine; each pair gives a ratio. Criterion
/// times the pairs; the ratios' median and quartiles are printed. The target (≤ 1.2×) is
/// this median.
fn interleaved_case(
    group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    scene: &Scene,
    name: &str,
    particles: usize,
) {
    let hbof = HbofParams {
        particles,
        seed: 1,
        ..Default::default()
    };
    let dogm = dogm_params(particles);
    let mut trackers = None;
    let mut ratios = Vec::new();
    group.bench_function("dogm_over_hbof", |b| {
        let ((h, hi), (d, di)) = trackers.get_or_insert_with(|| {
            (
                warm(Hbof::new(scene.geometry, hbof), scene),
                warm(Dogm::new(scene.geometry, dogm), scene),
            )
        });
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            for k in 0..iters {
                let (th, td) = if (ratios.len() as u64 + k) % 2 == 0 {
                    let th = timed_cycle(h, scene, hi);
                    (th, timed_cycle(d, scene, di))
                } else {
                    let td = timed_cycle(d, scene, di);
                    (timed_cycle(h, scene, hi), td)
                };
                ratios.push(td.as_secs_f64() / th.as_secs_f64());
                total += th + td;
            }
            total
        })
    });
    if ratios.is_empty() {
        return;
    }
    ratios.sort_by(f64::total_cmp);
    let q = |f: f64| ratios[((ratios.len() - 1) as f64 * f).round() as usize];
    eprintln!(
        "{name} dogm_over_hbof: DS-DOGM / HBOF cycle over {} interleaved pairs: median {:.3}, quartiles {:.3}–{:.3}, range {:.3}–{:.3}",
        ratios.len(),
        q(0.5),
        q(0.25),
        q(0.75),
        ratios[0],
        ratios[ratios.len() - 1]
    );
}

/// Bench `name`: the warm tracker's grid shifted by one cell in x and one in y, back and
/// forth ([`Tracker::follow`]).
fn follow_case(
    group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    name: &str,
    t: &mut dyn Tracker,
) {
    let g = *t.geometry();
    let (cx, cy) = (
        g.origin_x + g.width as f64 * g.resolution / 2.0,
        g.origin_y + g.height as f64 * g.resolution / 2.0,
    );
    let mut k = 0u64;
    group.bench_function(name, |b| {
        b.iter(|| {
            k += 1;
            let d = if k % 2 == 1 { g.resolution } else { 0.0 };
            t.follow(cx + d, cy + d);
        })
    });
}

/// The cheapest pass any collision search makes over the particles: read every particle's
/// position and velocity once and write one bucket key per particle (here the key of the
/// position at τ = T_max, in parallel as the search does) — the memory-bandwidth floor of
/// one sample time, before any sorting or pair test.
fn floor(
    group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    t: &Hbof,
    g: &GridGeometry,
) {
    use rayon::prelude::*;
    let p = t.particles();
    let mut keys = vec![0u32; p.len()];
    let inv = 1.0 / (2.0 * g.resolution);
    let bw = (g.width as f64 / 2.0).ceil() as u32;
    group.bench_function("floor_one_keys_pass", |b| {
        b.iter(|| {
            keys.par_chunks_mut(1 << 16)
                .enumerate()
                .for_each(|(c, out)| {
                    let i0 = c << 16;
                    for (k, o) in out.iter_mut().enumerate() {
                        let i = i0 + k;
                        let x = (f64::from(p.x[i] + p.vx[i]) - g.origin_x) * inv;
                        let y = (f64::from(p.y[i] + p.vy[i]) - g.origin_y) * inv;
                        *o = (y as u32).wrapping_mul(bw).wrapping_add(x as u32);
                    }
                });
            std::hint::black_box(&keys);
        })
    });
}

fn cycles(c: &mut Criterion) {
    bench_case(c, "a_2e5_particles_60m", 60.0, 200_000);
    bench_case(c, "b_2e6_particles_120m", 120.0, 2_000_000);
}

criterion_group!(benches, cycles);
criterion_main!(benches);
