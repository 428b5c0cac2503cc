//! The mapping comparison on a grid that follows the vehicle: every map and both truths on
//! the window hold, frame by frame, what the scene-wide comparison holds in the same world
//! cells — every cell the windows have shown throughout (a cell that entered later missed
//! what the scene-wide maps saw of it from outside the window).

use super::*;
use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::Scenario;

/// `tests/data/small_street.ron` (4.5 m of driving) at 0.125 m cells (binary-exact, so a
/// point falls in the same lattice cell whichever grid's origin it is measured from), the
/// pipeline as `dsgrid run` sets it up, on a 24 m × 16 m window 8 m ahead when `follow`.
fn setup(follow: bool) -> (Scenario, PipelineConfig) {
    let text = include_str!("../../../../../tests/data/small_street.ron");
    let scenario = Scenario::from_bytes(text.as_bytes(), "small_street.ron").unwrap();
    let mut config = PipelineConfig::default();
    config.ground.method = dsgrid_fusion::ground::GroundMethod::Cubic;
    config.grid = dsgrid_fusion::config::GridParams {
        resolution: 0.125,
        size_x: 24.0,
        size_y: 16.0,
        center_x: 8.0,
        center_y: 0.0,
        follow_vehicle: follow,
    };
    (scenario, config)
}

#[test]
fn a_following_comparison_equals_the_scene_wide_one_in_its_window() {
    let (scenario, config) = setup(true);
    let sim = Simulator::new(&scenario);
    let band = config.ground.band;
    let whole = scene_geometry(&sim, 0.125, margin::USER_RUN);
    let window = window_geometry(&config.grid);
    let (mut moving, mut standing) = (Maps::new(&config, window), Maps::new(&config, whole));
    let mut ideal = (
        IdealFusion::new(&scenario, &config, window),
        IdealFusion::new(&scenario, &config, whole),
    );
    let whole_static = analytic_static(&sim, &band, &whole);
    let meter = Meter::start();
    let [dx, dy] = config.grid.follow().unwrap();
    let mut moved = 0;
    // World x and y bounds of the cells every window so far has shown.
    let mut seen = [f64::MIN, f64::MIN, f64::MAX, f64::MAX];
    for k in 0..sim.frame_count() {
        let frame = sim.frame(k);
        let at = frame
            .ego_estimated
            .transform_point(&nalgebra::Point3::new(dx as f32, dy as f32, 0.0));
        let before = moving.g;
        moving.follow(f64::from(at.x), f64::from(at.y));
        ideal.0.follow(f64::from(at.x), f64::from(at.y));
        moved += usize::from(moving.g != before);
        let g = moving.g;
        let clouds = bridge::self_filtered(bridge::estimated_scans(&frame), &config.self_filter);
        let states = (
            moving.add_frame(&clouds, None, &meter),
            standing.add_frame(&clouds, None, &meter),
        );
        let truths = (
            [
                ideal.0.step(k),
                analytic(
                    &sim,
                    &analytic_static(&sim, &band, &g),
                    &band,
                    &g,
                    frame.time,
                ),
            ],
            [
                ideal.1.step(k),
                analytic(&sim, &whole_static, &band, &whole, frame.time),
            ],
        );
        // The cells every window so far has shown: the window knows their whole history (a
        // cell that entered missed what the scene-wide map saw of it from outside).
        seen = [
            seen[0].max(g.origin_x),
            seen[1].max(g.origin_y),
            seen[2].min(g.origin_x + g.width as f64 * g.resolution),
            seen[3].min(g.origin_y + g.height as f64 * g.resolution),
        ];
        let same: Vec<(usize, usize)> = (0..g.len())
            .filter_map(|i| {
                let (ix, iy) = g.cell_of_index(i);
                let (cx, cy) = g.center_of(ix, iy);
                let kept = cx > seen[0] && cy > seen[1] && cx < seen[2] && cy < seen[3];
                kept.then(|| {
                    (
                        i,
                        whole
                            .index_of(cx, cy)
                            .expect("the scene-wide grid covers it"),
                    )
                })
            })
            .collect();
        assert!(
            same.len() > g.len() / 2,
            "frame {k}: {} cells kept",
            same.len()
        );
        for (a, name) in ALGORITHMS.iter().enumerate() {
            let differ = same
                .iter()
                .filter(|&&(i, j)| states.0[a][i] != states.1[a][j])
                .count();
            assert_eq!(differ, 0, "frame {k}: {name} differs in {differ} cells");
        }
        for (t, name) in TRUTHS.iter().enumerate() {
            let differ = same
                .iter()
                .filter(|&&(i, j)| truths.0[t][i] != truths.1[t][j])
                .count();
            assert_eq!(
                differ, 0,
                "frame {k}: the {name} truth differs in {differ} cells"
            );
        }
        // Something to compare: each truth has OCC cells in the window.
        assert!(truths.0[1].contains(&CellState::Occupied), "frame {k}");
    }
    assert!(moved >= 10, "the window moved in {moved} frames");
}

/// The ablation compares on a fixed grid: asked for on a following one, an error naming
/// the field before anything runs.
#[test]
fn the_ablation_refuses_a_following_grid() {
    let (scenario, config) = setup(true);
    let setup = MappingSetup {
        geometry: config.grid.geometry(),
        scenario,
        config,
        frames: Some(1),
        render_frames: Vec::new(),
        gif_every: 0,
        poses: crate::poses::PoseChoice::Estimate,
        export_maps: false,
        ablation: true,
    };
    let dir = std::env::temp_dir().join(format!("dsgrid_ablation_follow_{}", std::process::id()));
    let out = OutDir::new(&dir, "x").unwrap();
    let refused = run(
        &setup,
        &out,
        &|_: &str, _: u64, _: u64| {},
        None,
        &Meter::start(),
    );
    let Err(err) = refused else {
        panic!("the ablation ran on a following grid");
    };
    let err = err.to_string();
    assert!(err.contains("grid.follow_vehicle"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
