//! Evidential grid: lazy decay equals dense decay, tiles, export round trips.

use std::collections::HashMap;

use dsgrid_fusion::evidential::EvidentialGrid;
use dsgrid_fusion::map_server::{read_map_server, state_of_value};
use dsgrid_fusion::CellMass;
use dsgrid_fusion::{CellState, GridGeometry, Mass};
use proptest::prelude::*;

fn geometry() -> GridGeometry {
    GridGeometry {
        origin_x: -10.0,
        origin_y: -5.0,
        resolution: 0.1,
        width: 300,
        height: 150,
    }
}

fn mass() -> impl Strategy<Value = Mass> {
    (0.0f64..=1.0, 0.0f64..=1.0, 0u8..4).prop_map(|(a, b, kind)| match kind {
        0 => Mass::occupied(a),
        1 => Mass::free(a),
        _ => Mass::new(a * 0.6, b * 0.4),
    })
}

/// Cycles of measurements on cells drawn from a small set (so cells are revisited).
fn cycles() -> impl Strategy<Value = Vec<Vec<(u32, Mass)>>> {
    let cell = prop_oneof![0u32..40, 40_000u32..40_040, Just(44_999u32)];
    prop::collection::vec(prop::collection::vec((cell, mass()), 0..12), 1..40)
}

fn as_measurement(cycle: &[(u32, Mass)]) -> Vec<CellMass> {
    let mut sorted: Vec<(u32, Mass)> = cycle.to_vec();
    sorted.sort_by_key(|c| c.0);
    sorted.dedup_by_key(|c| c.0);
    sorted
        .into_iter()
        .map(|(index, mass)| CellMass { index, mass })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed), ..ProptestConfig::default() })]

    /// Lazy decay gives the same masses as a dense per-cycle decay (the grid's own dense
    /// pass and an independent f64 reference model), within 1e-6, over random sequences.
    #[test]
    fn lazy_decay_equals_dense_decay(cycles in cycles(), read_every in 1usize..5) {
        let beta = 0.98;
        let mut lazy = EvidentialGrid::new(geometry(), beta);
        let mut dense = EvidentialGrid::new(geometry(), beta);
        let mut reference: HashMap<u32, Mass> = HashMap::new();
        for (k, cycle) in cycles.iter().enumerate() {
            let z = as_measurement(cycle);
            lazy.fuse(&z);
            dense.fuse(&z);
            for c in &z {
                let prior = reference.get(&c.index).copied().unwrap_or(Mass::VACUOUS);
                reference.insert(c.index, prior.dempster(&c.mass).mass);
            }
            lazy.decay();
            dense.decay_dense();
            for m in reference.values_mut() {
                *m = m.decayed(beta, 1);
            }
            if k % read_every == 0 {
                for (&cell, m) in &reference {
                    for grid in [&lazy, &dense] {
                        let g = grid.mass_at(cell as usize);
                        prop_assert!((g.occupied - m.occupied).abs() < 1e-6 && (g.free - m.free).abs() < 1e-6,
                            "cell {cell} cycle {k}: {g:?} vs {m:?}");
                        prop_assert!((g.occupied + g.free + g.unknown - 1.0).abs() < 1e-6);
                    }
                }
            }
        }
        prop_assert_eq!(lazy.mass_at(20_000), Mass::VACUOUS);
    }
}

#[test]
fn tiles_are_allocated_on_first_touch_only() {
    // 1 km × 200 m at 0.1 m: 20 M cells.
    let g = GridGeometry {
        origin_x: 0.0,
        origin_y: 0.0,
        resolution: 0.1,
        width: 10_000,
        height: 2_000,
    };
    let mut grid = EvidentialGrid::new(g, 0.98);
    assert_eq!(grid.allocated_tiles(), 0);
    assert!(grid.memory_bytes() < 200_000, "{}", grid.memory_bytes());
    // 100 cells 64 apart along the first row: one per 64 × 64 tile.
    let z: Vec<CellMass> = (0..100u32)
        .map(|i| CellMass {
            index: i * 64,
            mass: Mass::occupied(0.5),
        })
        .collect();
    let stats = grid.fuse(&z);
    assert_eq!(stats.cells, 100);
    assert_eq!(grid.observed_cells(), 100);
    assert_eq!(grid.allocated_tiles(), 100);
    let tile_bytes = 64 * 64 * 12;
    assert!(
        grid.memory_bytes() >= 100 * tile_bytes && grid.memory_bytes() < 100 * tile_bytes + 200_000
    );
    // m(O) = 0.5 = m(Ω): a tie, UNK.
    assert_eq!(grid.state_at(z[7].index as usize), CellState::Unknown);
    assert_eq!(grid.mass_at(z[7].index as usize).occupied, 0.5);
}

#[test]
fn total_conflict_is_counted_not_nan() {
    let mut grid = EvidentialGrid::new(geometry(), 1.0);
    grid.fuse(&[CellMass {
        index: 5,
        mass: Mass::occupied(1.0),
    }]);
    let stats = grid.fuse(&[CellMass {
        index: 5,
        mass: Mass::free(1.0),
    }]);
    assert_eq!(stats.total_conflicts, 1);
    assert_eq!(grid.mass_at(5), Mass::free(1.0));
}

#[test]
fn occupancy_grid_and_map_server_export_round_trip() {
    let g = geometry();
    let mut grid = EvidentialGrid::new(g, 0.98);
    let mut z = Vec::new();
    for i in 0..g.len() as u32 {
        let mass = match i % 7 {
            0 => Mass::occupied(0.9),
            1 => Mass::free(0.8),
            2 => Mass::new(0.45, 0.451), // EMP, a close call: 100 m(O)/(m(O)+m(F)) ≈ 49.9
            3 => Mass::new(0.2, 0.1),    // UNK
            4 => Mass::new(0.451, 0.45), // OCC, a close call: ≈ 50.06 rounds to 50
            _ => continue,
        };
        z.push(CellMass { index: i, mass });
    }
    grid.fuse(&z);
    grid.decay();
    let og = grid.to_occupancy_grid();
    assert_eq!(og.len(), g.len());
    for (i, &v) in og.iter().enumerate() {
        let state = grid.state_at(i);
        assert_eq!(state_of_value(v), state, "cell {i}: value {v}");
    }
    assert_eq!(og[0], 100);
    assert_eq!(og[1], 0);
    // The planner's obstacle map is the OCC cells, the close calls included.
    let obstacles = grid.obstacle_map();
    for (i, &o) in obstacles.iter().enumerate() {
        assert_eq!(o, grid.state_at(i) == CellState::Occupied, "cell {i}");
    }
    assert!(obstacles[4] && !obstacles[2] && obstacles.len() == g.len());
    assert_eq!((og[2], og[4]), (50, 51));
    assert_eq!(og[5], -1);
    let dir = std::env::temp_dir().join(format!("dsgrid-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stem = dir.join("map");
    grid.write_map_server(&stem).unwrap();
    let (g2, states) = read_map_server(&stem).unwrap();
    assert_eq!(g2, g);
    let expected: Vec<CellState> = (0..g.len()).map(|i| grid.state_at(i)).collect();
    assert_eq!(states, expected);
    let yaml = std::fs::read_to_string(stem.with_extension("yaml")).unwrap();
    assert!(
        yaml.contains("image: map.pgm") && yaml.contains("origin: [-10, -5, 0.0]"),
        "{yaml}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn merge_by_cell_copies_single_cells_and_combines_shared_ones() {
    use dsgrid_fusion::cell_mass::merge_by_cell;
    let cm = |index, occupied| CellMass {
        index,
        mass: Mass::new(occupied, 0.1),
    };
    let a = [cm(1, 0.2), cm(4, 0.3), cm(9, 0.4)];
    let b = [cm(0, 0.5), cm(4, 0.6), cm(7, 0.7), cm(12, 0.8)];
    let mut out = vec![cm(99, 0.0)]; // cleared first
    merge_by_cell(
        &a,
        &b,
        |x, y| Mass::new(x.occupied + y.occupied, 0.0),
        &mut out,
    );
    let got: Vec<(u32, f64)> = out.iter().map(|c| (c.index, c.mass.occupied)).collect();
    assert_eq!(
        got,
        vec![
            (0, 0.5),
            (1, 0.2),
            (4, 0.3 + 0.6),
            (7, 0.7),
            (9, 0.4),
            (12, 0.8)
        ]
    );
}

proptest! {
    #![proptest_config(ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed), ..ProptestConfig::default() })]
    /// `fuse` caches the row of the previous cell: any order of the same cells (across
    /// rows, tiles and the grid's last cell) gives the masses of a cell-by-cell reference.
    #[test]
    fn fuse_in_any_order_matches_cell_by_cell(
        cells in prop::collection::vec(
            (prop_oneof![0u32..700, 44_000u32..45_000, Just(44_999u32), Just(45_000u32)], mass()),
            1..60,
        ),
    ) {
        let g = geometry();
        let mut cells = cells;
        cells.sort_by_key(|c| c.0);
        cells.dedup_by_key(|c| c.0);
        let mut shuffled: Vec<CellMass> =
            cells.iter().map(|&(index, mass)| CellMass { index, mass }).collect();
        // A fixed permutation that jumps between rows and back.
        shuffled.reverse();
        let half = shuffled.len() / 2;
        shuffled[..half].rotate_left(half / 3);
        let mut grid = EvidentialGrid::new(g, 0.98);
        let stats = grid.fuse(&shuffled);
        let inside = cells.iter().filter(|c| (c.0 as usize) < g.len()).count();
        prop_assert_eq!(stats.cells, inside);
        for &(index, mass) in &cells {
            let i = index as usize;
            if i >= g.len() {
                continue;
            }
            let mut one = EvidentialGrid::new(g, 0.98);
            one.fuse(&[CellMass { index, mass }]);
            prop_assert_eq!(grid.mass_at(i), one.mass_at(i));
        }
    }
}

/// The nav_msgs values of a few masses, and the value ↔ state boundaries as the readers
/// take them; the exported value reads back as the cell's state at every boundary.
#[test]
fn occupancy_values_and_their_states() {
    use dsgrid_fusion::map_server::occupancy_value;
    let m = |o: f64, f: f64| Mass {
        occupied: o,
        free: f,
        unknown: 1.0 - o - f,
    };
    assert_eq!(occupancy_value(&m(0.3, 0.5)), 38);
    assert_eq!(occupancy_value(&m(0.6, 0.2)), 75);
    assert_eq!(occupancy_value(&m(0.0, 0.9)), 0);
    assert_eq!(occupancy_value(&Mass::VACUOUS), -1);
    assert_eq!(state_of_value(-1), CellState::Unknown);
    assert_eq!(state_of_value(0), CellState::Empty);
    assert_eq!(state_of_value(50), CellState::Empty);
    assert_eq!(state_of_value(51), CellState::Occupied);
    assert_eq!(state_of_value(100), CellState::Occupied);
    // The boundaries: m(O) ≈ m(F) on both sides, m(F) ≈ m(Ω), m(O) ≈ m(Ω), ties.
    let cases = [
        (m(0.4, 0.399), CellState::Occupied, 51),
        (m(0.399, 0.4), CellState::Empty, 50),
        (m(0.4, 0.4), CellState::Unknown, -1),
        (m(0.34, 0.331), CellState::Occupied, 51),
        (m(0.0, 0.5 + 1e-9), CellState::Empty, 0),
        (m(0.0, 0.5), CellState::Unknown, -1),
        (m(0.5 + 1e-9, 0.0), CellState::Occupied, 100),
        (m(0.2, 0.4), CellState::Unknown, -1),
        (m(0.2, 0.4001), CellState::Empty, 33),
        (m(0.004, 0.996), CellState::Empty, 0),
        (m(0.996, 0.004), CellState::Occupied, 100),
        (m(0.505, 0.495), CellState::Occupied, 51),
        (m(0.495, 0.505), CellState::Empty, 50),
    ];
    for (mass, state, value) in cases {
        assert_eq!(mass.state(), state, "{mass:?}");
        assert_eq!(occupancy_value(&mass), value, "{mass:?}");
        assert_eq!(state_of_value(occupancy_value(&mass)), state, "{mass:?}");
    }
}

proptest::proptest! {
    /// Any mass: its exported value reads back as its state.
    #[test]
    fn exported_value_reads_back_as_the_state(o in 0.0f64..1.0, f in 0.0f64..1.0, near in 0usize..3) {
        use dsgrid_fusion::map_server::occupancy_value;
        // Half the cases near a boundary: m(F) within 1e-3 of m(O) or of m(Ω).
        let f = match near {
            0 => f * (1.0 - o),
            1 => (o + (f - 0.5) * 2e-3).clamp(0.0, 1.0 - o),
            _ => ((1.0 - o) / 2.0 + (f - 0.5) * 2e-3).clamp(0.0, 1.0 - o),
        };
        let mass = Mass::new(o, f);
        proptest::prop_assert_eq!(state_of_value(occupancy_value(&mass)), mass.state());
    }
}

/// Malformed or edge-case map_server pairs: clear errors, never a panic; pixels exactly at
/// a threshold are unknown (p > occupied_thresh is OCC, p < free_thresh is EMP).
#[test]
fn map_server_reader_edges() {
    let dir = std::env::temp_dir().join(format!("dsgrid-map-edges-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stem = dir.join("m");
    let write = |yaml: &str, pgm: &[u8]| {
        std::fs::write(stem.with_extension("yaml"), yaml).unwrap();
        std::fs::write(stem.with_extension("pgm"), pgm).unwrap();
    };
    let yaml = |occ: &str, free: &str| {
        format!("image: m.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: {occ}\nfree_thresh: {free}\n")
    };
    // p = (255 − px)/255: px 204 → p = 0.2 exactly at both thresholds; px 0 → 1; px 255 → 0.
    let mut pgm = b"P5\n3 1\n255\n".to_vec();
    pgm.extend([204u8, 0, 255]);
    write(&yaml("0.2", "0.2"), &pgm);
    let (g, states) = read_map_server(&stem).unwrap();
    assert_eq!((g.width, g.height), (3, 1));
    assert_eq!(
        states,
        vec![CellState::Unknown, CellState::Occupied, CellState::Empty]
    );
    let err = |yaml: &str, pgm: &[u8]| {
        write(yaml, pgm);
        read_map_server(&stem).unwrap_err().to_string()
    };
    let ok = yaml("0.65", "0.196");
    assert!(err(&ok, b"P5\n4").contains("PGM header ends early"));
    assert!(err(&ok, b"P5 4 ").contains("PGM header ends early"));
    assert!(err(&ok, b"P2\n3 1\n255\n000").contains("expected a binary 8-bit PGM"));
    assert!(err(&ok, b"P5\n3 1\n65535\n000000").contains("expected a binary 8-bit PGM"));
    assert!(err(&ok, b"P5\n3 1\n255\n00").contains("fewer than 3 × 1 pixels"));
    let huge = b"P5\n18446744073709551615 18446744073709551615\n255\n0";
    assert!(err(&ok, huge).contains("fewer than"));
    let e = err(&ok.replace("resolution: 0.1", "resolution: -1"), &pgm);
    assert!(e.contains("expected a cell size > 0 m, found -1"), "{e}");
    let e = err(&ok.replace("resolution: 0.1", "resolution: 0"), &pgm);
    assert!(e.contains("expected a cell size > 0 m, found 0"), "{e}");
    let e = err(&yaml("1.5", "0.2"), &pgm);
    assert!(e.contains("thresholds"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `FuseStats`: cells, total conflicts and the sum of K over one fusion, on hand-computed
/// pairs; `cycles()` counts decays.
#[test]
fn fuse_statistics_and_cycle_count() {
    let mut grid = EvidentialGrid::new(geometry(), 0.98);
    assert_eq!((grid.cycles(), grid.beta()), (0, 0.98));
    grid.fuse(&[
        CellMass {
            index: 1,
            mass: Mass::new(0.6, 0.1),
        },
        CellMass {
            index: 2,
            mass: Mass::occupied(1.0),
        },
    ]);
    let stats = grid.fuse(&[
        CellMass {
            index: 1,
            mass: Mass::new(0.2, 0.5),
        }, // K = 0.32 (the worked example)
        CellMass {
            index: 2,
            mass: Mass::free(1.0),
        }, // K = 1, total conflict
        CellMass {
            index: 3,
            mass: Mass::free(0.5),
        }, // K = 0 on a vacuous prior
    ]);
    assert_eq!(stats.cells, 3);
    assert_eq!(stats.total_conflicts, 1);
    assert!(
        (stats.conflict_sum - 1.32).abs() < 1e-6,
        "{}",
        stats.conflict_sum
    );
    for k in 1..=3 {
        grid.decay();
        assert_eq!(grid.cycles(), k);
    }
    // Lazy decay is O(1): the stored masses are untouched until read; a read applies β³.
    let m = grid.mass_at(3);
    assert!((m.free - 0.5 * 0.98f64.powi(3)).abs() < 1e-6, "{m:?}");
    // (ix, iy) addresses the row-major index iy·width + ix.
    let w = geometry().width;
    let index = 3 * w + 5;
    grid.fuse(&[CellMass {
        index: index as u32,
        mass: Mass::occupied(0.7),
    }]);
    assert_eq!(grid.mass(5, 3), grid.mass_at(index));
    assert_eq!(grid.state_at(index), CellState::Occupied);
    assert_eq!(grid.mass(3, 5), Mass::VACUOUS);
}

/// Past the 4,096 tabulated powers of β the decay falls back to β^n computed: a cell
/// last written 5,000 cycles ago reads β^5000 of its mass (and exactly at the table's end
/// β^4096), never out of bounds.
#[test]
fn decay_beyond_the_power_table() {
    let beta = 0.9995;
    for n in [4095u32, 4096, 4097, 5000] {
        let mut grid = EvidentialGrid::new(geometry(), beta);
        grid.fuse(&[CellMass {
            index: 7,
            mass: Mass::new(0.6, 0.3),
        }]);
        for _ in 0..n {
            grid.decay();
        }
        let m = grid.mass_at(7);
        let k = beta.powi(n as i32);
        assert!(
            (m.occupied - 0.6 * k).abs() < 1e-6 && (m.free - 0.3 * k).abs() < 1e-6,
            "n = {n}: {m:?}"
        );
        // Fusing after the long gap starts from the decayed prior.
        let stats = grid.fuse(&[CellMass {
            index: 7,
            mass: Mass::occupied(0.5),
        }]);
        assert_eq!(stats.cells, 1);
        let expected = Mass::new(0.6 * k, 0.3 * k)
            .dempster(&Mass::occupied(0.5))
            .mass;
        let got = grid.mass_at(7);
        assert!(
            (got.occupied - expected.occupied).abs() < 1e-6,
            "n = {n}: {got:?} vs {expected:?}"
        );
    }
}

/// `for_each_observed` visits exactly the cells ever written, with their current masses,
/// across tiles and in the partial tiles at the grid's right and top edges (300 × 150
/// cells: 64-cell tiles end at 320 and 192).
#[test]
fn for_each_observed_visits_the_written_cells() {
    let g = geometry();
    let mut grid = EvidentialGrid::new(g, 0.9);
    let cells = [
        (0usize, 0usize),
        (63, 0),
        (64, 1),
        (299, 0),
        (5, 149),
        (299, 149),
        (130, 70),
    ];
    let z: Vec<CellMass> = cells
        .iter()
        .enumerate()
        .map(|(k, &(ix, iy))| CellMass {
            index: (iy * g.width + ix) as u32,
            mass: Mass::new(0.1 * (k + 1) as f64, 0.05),
        })
        .collect();
    let mut sorted = z.clone();
    sorted.sort_by_key(|c| c.index);
    grid.fuse(&sorted);
    grid.decay();
    let mut seen = Vec::new();
    grid.for_each_observed(|i, m| seen.push((i, m)));
    seen.sort_by_key(|s| s.0);
    assert_eq!(seen.len(), cells.len());
    for ((i, m), c) in seen.iter().zip(&sorted) {
        assert_eq!(*i, c.index as usize);
        assert_eq!(*m, grid.mass_at(*i));
        assert!(
            (m.occupied - 0.9 * c.mass.occupied).abs() < 1e-6,
            "{i}: {m:?}"
        );
    }
}
