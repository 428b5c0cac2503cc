//! Roll in a turn (thesis §4.2.3, Fig. 4.6): the vehicle rolls a few degrees while the pose
//! estimate stays planar. The cubic filter compares world heights with a fixed threshold,
//! so the tilted ground far from the vehicle rises above 0.15 m and becomes "obstacle";
//! the RANSAC plane fit follows the tilt. Open flat ground: every OCC cell is false.

use dsgrid_fusion::ground::GroundMethod;
use dsgrid_fusion::{CellState, Pipeline, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

use crate::metrics::ds_states;
use crate::output::{f, Claim, ExperimentReport, OutDir, Progress};
use crate::plot::{write_figure, LineChart, Series, PALETTE};
use crate::render::{self, Image, View};
use crate::verdict::{Effect, Verdict};
use crate::{bridge, EvalError};

use crate::drive::mapping::scene_geometry;

/// The two ground separators compared.
const METHODS: [(&str, GroundMethod); 2] = [
    ("cubic", GroundMethod::Cubic),
    ("ransac", GroundMethod::Ransac),
];

/// Runs both separators over the drive; `frames` limits the run.
pub fn run(
    scenario: &Scenario,
    config: &PipelineConfig,
    frames: Option<usize>,
    out: &OutDir,
    progress: Progress<'_>,
) -> Result<ExperimentReport, EvalError> {
    let sim = Simulator::new(scenario);
    let n = frames.map_or(sim.frame_count(), |k| k.min(sim.frame_count()));
    let drive = Drive::map(&sim, config, n, &mut |k| {
        progress(&scenario.name, k as u64 + 1, n as u64);
    });
    out.write("config.ron", &config.to_ron())?;
    out.write("scenario.ron", &scenario.to_ron())?;
    drive.write_table(out)?;
    drive.write_summary(out)?;
    drive.write_charts(out)?;
    drive.write_final_maps(out, &sim, n)?;
    Ok(drive.report(out))
}

/// Both separators' maps over the drive, with per frame the false obstacle cells of each
/// and the body's true roll.
struct Drive {
    pipelines: Vec<Pipeline>,
    /// Per method, (time, OCC cells) per frame.
    series: Vec<Vec<(f64, f64)>>,
    /// (time, roll in degrees) per frame.
    roll: Vec<(f64, f64)>,
}

impl Drive {
    /// Maps the first `n` frames with each separator; `step(k)` after frame k.
    fn map(
        sim: &Simulator,
        config: &PipelineConfig,
        n: usize,
        step: &mut dyn FnMut(usize),
    ) -> Self {
        let g = scene_geometry(
            sim,
            config.grid.resolution,
            crate::drive::mapping::margin::ROLL_TURN,
        );
        let mut pipelines: Vec<Pipeline> = METHODS
            .iter()
            .map(|(_, m)| {
                let mut c = *config;
                c.ground.method = *m;
                Pipeline::new(&c, g)
            })
            .collect();
        let mut series: Vec<Vec<(f64, f64)>> = vec![Vec::new(); METHODS.len()];
        let mut roll = Vec::new();
        for k in 0..n {
            let frame = sim.frame(k);
            let clouds = bridge::estimated_scans(&frame);
            for (p, line) in pipelines.iter_mut().zip(&mut series) {
                for (pts, origin) in &clouds {
                    p.add_scan(pts, origin);
                }
                p.end_cycle();
                let occ = ds_states(p.grid())
                    .iter()
                    .filter(|s| **s == CellState::Occupied)
                    .count();
                line.push((frame.time, occ as f64));
            }
            let r = f64::from(frame.ego_true.rotation.euler_angles().0).to_degrees();
            roll.push((frame.time, r));
            step(k);
        }
        Self {
            pipelines,
            series,
            roll,
        }
    }

    /// `false_obstacles.csv`: per frame the roll and each separator's OCC cells.
    fn write_table(&self, out: &OutDir) -> Result<(), EvalError> {
        let rows: Vec<Vec<String>> = self
            .roll
            .iter()
            .enumerate()
            .map(|(k, &(time, r))| {
                vec![
                    k.to_string(),
                    f(time, 3),
                    f(r, 3),
                    (self.series[0][k].1 as usize).to_string(),
                    (self.series[1][k].1 as usize).to_string(),
                ]
            })
            .collect();
        out.csv(
            "false_obstacles.csv",
            &[
                "frame",
                "time_s",
                "roll_deg",
                "cubic_false_obstacle_cells",
                "ransac_false_obstacle_cells",
            ],
            &rows,
        )
    }

    /// The final grids' cells and how many of them differ in state between the two separators.
    fn final_difference(&self) -> (usize, usize) {
        let (a, b) = (self.pipelines[0].grid(), self.pipelines[1].grid());
        let cells = a.geometry().len();
        let differ = (0..cells)
            .filter(|&i| a.state_at(i) != b.state_at(i))
            .count();
        (differ, cells)
    }

    /// `summary.csv`: per separator the numbers the captions and the claim quote — mean false
    /// obstacle cells over all, rolled and level frames ([`split_by_roll`]), at the last
    /// frame, and how many of the final grids' cells differ between the two separators.
    fn write_summary(&self, out: &OutDir) -> Result<(), EvalError> {
        let frames = self.roll.len().max(1) as f64;
        let split = split_by_roll(&self.roll, &self.series);
        let (differ, cells) = self.final_difference();
        let rows: Vec<Vec<String>> = ["cubic", "ransac"]
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let mean = self.series[i].iter().map(|p| p.1).sum::<f64>() / frames;
                vec![
                    name.to_string(),
                    f(mean, 1),
                    f(split[i][0], 1),
                    f(split[i][1], 1),
                    f(self.series[i].last().map_or(0.0, |p| p.1), 0),
                    differ.to_string(),
                    cells.to_string(),
                    f(100.0 * differ as f64 / cells.max(1) as f64, 2),
                ]
            })
            .collect();
        out.csv(
            "summary.csv",
            &[
                "separator",
                "mean_false_obstacle_cells",
                "rolled_mean_false_obstacle_cells",
                "level_mean_false_obstacle_cells",
                "final_false_obstacle_cells",
                "final_cells_differing",
                "grid_cells",
                "final_differing_pct",
            ],
            &rows,
        )
    }

    /// The false obstacle cells over time and the roll over time.
    fn write_charts(&self, out: &OutDir) -> Result<(), EvalError> {
        let chart = LineChart {
            title: "False obstacle cells while the vehicle rolls in a turn".into(),
            x_label: "time (s)".into(),
            y_label: "OCC cells on open ground".into(),
            series: METHODS
                .iter()
                .enumerate()
                .map(|(i, (name, _))| Series {
                    label: format!("{name} ground separation"),
                    points: self.series[i].clone(),
                    color: PALETTE[i],
                    dashed: false,
                })
                .collect(),
            ..Default::default()
        };
        write_figure(&out.stem("false_obstacles"), (900, 560), &chart)?;
        let roll_chart = LineChart {
            title: "Vehicle roll (not in the planar pose estimate)".into(),
            x_label: "time (s)".into(),
            y_label: "roll (°)".into(),
            series: vec![Series {
                label: "true roll".into(),
                points: self.roll.clone(),
                color: PALETTE[3],
                dashed: false,
            }],
            ..Default::default()
        };
        write_figure(&out.stem("roll"), (900, 360), &roll_chart)?;
        Ok(())
    }

    /// The final maps side by side, 60 m around the vehicle's last position.
    fn write_final_maps(&self, out: &OutDir, sim: &Simulator, n: usize) -> Result<(), EvalError> {
        let last = sim.frame(n - 1).ego_true.translation.vector;
        let view = View {
            center_x: f64::from(last.x),
            center_y: f64::from(last.y),
            size_m: 60.0,
            scale: 1,
        };
        let imgs: Vec<Image> = self
            .pipelines
            .iter()
            .map(|p| render::render(p.grid(), &[], &view))
            .collect();
        let maps: Vec<(&str, &Image)> = METHODS
            .iter()
            .zip(&imgs)
            .map(|((name, _), img)| (*name, img))
            .collect();
        let resolution = self.pipelines[0].grid().geometry().resolution;
        crate::map_figure::write_maps(&out.path("final_maps.png"), &maps, (&view, resolution), &[])
    }

    /// The report entry: captions from the rolled/level split, the headline and the claim.
    fn report(&self, out: &OutDir) -> ExperimentReport {
        let frames = self.roll.len().max(1) as f64;
        let mean = |i: usize| self.series[i].iter().map(|p| p.1).sum::<f64>() / frames;
        let max_roll = self.roll.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        let split = split_by_roll(&self.roll, &self.series);
        let [[cubic_rolled, cubic_level], [ransac_rolled, ransac_level]] = split;
        let last = |i: usize| self.series[i].last().map_or(0.0, |p| p.1);
        let (differ, cells) = self.final_difference();
        let final_caption = format!(
            "Final DS maps around the vehicle, cubic filter (left) and RANSAC (right). At the last frame the cubic filter has {:.0} false obstacle cells, RANSAC {:.0}; the two grids' cell states differ in {differ} of {cells} cells ({:.2} %){}.",
            last(0),
            last(1),
            100.0 * differ as f64 / cells.max(1) as f64,
            if last(0) == 0.0 && last(1) == 0.0 {
                ": the false obstacles of the rolled frames (the first figure) are gone from both final maps"
            } else {
                ""
            }
        );
        ExperimentReport {
            id: out.id.clone(),
            title: "Ground separation under roll".into(),
            figures: vec![
                out.figure("false_obstacles", "Fig. 4.6", &format!("False obstacle cells over time: in frames with the body rolled by ≥ {ROLLED_DEG}° the cubic filter reads {cubic_rolled:.1} cells of open ground as obstacles on average ({cubic_level:.1} in level frames: rolled < {ROLLED_DEG}° and more than {SETTLE_S} s after a rolled frame, while the map still holds what the roll put there); RANSAC {ransac_rolled:.1} and {ransac_level:.1}.")),
                out.figure("roll", "Fig. 4.6", "The true roll of the body (the planar pose estimate reports zero)."),
                crate::output::FigureEntry {
                    png: format!("{}/final_maps.png", out.id),
                    thesis: "Fig. 4.6".into(),
                    caption: final_caption,
                },
            ],
            headline: vec![
                ("largest roll, °".into(), f(max_roll, 2)),
                ("cubic: mean false obstacle cells".into(), f(mean(0), 1)),
                ("RANSAC: mean false obstacle cells".into(), f(mean(1), 1)),
            ],
            notes: vec![],
            claims: claims(&split),
            skipped: None,
        }
    }
}

/// Joins images left to right with a 4 px white gap.
pub fn side_by_side(imgs: &[Image]) -> Image {
    let gap = 4;
    let h = imgs.iter().map(|i| i.height).max().unwrap_or(1);
    let w = imgs.iter().map(|i| i.width).sum::<u32>() + gap * imgs.len().saturating_sub(1) as u32;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    let mut x0 = 0;
    for img in imgs {
        for y in 0..img.height {
            let src = &img.rgb[(y * img.width * 3) as usize..((y + 1) * img.width * 3) as usize];
            let start = ((y * w + x0) * 3) as usize;
            rgb[start..start + src.len()].copy_from_slice(src);
        }
        x0 += img.width + gap;
    }
    Image {
        width: w,
        height: h,
        rgb,
    }
}

/// Roll (°) from which a frame counts as rolled.
pub const ROLLED_DEG: f64 = 1.0;

/// How long after a rolled frame a level frame still counts as neither: the map keeps the
/// rolled frames' false obstacles for a while (s).
pub const SETTLE_S: f64 = 1.0;

/// Whether each frame is rolled (`Some(true)`), level (`Some(false)`: rolled < [`ROLLED_DEG`]
/// and no rolled frame in the [`SETTLE_S`] before it) or settling (`None`); `roll`: (time,
/// roll in °) per frame.
pub fn roll_classes(roll: &[(f64, f64)]) -> Vec<Option<bool>> {
    let mut last_rolled = f64::NEG_INFINITY;
    roll.iter()
        .map(|&(t, r)| {
            if r.abs() >= ROLLED_DEG {
                last_rolled = t;
                Some(true)
            } else if t - last_rolled > SETTLE_S + 1e-9 {
                Some(false)
            } else {
                None
            }
        })
        .collect()
}

/// Mean false obstacle cells per method in rolled and level frames ([`roll_classes`]; the
/// settling frames after a roll in neither):
/// `[[cubic rolled, cubic level], [ransac rolled, ransac level]]`.
pub fn split_by_roll(roll: &[(f64, f64)], series: &[Vec<(f64, f64)>]) -> [[f64; 2]; 2] {
    let mut out = [[0.0; 2]; 2];
    let classes = roll_classes(roll);
    for (m, s) in series.iter().take(2).enumerate() {
        for (k, rolled) in [true, false].into_iter().enumerate() {
            let v: Vec<f64> = s
                .iter()
                .zip(&classes)
                .filter(|(_, c)| **c == Some(rolled))
                .map(|(p, _)| p.1)
                .collect();
            out[m][k] = if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            };
        }
    }
    out
}

/// The share by which the cubic filter's level frames must have fewer false cells than its
/// rolled ones for roll to count as the cause.
pub const ROLL_MARGIN: f64 = 1.0 / 3.0;

/// Thesis Fig. 4.6: roll makes the cubic filter read ground as obstacles; a fitted plane
/// (RANSAC) does not. Two parts: the cubic filter's level frames have at least a third fewer
/// false cells than its rolled frames (so roll hurts beyond the frame-to-frame spread), and
/// RANSAC's rolled frames fewer than a tenth of the cubic filter's (an order of magnitude).
pub fn claims(split: &[[f64; 2]; 2]) -> Vec<Claim> {
    const PART: &str = "cubic: level frames fewer false cells than rolled, share";
    let [[cr, cl], [rr, _]] = *split;
    let roll_hurts = Effect::lower(cl, cr, ROLL_MARGIN);
    let ransac_fixes = Verdict::of(rr < 0.1 * cr);
    let verdict = Verdict::all(&[roll_hurts.verdict(), ransac_fixes]);
    vec![Claim {
        claim: "roll makes the cubic filter see false obstacles; RANSAC removes them".into(),
        figure: "Fig. 4.6".into(),
        measured: format!(
            "false obstacle cells per rolled frame: cubic {cr:.1} (level frames {cl:.1}: {}), RANSAC {rr:.1} (needs < {:.1}); {}",
            roll_hurts.describe_share(),
            0.1 * cr,
            crate::seed_spread::describe("roll_turn", PART)
        ),
        verdict,
        effects: vec![(PART.into(), roll_hurts)],
    }]
}

inventory::submit! {
    crate::experiments::Experiment {
        id: "roll_turn",
        title: "Roll in a turn: cubic filter against RANSAC",
        thesis: "Fig. 4.6",
        runs: "scenario roll_turn (40 frames when quick)",
        order: 20,
        run: |ctx: &crate::experiments::Context<'_>| {
            run(&ctx.scenario("roll_turn")?, &ctx.config, ctx.frames(40), &ctx.out, ctx.progress)
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [[cubic rolled, cubic level], [RANSAC rolled, RANSAC level]] → the verdict.
    fn verdict(split: [[f64; 2]; 2]) -> Verdict {
        claims(&split)[0].verdict
    }

    #[test]
    fn frames_settle_for_a_second_after_a_roll() {
        let roll: Vec<(f64, f64)> = [0.0, 2.0, 0.5, 0.0, 0.0]
            .iter()
            .enumerate()
            .map(|(k, &r)| (0.5 * k as f64, r))
            .collect();
        // Rolled at 0.5 s; 1.0 and 1.5 s are within a second of it; 2.0 s is not.
        assert_eq!(
            roll_classes(&roll),
            [Some(false), Some(true), None, None, Some(false)]
        );
    }

    #[test]
    fn roll_must_hurt_beyond_its_margin_and_ransac_remove_an_order_of_magnitude() {
        assert_eq!(verdict([[1000.0, 100.0], [50.0, 40.0]]), Verdict::Holds);
        // Level frames only 20 % lower than rolled: roll is not shown to be the cause.
        assert_eq!(verdict([[1000.0, 800.0], [50.0, 40.0]]), Verdict::Partly);
        // Level frames worse than rolled, RANSAC no better than a tenth: does not hold.
        assert_eq!(
            verdict([[1000.0, 1500.0], [200.0, 40.0]]),
            Verdict::DoesNotHold
        );
        // Roll hurts but RANSAC keeps a fifth of the false cells.
        assert_eq!(verdict([[1000.0, 100.0], [200.0, 40.0]]), Verdict::Partly);
    }
}
