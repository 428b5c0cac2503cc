//! Every experiment in quick mode writes its files and they parse; the thesis's qualitative
//! claims that hold are asserted from the CSV; the analytic truth of a one-box scene.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use dsgrid_eval::experiments::{self, fault_tolerant, pose_error, Options};
use dsgrid_eval::output::{quiet, ExperimentReport, Verdict};
use dsgrid_eval::{report, truth};
use dsgrid_fusion::ground::Band;
use dsgrid_fusion::{CellState, GridGeometry, PipelineConfig};
use dsgrid_sim::{Scenario, Simulator};

/// The ids the experiment files under `dir` declare (`id: "…"` in `inventory::submit!`).
mod caption_numbers;

fn declared_ids(dir: &Path) -> Vec<&'static str> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(declared_ids(&path));
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let Some(at) = text.find("\ninventory::submit! {") else {
            continue;
        };
        let rest = &text[at..];
        let id = rest
            .split("id: \"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .unwrap_or_else(|| panic!("{}: no id", path.display()));
        out.push(&*Box::leak(id.to_string().into_boxed_str()));
    }
    out
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dsgrid-eval-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// (header, rows) of a CSV file.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    for r in &rows {
        assert_eq!(
            r.len(),
            header.len(),
            "{}: ragged row {r:?}",
            path.display()
        );
    }
    (header, rows)
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn quick_run_of_every_experiment_writes_parsable_files() {
    let root = temp("quick");
    let opts = Options {
        quick: true,
        config: PipelineConfig::default(),
        seed_offset: 0,
    };
    let ids = experiments::ids();
    // Every experiment found without a list: one per file of src/experiments/, once each,
    // in the report's order.
    let mut declared = declared_ids(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src/experiments"));
    declared.sort();
    let mut found = ids.clone();
    found.sort();
    assert_eq!(found, declared);
    assert!(declared.len() >= 18, "{declared:?}");
    let keys: Vec<(u32, &str)> = experiments::all().iter().map(|e| (e.order, e.id)).collect();
    assert!(keys.windows(2).all(|w| w[0] < w[1]), "{keys:?}");
    assert_eq!(keys.iter().map(|k| k.1).collect::<Vec<_>>(), ids);
    let (reports, costs) = experiments::run_all(&ids, &root, &opts, &quiet).unwrap();
    assert_eq!(costs.iter().map(|c| c.id.as_str()).collect::<Vec<_>>(), ids);
    assert!(costs.iter().all(|c| c.wall_s > 0.0 && c.cpu_s >= 0.0));
    assert_eq!(
        reports.iter().map(|r| r.id.as_str()).collect::<Vec<_>>(),
        ids
    );
    for e in experiments::all() {
        let r = reports.iter().find(|r| r.id == e.id).unwrap();
        assert!(!e.title.is_empty() && !e.runs.is_empty() && !e.thesis.is_empty());
        // The declared thesis figure or section is what its figures or claims cite (or "—").
        let cites = |t: &str| e.thesis.contains(t) || t.contains(e.thesis);
        assert!(
            e.thesis == "—"
                || r.figures.iter().any(|f| cites(&f.thesis))
                || r.claims.iter().any(|c| cites(&c.figure)),
            "{}: declares {}, figures {:?}",
            e.id,
            e.thesis,
            r.figures.iter().map(|f| &f.thesis).collect::<Vec<_>>()
        );
    }
    report::write(&root, "test", "quick", &reports, &costs).unwrap();
    let md = std::fs::read_to_string(root.join("report.md")).unwrap();
    let html = std::fs::read_to_string(root.join("report.html")).unwrap();
    // What each experiment cost: a total row per experiment in cost.csv and both pages, the
    // long ones' stages, the sum.
    let (h, rows) = csv(&root.join("cost.csv"));
    assert_eq!(
        h,
        [
            "experiment",
            "stage",
            "kind",
            "within",
            "calls",
            "wall_s",
            "cpu_s"
        ]
    );
    for c in &costs {
        let total = rows
            .iter()
            .find(|r| r[0] == c.id && r[1] == "total")
            .unwrap_or_else(|| panic!("{}: no total row", c.id));
        assert_eq!(total[5], format!("{:.3}", c.wall_s));
        // The stages that are not within a phase add up to no more than the total.
        let top: f64 = rows
            .iter()
            .filter(|r| r[0] == c.id && r[1] != "total" && r[3].is_empty())
            .map(|r| r[6].parse::<f64>().unwrap())
            .sum();
        assert!(
            top <= 1.02 * c.cpu_s + 0.1,
            "{}: stages {top} s, total {} s",
            c.id,
            c.cpu_s
        );
        assert!(md.contains(&format!("| {} | {:.1} | {:.1} |", c.id, c.wall_s, c.cpu_s)));
        assert!(html.contains(&format!(
            "<tr><td>{}</td><td class=\"v\">{:.1}</td>",
            c.id, c.wall_s
        )));
    }
    let stages = |id: &str| -> Vec<(String, String, f64)> {
        rows.iter()
            .filter(|r| r[0] == id && r[1] != "total")
            .map(|r| (r[1].clone(), r[2].clone(), r[5].parse().unwrap()))
            .collect()
    };
    let urban = stages("urban_static");
    for s in ["simulate", "fuse", "truth", "score", "write", "draw"] {
        assert!(
            urban.iter().any(|(n, k, _)| n == s && k == "phase"),
            "urban_static: {s}"
        );
    }
    // Its phases are sequential: they fit in its wall time.
    let urban_total = costs
        .iter()
        .find(|c| c.id == "urban_static")
        .unwrap()
        .wall_s;
    let phases = urban.iter().filter(|s| s.1 == "phase");
    assert!(phases.map(|s| s.2).sum::<f64>() <= urban_total + 1e-3);
    // The OctoMap baseline's share of `fuse`: a task inside that phase, within its CPU time.
    let cpu = |stage: &str| -> f64 {
        rows.iter()
            .find(|r| r[0] == "urban_static" && r[1] == stage)
            .unwrap_or_else(|| panic!("urban_static: no {stage}"))[6]
            .parse()
            .unwrap()
    };
    let octomap = cpu(dsgrid_eval::drive::mapping::OCTOMAP_STAGE);
    assert!(octomap > 0.0 && octomap <= cpu("fuse") + 1e-3, "{octomap}");
    for s in ["simulate", "grid", "track", "score"] {
        assert!(
            stages("cross_punishment")
                .iter()
                .any(|(n, k, _)| n == s && k == "task"),
            "{s}"
        );
    }
    let sum: f64 = costs.iter().map(|c| c.wall_s).sum();
    assert!(md.contains(&format!("| all | {sum:.1} |")), "no sum row");
    assert!(html.contains(&format!("<tr><td>all</td><td class=\"v\">{sum:.1}</td>")));
    for r in &reports {
        assert!(!r.headline.is_empty(), "{} has no headline numbers", r.id);
        assert!(md.contains(&format!("| {} | cost: wall / CPU time, s |", r.id)));
        for fig in &r.figures {
            let png = root.join(&fig.png);
            let (w, h) = png_size(&png);
            assert!(w >= 300 && h >= 200, "{}: {w} × {h}", fig.png);
            assert!(md.contains(&fig.png) && html.contains(&fig.png));
            assert!(md.contains(&fig.thesis));
            let svg = png.with_extension("svg");
            if svg.exists() {
                assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
            }
        }
    }
    // Column names carry units; row counts match the run lengths.
    let (h, rows) = csv(&root.join("urban_static/confusion.csv"));
    assert_eq!(h[..4], ["frame", "time_s", "truth", "algorithm"]);
    assert!(h.contains(&"truth_occ_algo_emp_cells".to_string()));
    assert_eq!(rows.len(), 30 * 2 * 5);
    let (h, rows) = csv(&root.join("roll_turn/false_obstacles.csv"));
    assert_eq!(
        h,
        [
            "frame",
            "time_s",
            "roll_deg",
            "cubic_false_obstacle_cells",
            "ransac_false_obstacle_cells"
        ]
    );
    assert_eq!(rows.len(), 40);
    let (h, rows) = csv(&root.join("timing/timing.csv"));
    assert_eq!(h[0], "resolution_m");
    assert_eq!(rows.len(), 9);
    assert_eq!(rows[0][1], "20000000");
    let (_, rows) = csv(&root.join("alpha_md/alpha_md.csv"));
    assert_eq!(rows.len(), 501);
    let (h, _) = csv(&root.join("beam_spacing/beam_spacing.csv"));
    assert_eq!(h.len(), 1 + 8);
    caption_numbers::check(&root, &reports);
    // Every effect decided on one run has its run-to-run spread measured
    // (tests/data/seed_spread.csv, scripts/seed_spread.py), and claims.csv lists it.
    let claims_csv = std::fs::read_to_string(root.join("claims.csv")).unwrap();
    assert!(claims_csv.starts_with(dsgrid_eval::claims_csv::HEADER));
    let mut single = 0;
    for r in &reports {
        for c in &r.claims {
            assert!(claims_csv.contains(&format!("{},", r.id)), "{}", r.id);
            for (part, e) in c.effects.iter().filter(|(_, e)| e.seeds == 1) {
                single += 1;
                assert!(
                    dsgrid_eval::seed_spread::of(&r.id, part).is_some(),
                    "{} / {part}: decided on one run, its spread over seeds not measured (scripts/seed_spread.py)",
                    r.id
                );
                assert!(claims_csv.contains(part.as_str()) && e.margin > 0.0);
            }
        }
    }
    assert!(single >= 4, "{single} single-run effects");
    check_fault_tolerant_claims(&root, &reports);
    check_pose_error_claims(&root, &reports);
    check_roll_claim(&root, &reports);
    check_moving_box_claim(&root, &reports);
    // The quick run (3 s) ends before Back's turn (7.5–9.5 s): no lag claim either way.
    assert!(entry(&reports, "pedestrians").claims.is_empty());
    check_step_and_cross_punishment_claims(&root, &reports);
    check_dynamic_comparison(&root, &reports);
    check_urban_static_claims(&root, &reports);
    check_calibration(&root, &reports);
    check_odometry(&root, &reports);
    check_real_data(&root, &reports);
    check_sim_to_real(&root, &reports);
    // Dynamic experiments: truth against estimate, with units.
    let (h, rows) = csv(&root.join("moving_box/velocity.csv"));
    assert_eq!(
        h[..6],
        [
            "frame",
            "time_s",
            "true_vx_mps",
            "true_vy_mps",
            "est_vx_mps",
            "est_vy_mps"
        ]
    );
    assert_eq!(rows.len(), 40);
    // The box is tracked: after 1.5 s the vx estimate is within 1 m/s of the truth on
    // average (the references are 2 sin(2πt/20) and 1.5 cos(2πt/13)).
    let late: Vec<f64> = rows
        .iter()
        .filter(|r| r[1].parse::<f64>().unwrap() >= 1.5)
        .map(|r| (r[4].parse::<f64>().unwrap() - r[2].parse::<f64>().unwrap()).abs())
        .collect();
    assert!(
        late.iter().sum::<f64>() / (late.len() as f64) < 1.0,
        "{late:?}"
    );
    let (h, rows) = csv(&root.join("pedestrians/velocity.csv"));
    assert_eq!(h[2..5], ["pedestrian", "true_speed_mps", "est_speed_mps"]);
    assert_eq!(rows.len(), 3 * 30);
    assert!(root.join("pedestrians/clustered_velocities.png").exists());
    let (h, rows) = csv(&root.join("step_response/sigma.csv"));
    assert_eq!(h.len(), 11);
    assert_eq!(rows.len(), 45);
    let (_, rows) = csv(&root.join("step_response/convergence.csv"));
    assert_eq!(rows.len(), 2);
    let (h, rows) = csv(&root.join("particle_sweep/sweep.csv"));
    assert_eq!(h, ["particles", "rms_velocity_error_mps", "mean_cycle_ms"]);
    assert_eq!(rows.len(), 2);
    let (_, items) = csv(&root.join("particle_sweep/sweep/results.csv"));
    assert_eq!(items.len(), 2);
    assert!(root.join("urban_static/run.gif").exists());
    assert!(root.join("urban_static/config.ron").exists());
    // The resolved config reloads to what ran.
    let config = PipelineConfig::load(&root.join("urban_static/config.ron")).unwrap();
    assert_eq!(config, PipelineConfig::default());

    // Thesis claims that hold (§4.1.2), from the CSV: DS finds at least as many truly
    // occupied cells as Z-difference, and reads fewer occupied cells as empty.
    let (h, rows) = csv(&root.join("urban_static/summary.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let get: HashMap<(String, String), Vec<String>> = rows
        .into_iter()
        .map(|r| ((r[0].clone(), r[1].clone()), r))
        .collect();
    for truth in ["thesis", "analytic"] {
        let v = |algo: &str, c: &str| -> f64 {
            get[&(truth.to_string(), algo.to_string())][col(c)]
                .parse()
                .unwrap()
        };
        assert!(
            v("ds_mean", "mean_occ_occ_cells") >= v("zdiff", "mean_occ_occ_cells"),
            "{truth}"
        );
        assert!(
            v("ds_mean", "mean_occ_read_emp_cells") < v("zdiff", "mean_occ_read_emp_cells"),
            "{truth}"
        );
    }
    // Roll: the cubic filter sees an order of magnitude more false obstacles than RANSAC.
    // (Since the body rolls through a suspension and the sweep is skewed, RANSAC sees a few
    // too: in the quick run 1,388 cell-frames against the cubic filter's 21,432; the claim's
    // verdict is checked against the CSV in `check_roll_claim`.)
    let (_, rows) = csv(&root.join("roll_turn/false_obstacles.csv"));
    let sum = |c: usize| {
        rows.iter()
            .map(|r| r[c].parse::<f64>().unwrap())
            .sum::<f64>()
    };
    assert!(
        sum(3) > 10.0 * (sum(4) + 1.0),
        "cubic {} vs ransac {}",
        sum(3),
        sum(4)
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// The report entry of experiment `id`.
fn entry<'a>(reports: &'a [ExperimentReport], id: &str) -> &'a ExperimentReport {
    reports.iter().find(|r| r.id == id).unwrap()
}

/// The fault-tolerant claims and caption say what `fault_tolerant/summary.csv` says.
fn check_fault_tolerant_claims(root: &Path, reports: &[ExperimentReport]) {
    let (h, rows) = csv(&root.join("fault_tolerant/summary.csv"));
    assert_eq!(rows.len(), 2 * fault_tolerant::SIGMAS.len());
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let row = |model: &str| {
        rows.iter()
            .find(|r| r[0] == "0.50" && r[1] == model)
            .unwrap()
            .clone()
    };
    let (plain, ft) = (row("plain"), row("fault_tolerant"));
    let settled = |r: &[String]| r[col("settled_frame")].parse::<usize>().ok();
    let num = |r: &[String], c: &str| r[col(c)].parse::<f64>().unwrap();
    let report = entry(reports, "fault_tolerant");
    let claim = |word: &str| {
        report
            .claims
            .iter()
            .find(|c| c.claim.contains(word))
            .unwrap()
    };
    // Delay: holds in the thesis's window, partly if later than plain, else not.
    let (lo, hi) = fault_tolerant::THESIS_DELAY;
    let expected = match (settled(&plain), settled(&ft)) {
        (_, Some(k)) if (lo..=hi).contains(&k) => Verdict::Holds,
        (Some(p), Some(k)) if k > p => Verdict::Partly,
        _ => Verdict::DoesNotHold,
    };
    assert_eq!(claim("frames").verdict, expected);
    let settled_text = |r: &[String]| r[col("settled_frame")].clone();
    assert!(claim("frames").measured.contains(&format!(
        "settles OCC at frame {} (plain: {}; ~20 read as {lo}–{hi})",
        settled_text(&ft),
        settled_text(&plain)
    )));
    // Uniform: steadier profile and fewer false cells.
    let share = fault_tolerant::UNIFORM_MARGIN;
    let expected = combined(&[
        lower_by(
            num(&ft, "mean_frame_change_m_occ"),
            num(&plain, "mean_frame_change_m_occ"),
            share,
        ),
        lower_by(
            num(&ft, "mean_false_obstacle_cells"),
            num(&plain, "mean_false_obstacle_cells"),
            share,
        ),
    ]);
    assert_eq!(claim("uniform").verdict, expected);
    // The caption quotes the CSV's numbers, each model's in its own clause.
    let caption = &report.figures[0].caption;
    let plain_clause = format!(
        "Without it the true cell at 2.5 m settles OCC at frame {}, the OCC run around it is {:.2} m wide on average and {:.1} other cells are OCC per frame",
        settled_text(&plain),
        num(&plain, "mean_occ_width_m"),
        num(&plain, "mean_false_obstacle_cells")
    );
    let ft_clause = format!(
        "with it it settles at frame {}, {:.2} m wide, {:.1} false cells",
        settled_text(&ft),
        num(&ft, "mean_occ_width_m"),
        num(&ft, "mean_false_obstacle_cells")
    );
    assert!(
        caption.contains(&plain_clause),
        "{plain_clause} not in {caption}"
    );
    assert!(caption.contains(&ft_clause), "{ft_clause} not in {caption}");
}

/// The pose-error claim says what `pose_error/bands.csv` says.
fn check_pose_error_claims(root: &Path, reports: &[ExperimentReport]) {
    let (h, rows) = csv(&root.join("pose_error/bands.csv"));
    assert_eq!(rows.len(), 2 * pose_error::BANDS.len());
    let truth_occ = |from: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| r[0] == "plain" && r[1] == from)
            .unwrap();
        num(&h, r, "truth_occ_cells")
    };
    // The claim is decided over the seeds of seeds.csv (the first is bands.csv's run).
    let (hs, seeds) = csv(&root.join("pose_error/seeds.csv"));
    let per_seed = |from: &str, column: &str| -> Vec<f64> {
        seeds
            .iter()
            .filter(|r| r[1] == from)
            .map(|r| num(&hs, r, column))
            .collect()
    };
    let (near, far) = (per_seed("10", "recall_gain"), per_seed("50", "recall_gain"));
    assert_eq!(near.len() as u64, pose_error::SEEDS);
    let first_far = rows
        .iter()
        .find(|r| r[0] == "fault_tolerant" && r[1] == "50")
        .map(|r| num(&h, r, "occ_recall"))
        .unwrap()
        - rows
            .iter()
            .find(|r| r[0] == "plain" && r[1] == "50")
            .map(|r| num(&h, r, "occ_recall"))
            .unwrap();
    assert!((first_far - far[0]).abs() < 2e-4, "{first_far} {far:?}");
    // Mean and Student's t 95 % half-width over the seeds (t(4) = 2.776).
    let stat = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        (m, 2.776 * sd / n.sqrt())
    };
    let ((near_m, near_h), (far_m, far_h)) = (stat(&near), stat(&far));
    let mean = |v: Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
    let far_found = mean(far.iter().map(|g| g * truth_occ("50")).collect());
    let far_false = mean(per_seed("50", "false_obstacle_cells_added"));
    let margin = pose_error::GAIN_MARGIN;
    // Over the whole range: a far gain that pays and is not matched near holds (partly
    // where it is matched or does not pay); a far loss, or a gain near but not far, does
    // not hold; no gain beyond the margin in either band is no different.
    let inside = |m: f64, hw: f64| m - hw > -margin && m + hw < margin;
    let expected = if far_m - far_h >= margin {
        if far_found > far_false && 2.0 * near_m < far_m {
            Verdict::Holds
        } else {
            Verdict::Partly
        }
    } else if far_m + far_h <= -margin || near_m - near_h >= margin {
        Verdict::DoesNotHold
    } else if inside(far_m, far_h) && inside(near_m, near_h) {
        Verdict::NoDifferent
    } else {
        Verdict::Undecided
    };
    let report = entry(reports, "pose_error");
    assert_eq!(report.claims.len(), 1);
    assert_eq!(report.claims[0].verdict, expected);
    // The claim quotes the mean gains and their intervals (to 0.1 point; the CSV's shares
    // have 4 decimals).
    let m = &report.claims[0].measured;
    let quoted = |unit: &str| -> (f64, f64) {
        let end = m.find(unit).unwrap_or_else(|| panic!("{unit} not in {m}"));
        let text = m[..end].trim_end();
        let (value, hw) = text.rsplit_once(" ± ").unwrap();
        let value = value.rsplit(' ').next().unwrap();
        (value.parse().unwrap(), hw.parse().unwrap())
    };
    let (qn, qnh) = quoted(" points at 10–20 m");
    let (qf, qfh) = quoted(" at 50–60 m");
    assert!(
        (qn - 100.0 * near_m).abs() <= 0.06 && (qnh - 100.0 * near_h).abs() <= 0.06,
        "{m}"
    );
    assert!(
        (qf - 100.0 * far_m).abs() <= 0.06 && (qfh - 100.0 * far_h).abs() <= 0.06,
        "{m}"
    );
}

/// The verdict of "a is lower than b by at least `share` of b", written out: holds at or
/// beyond the share, does not hold when a exceeds b by the share, no different between.
fn lower_by(a: f64, b: f64, share: f64) -> Verdict {
    let (holds, contradicted) = if b > 0.0 {
        (a <= b * (1.0 - share), a >= b * (1.0 + share))
    } else {
        (a < 0.0, a > 0.0)
    };
    if holds {
        Verdict::Holds
    } else if contradicted {
        Verdict::DoesNotHold
    } else {
        Verdict::NoDifferent
    }
}

/// Parts into one verdict, written out: all alike is that; a part holding makes it partly;
/// else an undecided part leaves it undecided, and contradicted with no different parts do
/// not hold.
fn combined(parts: &[Verdict]) -> Verdict {
    let any = |v: Verdict| parts.contains(&v);
    if parts.iter().all(|&v| v == parts[0]) {
        parts[0]
    } else if any(Verdict::Holds) || any(Verdict::Partly) {
        Verdict::Partly
    } else if any(Verdict::Undecided) {
        Verdict::Undecided
    } else {
        Verdict::DoesNotHold
    }
}

#[test]
fn the_tests_rules_fail_where_they_must() {
    assert_eq!(lower_by(79.0, 100.0, 0.2), Verdict::Holds);
    assert_eq!(lower_by(81.0, 100.0, 0.2), Verdict::NoDifferent);
    assert_eq!(lower_by(121.0, 100.0, 0.2), Verdict::DoesNotHold);
    assert_eq!(
        combined(&[Verdict::Holds, Verdict::Undecided]),
        Verdict::Partly
    );
    assert_eq!(combined(&[Verdict::DoesNotHold; 2]), Verdict::DoesNotHold);
    assert_eq!(
        combined(&[Verdict::NoDifferent, Verdict::DoesNotHold]),
        Verdict::DoesNotHold
    );
}

/// A numbered column of a CSV row.
fn num(h: &[String], r: &[String], name: &str) -> f64 {
    r[h.iter().position(|c| c == name).unwrap()]
        .parse()
        .unwrap()
}

/// The roll claim from `roll_turn/false_obstacles.csv`.
fn check_roll_claim(root: &Path, reports: &[ExperimentReport]) {
    let (h, rows) = csv(&root.join("roll_turn/false_obstacles.csv"));
    // Rolled: |roll| ≥ 1°; level: below, and more than 1 s after the last rolled frame.
    let mut last = f64::NEG_INFINITY;
    let class: Vec<Option<bool>> = rows
        .iter()
        .map(|r| {
            let (t, roll) = (num(&h, r, "time_s"), num(&h, r, "roll_deg"));
            if roll.abs() >= 1.0 {
                last = t;
                Some(true)
            } else {
                (t - last > 1.0 + 1e-9).then_some(false)
            }
        })
        .collect();
    let mean = |col: &str, rolled: bool| {
        let v: Vec<f64> = rows
            .iter()
            .zip(&class)
            .filter(|(_, c)| **c == Some(rolled))
            .map(|(r, _)| num(&h, r, col))
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let (cr, cl) = (
        mean("cubic_false_obstacle_cells", true),
        mean("cubic_false_obstacle_cells", false),
    );
    let rr = mean("ransac_false_obstacle_cells", true);
    let fixes = if rr < 0.1 * cr {
        Verdict::Holds
    } else {
        Verdict::DoesNotHold
    };
    let expected = combined(&[
        lower_by(cl, cr, dsgrid_eval::experiments::roll_turn::ROLL_MARGIN),
        fixes,
    ]);
    let c = &entry(reports, "roll_turn").claims[0];
    assert_eq!(c.verdict, expected, "{}", c.measured);
    assert!(
        c.measured.contains(&format!("cubic {cr:.1}")),
        "{}",
        c.measured
    );
}

/// The zero-crossing claim from `moving_box/velocity.csv`.
fn check_moving_box_claim(root: &Path, reports: &[ExperimentReport]) {
    let (h, rows) = csv(&root.join("moving_box/velocity.csv"));
    let report = entry(reports, "moving_box");
    // The claim is judged with the estimate's lag (the headline's) removed: the estimate of
    // frame k against the reference of frame k − lag/dt.
    let lag: Option<f64> = report
        .headline
        .iter()
        .find(|(q, _)| q == dsgrid_eval::experiments::tracking::LAG_HEADLINE)
        .and_then(|(_, v)| v.parse().ok());
    let dt = num(&h, &rows[1], "time_s") - num(&h, &rows[0], "time_s");
    let shift = lag.map_or(0, |l| (l / dt).round() as i64);
    let rms = |axis: &str, near: bool, shift: i64| {
        let v: Vec<f64> = (0..rows.len())
            .filter_map(|k| {
                let j = usize::try_from(k as i64 - shift).ok()?;
                let (now, then) = (&rows[k], rows.get(j)?);
                let truth = num(&h, then, &format!("true_{axis}_mps"));
                (num(&h, now, "time_s") >= 1.0 && (truth.abs() <= 0.5) == near)
                    .then(|| num(&h, now, &format!("est_{axis}_mps")) - truth)
            })
            .collect();
        (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
    };
    let share = dsgrid_eval::experiments::tracking::NEAR_ZERO_MARGIN;
    let measured = ["vx", "vy"]
        .iter()
        .all(|a| rms(a, true, shift).is_finite() && rms(a, false, shift).is_finite());
    if !measured {
        // Too short to cross zero on both axes: no claim either way.
        assert!(report.claims.is_empty());
        return;
    }
    // The first seed of seeds.csv is velocity.csv's run.
    let (hs, seeds) = csv(&root.join("moving_box/seeds.csv"));
    for (axis, r) in ["vx", "vy"].iter().zip(&seeds) {
        assert!((num(&hs, r, "near_zero_rmse_mps") - rms(axis, true, shift)).abs() < 2e-4);
        assert!((num(&hs, r, "elsewhere_rmse_mps") - rms(axis, false, shift)).abs() < 2e-4);
    }
    // The verdict over the seeds: per axis the mean share with Student's t interval.
    let t95 = [12.706, 4.303, 3.182, 2.776, 2.571];
    let over: Vec<Verdict> = ["vx", "vy"]
        .iter()
        .map(|a| {
            let v: Vec<f64> = seeds
                .iter()
                .filter(|r| r[1] == *a)
                .map(|r| num(&hs, r, "elsewhere_lower_share"))
                .filter(|x| x.is_finite())
                .collect();
            let n = v.len() as f64;
            let m = v.iter().sum::<f64>() / n;
            let hw = if v.len() > 1 {
                let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                t95[v.len() - 2] * sd / n.sqrt()
            } else {
                0.0
            };
            if m - hw >= share {
                Verdict::Holds
            } else if m + hw <= -share {
                Verdict::DoesNotHold
            } else if m - hw > -share && m + hw < share {
                Verdict::NoDifferent
            } else {
                Verdict::Undecided
            }
        })
        .collect();
    assert_eq!(report.claims[0].verdict, combined(&over));
    // The CSV has 4 decimals; the caption 3.
    let quoted = format!("{:.3} m/s (vx)", rms("vx", true, 0));
    let caption = &report.figures[0].caption;
    let close = (-1..=1).any(|d| {
        caption.contains(&format!(
            "{:.3} m/s (vx)",
            rms("vx", true, 0) + f64::from(d) * 1e-3
        ))
    });
    assert!(close, "{quoted} not in {caption}");
}

/// The step-response and cross-punishment claims from their CSVs.
fn check_step_and_cross_punishment_claims(root: &Path, reports: &[ExperimentReport]) {
    let (h, rows) = csv(&root.join("step_response/convergence.csv"));
    let conv = |r: &[String]| {
        r[h.iter()
            .position(|c| c == "convergence_time_0.5mps_s")
            .unwrap()]
        .parse::<f64>()
        .ok()
    };
    // Shorter by at least a frame holds, longer by at least a frame does not, within a
    // frame no different; only one variant converging decides for it, neither cannot.
    let expected = match (conv(&rows[0]), conv(&rows[1])) {
        (Some(off), Some(on)) if on <= off - 0.1 + 1e-6 => Verdict::Holds,
        (Some(off), Some(on)) if on >= off + 0.1 - 1e-6 => Verdict::DoesNotHold,
        (Some(_), Some(_)) => Verdict::NoDifferent,
        (None, None) => Verdict::Undecided,
        (None, Some(_)) => Verdict::Holds,
        (Some(_), None) => Verdict::DoesNotHold,
    };
    assert_eq!(entry(reports, "step_response").claims[0].verdict, expected);
    let (h, rows) = csv(&root.join("cross_punishment/conditions.csv"));
    assert_eq!(rows.len(), 3 * 11);
    // Distinct conditions by the runs they read; per (condition, variant with
    // cross-punishment) the paired time saved against one frame; combined as Verdict::all.
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let mut seen = Vec::new();
    let mut parts = Vec::new();
    for r in &rows {
        let key = (r[col("sweep_condition")].clone(), r[col("variant")].clone());
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        let (mean, half) = (
            num(&h, r, "time_saved_mean_s"),
            num(&h, r, "time_saved_half_width_s"),
        );
        if r[col("variant")] == "off" {
            assert_eq!((mean, half), (0.0, 0.0), "{r:?}");
            continue;
        }
        let word = r[col("time_saved_verdict")].as_str();
        let said = [
            Verdict::Holds,
            Verdict::DoesNotHold,
            Verdict::NoDifferent,
            Verdict::Undecided,
        ]
        .into_iter()
        .find(|v| v.as_str() == word)
        .unwrap_or_else(|| panic!("{word}"));
        parts.push(said);
        // The row's word from its numbers; the CSV's 3 decimals: a value within rounding
        // of a margin is not recomputed.
        let m = 0.1;
        let (lo, hi) = (mean - half, mean + half);
        if [lo - m, lo + m, hi - m, hi + m]
            .iter()
            .any(|x| x.abs() < 2e-3)
        {
            continue;
        }
        let v = if lo >= m {
            Verdict::Holds
        } else if hi <= -m {
            Verdict::DoesNotHold
        } else if lo > -m && hi < m {
            Verdict::NoDifferent
        } else {
            Verdict::Undecided
        };
        assert_eq!(v, said, "{r:?}");
    }
    assert_eq!(
        seen.len(),
        3 * 9,
        "the reference box at 5 m/s is one condition"
    );
    assert_eq!(parts.len(), 2 * 9);
    let c = &entry(reports, "cross_punishment").claims[0];
    assert_eq!(c.verdict, combined(&parts), "{}", c.measured);
    assert!(
        c.measured.starts_with("over 9 distinct conditions"),
        "{}",
        c.measured
    );

    // Without cross-punishment nothing is punished; with it something is.
    for (i, r) in rows.iter().enumerate() {
        let punished = num(&h, r, "mean_punished_particles");
        assert_eq!(punished == 0.0, i % 3 == 0, "{r:?}");
    }
    let (_, recall) = csv(&root.join("cross_punishment/hash_recall.csv"));
    assert_eq!(recall.len(), 11);
}

/// The urban_static claims from `urban_static/summary.csv`.
fn check_urban_static_claims(root: &Path, reports: &[ExperimentReport]) {
    let (h, rows) = csv(&root.join("urban_static/summary.csv"));
    let v = |truth: &str, algo: &str, c: &str| {
        num(
            &h,
            rows.iter().find(|r| r[0] == truth && r[1] == algo).unwrap(),
            c,
        )
    };
    let share = dsgrid_eval::drive::mapping::MAPPING_MARGIN;
    let per_truth = |q: &dyn Fn(&str) -> Verdict| combined(&["thesis", "analytic"].map(q));
    // More OCC/OCC cells: Z-difference's count lower than DS's by the share.
    let more = per_truth(&|t| {
        lower_by(
            v(t, "zdiff", "mean_occ_occ_cells"),
            v(t, "ds_mean", "mean_occ_occ_cells"),
            share,
        )
    });
    // Occupied read as empty at a lower rate: of the area each calls EMP, the truly occupied
    // share (cells over m²: the cell area cancels in the comparison).
    let fewer = per_truth(&|t| {
        let rate =
            |algo: &str| v(t, algo, "mean_occ_read_emp_cells") / v(t, algo, "mean_known_free_m2");
        let (ds, zd) = (rate("ds_mean"), rate("zdiff"));
        if ds.is_finite() && zd.is_finite() {
            lower_by(ds, zd, share)
        } else {
            Verdict::Undecided
        }
    });
    let claims = &entry(reports, "urban_static").claims;
    assert_eq!(claims[0].verdict, more);
    assert_eq!(claims[1].verdict, fewer);
    // The ablation: per measure, DS against log-odds with equal information
    // and decision, in both information settings; DS wins by more than 5 %.
    let (h, rows) = csv(&root.join("urban_static/ablation.csv"));
    let a = |variant: &str, c: &str| num(&h, rows.iter().find(|r| r[0] == variant).unwrap(), c);
    let measures = [
        ("mean_occ_occ_cells", true),
        ("mean_known_free_m2", true),
        ("mean_occupied_read_as_empty_m2", false),
        ("mean_false_obstacle_cells", false),
    ];
    for (k, (m, higher)) in measures.iter().enumerate() {
        let wins = [
            ("ds_no_decay_pignistic", "log_odds"),
            ("ds_swept_no_decay_pignistic", "log_odds_swept"),
        ]
        .iter()
        .filter(|(d, l)| {
            let (x, y) = (a(d, m), a(l, m));
            if *higher {
                x > y * 1.05
            } else {
                x < y * 0.95
            }
        })
        .count();
        let expected = match wins {
            0 => Verdict::Holds,
            1 => Verdict::Partly,
            _ => Verdict::DoesNotHold,
        };
        let claim = &claims[2 + k];
        assert!(claim.claim.contains(m), "{claim:?}");
        assert_eq!(claim.verdict, expected, "{m}");
    }
    // The decomposition adds up: algebra + decision + decay = ds − log_odds.
    let (h, steps) = csv(&root.join("urban_static/decomposition.csv"));
    assert_eq!(steps.len(), 3);
    for (m, _) in measures {
        let sum: f64 = steps.iter().map(|r| num(&h, r, m)).sum();
        let total = a("ds", m) - a("log_odds", m);
        assert!((sum - total).abs() < 0.01, "{m}: {sum} vs {total}");
    }
    assert_eq!(rows.len(), 12);
}

#[test]
fn analytic_truth_of_a_scene_with_one_box() {
    let text = r#"Scenario(name: "box", duration: 0.1,
        world: (objects: [
            (name: "box", shape: Box(center: (5, 0, 0.5), half_extents: (0.5, 1.0, 0.5))),
            (name: "canopy", shape: Box(center: (-5, 0, 4.5), half_extents: (1, 1, 0.2))),
            (name: "curb", shape: Box(center: (0, 5, 0.05), half_extents: (2, 0.1, 0.05))),
        ]),
        ego: (trajectory: Stationary((x: 0, y: 0))),
        sensors: [(name: "s", position: (0, 0, 1.9))])"#;
    let s = Scenario::from_bytes(text.as_bytes(), "box.ron").unwrap();
    let sim = Simulator::new(&s);
    let g = GridGeometry::centered(0.0, 0.0, 20.0, 20.0, 0.1);
    let t = truth::analytic_static(&sim, &Band::default(), &g);
    // 1 m × 2 m footprint = 10 × 20 cells; the canopy (above 2 m) and the 10 cm curb (below
    // 0.15 m) are not obstacles.
    let occ: Vec<usize> = (0..g.len())
        .filter(|&i| t[i] == CellState::Occupied)
        .collect();
    assert_eq!(occ.len(), 200);
    for &i in &occ {
        let (ix, iy) = g.cell_of_index(i);
        let (x, y) = g.center_of(ix, iy);
        assert!(
            (4.5..5.5).contains(&x) && (-1.0..1.0).contains(&y),
            "({x}, {y})"
        );
    }
    assert_eq!(
        t.iter().filter(|s| **s == CellState::Empty).count(),
        g.len() - 200
    );
}

/// The calibration experiment: one row per quick run, every calibration (planes, and planes
/// + ICP) within a degree and 5 cm on the simulated scene, and the notes quote the CSVs.
fn check_calibration(root: &Path, reports: &[dsgrid_eval::output::ExperimentReport]) {
    let (h, rows) = csv(&root.join("calibration/trials.csv"));
    assert_eq!(
        h,
        [
            "run",
            "rotation_error_deg",
            "translation_error_cm",
            "refined_rotation_error_deg",
            "refined_translation_error_cm",
            "failure"
        ]
    );
    assert_eq!(rows.len(), 10);
    // The Monte-Carlo is the bundled sweep's: its items are the rows.
    let (sh, srows) = csv(&root.join("calibration/sweep/results.csv"));
    assert_eq!(srows.len(), 10);
    let rot = sh.iter().position(|c| c == "calib_rotation_deg").unwrap();
    for (r, s) in rows.iter().zip(&srows) {
        let (a, b): (f64, f64) = (r[1].parse().unwrap(), s[rot].parse().unwrap());
        assert!((a - b).abs() < 1e-4, "{r:?} vs {s:?}");
    }
    for r in &rows {
        for (rot, tr) in [(&r[1], &r[2]), (&r[3], &r[4])] {
            let (rot, tr): (f64, f64) = (rot.parse().unwrap(), tr.parse().unwrap());
            assert!(rot < 1.0 && tr < 5.0, "{r:?}");
        }
    }
    let (_, map) = csv(&root.join("calibration/map.csv"));
    let r = reports.iter().find(|r| r.id == "calibration").unwrap();
    let note = &r.notes[1];
    assert!(
        note.contains(&format!(
            "to {} occupied cells against {} with the true mounts",
            map[1][1], map[0][1]
        )) && note.contains(&format!(
            "false obstacles {} against {}",
            map[1][2], map[0][2]
        )),
        "{note} vs {map:?}"
    );
    // The refinement note quotes the medians of trials.csv (to the note's rounding).
    let median = |c: usize| {
        let mut v: Vec<f64> = rows.iter().map(|r| r[c].parse().unwrap()).collect();
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * 0.5).round() as usize]
    };
    let text = &r.notes[0];
    let at = text.find("median ").unwrap() + "median ".len();
    let quoted: Vec<f64> = text[at..]
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter(|w| !w.is_empty() && w.contains('.'))
        .take(4)
        .map(|w| w.parse().unwrap())
        .collect();
    for (q, (c, tol)) in quoted
        .iter()
        .zip([(3, 6e-4), (4, 6e-3), (1, 6e-4), (2, 6e-3)])
    {
        assert!(
            (q - median(c)).abs() <= tol,
            "{text}: {q} vs column {c} median {}",
            median(c)
        );
    }
}

/// The odometry experiment: seven variants on each of two drives, finite scores, the map
/// note quoting map.csv, and the open-ground drive said to have nothing above the ground.
fn check_odometry(root: &Path, reports: &[dsgrid_eval::output::ExperimentReport]) {
    let (h, rows) = csv(&root.join("odometry/odometry.csv"));
    assert_eq!(
        h[..6],
        [
            "scenario",
            "variant",
            "sensors",
            "deskew",
            "min_height_m",
            "ate_m"
        ]
    );
    assert_eq!(rows.len(), 2 * 7);
    for r in &rows {
        for v in &r[5..10] {
            assert!(v.parse::<f64>().unwrap().is_finite(), "{r:?}");
        }
    }
    // On the street, the two sensors above the ground hold the path to decimetres in the
    // quick run's 3 s.
    let both = rows
        .iter()
        .find(|r| r[0] == "urban_static" && r[1] == "both; deskewed")
        .unwrap();
    assert!(both[5].parse::<f64>().unwrap() < 0.5, "{both:?}");
    let (_, map) = csv(&root.join("odometry/map.csv"));
    let r = reports.iter().find(|r| r.id == "odometry").unwrap();
    assert!(
        r.notes[0].contains(&format!(
            "{} occupied and {} false obstacle cells, against {} and {}",
            map[1][2], map[1][3], map[0][2], map[0][3]
        )),
        "{} vs {map:?}",
        r.notes[0]
    );
    assert!(
        r.notes
            .iter()
            .any(|n| n.starts_with("roll_turn: 30 of 30 frames have no return")),
        "{:?}",
        r.notes
    );
}

/// sim_to_real's verdicts recomputed from its CSVs: per statistic, each simulated run's
/// tolerance less its distance outside the real captures' range (log terms for a factor,
/// plain for an absolute width), over the runs with Student's t, against the margin (ln 1.1,
/// or a quarter of an absolute width).
fn check_sim_to_real(root: &Path, reports: &[ExperimentReport]) {
    let r = entry(reports, "sim_to_real");
    let path = root.join("sim_to_real/sim_to_real.csv");
    if !path.exists() {
        assert!(r.notes[0].contains("is absent"), "{:?}", r.notes);
        eprintln!("NOTICE: the real captures are absent: sim_to_real not checked");
        return;
    }
    let (h, rows) = csv(&path);
    let (rh, runs) = csv(&root.join("sim_to_real/runs.csv"));
    assert_eq!(rows.len(), 18);
    // t quantiles (97.5 %) for 1–7 degrees of freedom.
    let t95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365];
    let decide = |values: &[f64], lo: f64, hi: f64, tol: f64, absolute: bool| {
        let e: Vec<f64> = values
            .iter()
            .map(|&x| {
                if absolute {
                    tol - (lo - x).max(x - hi).max(0.0)
                } else if x >= lo && x <= hi {
                    tol.ln()
                } else if x <= 0.0 {
                    -10.0
                } else {
                    (tol.ln() - (lo / x).ln().max((x / hi).ln())).max(-10.0)
                }
            })
            .collect();
        let n = e.len() as f64;
        let mean = e.iter().sum::<f64>() / n;
        let sd = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let half = if e.len() > 1 {
            t95[e.len() - 2] * sd / n.sqrt()
        } else {
            0.0
        };
        let margin = if absolute { tol / 4.0 } else { 1.1f64.ln() };
        if mean - half >= margin {
            Verdict::Holds
        } else if mean + half <= -margin {
            Verdict::DoesNotHold
        } else if mean - half > -margin && mean + half < margin {
            Verdict::NoDifferent
        } else {
            Verdict::Undecided
        }
    };
    assert_eq!(
        decide(&[1.0, 1.0], 2.0, 3.0, 1.5, false),
        Verdict::DoesNotHold
    );
    assert_eq!(decide(&[2.5, 2.6], 2.0, 3.0, 1.5, false), Verdict::Holds);
    // A correlation 0.2 below the range with ± 0.15: outside; inside: holds.
    assert_eq!(
        decide(&[0.0, 0.0], 0.2, 0.4, 0.15, true),
        Verdict::DoesNotHold
    );
    assert_eq!(decide(&[0.3, 0.3], 0.2, 0.4, 0.15, true), Verdict::Holds);
    let mut parts = [Vec::new(), Vec::new()];
    for row in &rows {
        let name = &row[0];
        let (lo, hi) = (num(&h, row, "real_lo"), num(&h, row, "real_hi"));
        let tol = num(&h, row, "tolerance");
        let absolute = row[2] == "true";
        let col = rh.iter().position(|c| c == name).unwrap();
        for (k, variant) in ["errors", "before"].iter().enumerate() {
            let values: Vec<f64> = runs
                .iter()
                .filter(|r| r[3] == *variant)
                .map(|r| r[col].parse().unwrap())
                .collect();
            let v = decide(&values, lo, hi, tol, absolute);
            let stated = &row[h
                .iter()
                .position(|c| c == &format!("verdict_{variant}"))
                .unwrap()];
            assert_eq!(v.as_str(), stated, "{name} {variant}");
            parts[k].push(v);
        }
    }
    assert_eq!(r.claims[0].verdict, combined(&parts[0]));
    assert_eq!(r.claims[1].verdict, combined(&parts[1]));
    let holds = |k: usize| parts[k].iter().filter(|&&v| v == Verdict::Holds).count();
    assert!(r.claims[0]
        .measured
        .starts_with(&format!("{} of 18 within", holds(0))));
    assert!(r.claims[1]
        .measured
        .starts_with(&format!("{} of 18 within", holds(1))));
    // The minimum range: real captures cut at 0.5 m or later; as before (0.4 m) the room's
    // desk returns nearer, with the model it does not.
    let min = rows.iter().find(|r| r[0] == "min_range_m").unwrap();
    assert!(num(&h, min, "real_lo") >= 0.5 && num(&h, min, "sim_before") < 0.45);
    assert!((num(&h, min, "sim_errors_mean") - 0.5).abs() < 0.01);
}

/// The real captures' claims recomputed from `real_data/real_data.csv` with rules written
/// out here (skipped, saying so, where the captures are absent).
fn check_real_data(root: &Path, reports: &[ExperimentReport]) {
    let r = entry(reports, "real_data");
    let path = root.join("real_data/real_data.csv");
    if !path.exists() {
        assert!(r.notes[0].contains("is absent"), "{:?}", r.notes);
        eprintln!("NOTICE: the real captures are absent: real_data not checked");
        return;
    }
    let (h, rows) = csv(&path);
    assert_eq!(rows.len(), 6);
    // Every capture decoded into revolutions of returns, its mount and model named.
    for row in &rows {
        assert!(num(&h, row, "revolutions") >= 2.0 && num(&h, row, "returns") > 30_000.0);
        assert!(
            ["VLP-16", "HDL-32E", "VLP-32C"].contains(&row[1].as_str()),
            "{row:?}"
        );
    }
    // Claim 1: the default's EMP cells at least twice the thesis model's, margin a factor
    // √2 either side (log₂ margin 0.5).
    let ratio = rows
        .iter()
        .map(|r| num(&h, r, "empty_cells") / num(&h, r, "thesis_model_empty_cells").max(1.0))
        .fold(f64::INFINITY, f64::min);
    let by_factor = |x: f64, claim: f64, margin: f64| {
        if x >= claim * margin {
            Verdict::Holds
        } else if x <= claim / margin {
            Verdict::DoesNotHold
        } else {
            Verdict::NoDifferent
        }
    };
    assert_eq!(r.claims[0].verdict, by_factor(ratio, 2.0, 2f64.sqrt()));
    assert_eq!(by_factor(1.3, 2.0, 2f64.sqrt()), Verdict::DoesNotHold);
    // Claim 2: static captures of ≥ 4 revolutions drift under 5 cm and 0.5° (margins 1 cm
    // and 0.1°).
    let still: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| r[2] == "true" && num(&h, r, "revolutions") >= 4.0)
        .collect();
    let worst = |c: &str| still.iter().map(|r| num(&h, r, c)).fold(0.0, f64::max);
    let under = |x: f64, bound: f64, margin: f64| {
        if x <= bound - margin {
            Verdict::Holds
        } else if x >= bound + margin {
            Verdict::DoesNotHold
        } else {
            Verdict::NoDifferent
        }
    };
    let parts = [
        under(worst("odometry_drift_cm"), 5.0, 1.0),
        under(worst("odometry_drift_deg"), 0.5, 0.1),
    ];
    assert_eq!(
        r.claims[1].verdict,
        combined(&parts),
        "{}",
        r.claims[1].measured
    );
    assert_eq!(under(6.5, 5.0, 1.0), Verdict::DoesNotHold);
    // Claim 3: the drive's odometry speed within 10 % of the GPS's (margin 2 %).
    let drive = rows.iter().find(|r| r[2] == "false").unwrap();
    let share = (num(&h, drive, "odometry_speed_mps") - num(&h, drive, "gps_speed_mps")).abs()
        / num(&h, drive, "gps_speed_mps");
    assert!(
        (num(&h, drive, "gps_speed_mps") - 14.9).abs() < 0.5,
        "GPRMC ~29 kn"
    );
    assert_eq!(
        r.claims[2].verdict,
        under(share, 0.10, 0.02),
        "{}",
        r.claims[2].measured
    );
}

/// `dynamic_comparison`: one row per case and tracker; the scores follow from the counts
/// in the same row; the claim's verdict follows from the paired convergence times.
fn check_dynamic_comparison(root: &Path, reports: &[ExperimentReport]) {
    use dsgrid_eval::verdict::Effect;
    let (h, rows) = csv(&root.join("dynamic_comparison/comparison.csv"));
    assert_eq!(rows.len(), 6 * 6);
    let trackers: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(
        &trackers[..6],
        [
            "hbof",
            "hbof_cp",
            "hbof_4n",
            "hbof_2a",
            "dogm",
            "dogm_paper"
        ]
    );
    for r in &rows {
        let (tp, fp, fn_) = (
            num(&h, r, "true_dynamic_cells"),
            num(&h, r, "false_dynamic_cells"),
            num(&h, r, "missed_footprint_cells"),
        );
        if tp + fp > 0.0 && tp > 0.0 {
            let (p, rc) = (tp / (tp + fp), tp / (tp + fn_));
            assert!((num(&h, r, "precision") - p).abs() < 1e-4, "{r:?}");
            assert!((num(&h, r, "recall") - rc).abs() < 1e-4, "{r:?}");
            assert!(
                (num(&h, r, "f1") - 2.0 * p * rc / (p + rc)).abs() < 1e-4,
                "{r:?}"
            );
        }
        let (lo, hi) = (num(&h, r, "nees_mean_lo95"), num(&h, r, "nees_mean_hi95"));
        assert!(lo < 2.0 && 2.0 < hi, "{r:?}");
        assert!(num(&h, r, "cycle_ms") > 0.0 && num(&h, r, "rmse_mps") >= 0.0);
        // Static structure only in the traffic drive; the share is its counts' ratio.
        let (cells, fp) = (
            num(&h, r, "static_structure_cells"),
            num(&h, r, "false_dynamic_static_cells"),
        );
        assert_eq!(cells > 0.0, r[0] == "traffic", "{r:?}");
        if cells > 0.0 {
            let share = num(&h, r, "false_dynamic_static_share");
            assert!((share - fp / cells).abs() < 1e-5, "{r:?}");
        }
        let map = num(&h, r, "map_occ_precision");
        assert!((0.0..=1.0).contains(&map), "{r:?}");
    }
    // Driving through traffic on the moving grid: the parked cars and house fronts stay
    // static for the HBOF (a fraction of a percent of their cells; 0.34 % in the full run),
    // and the DS map keeps its objects where they are.
    let traffic = |t: &str| {
        rows.iter()
            .find(|r| r[0] == "traffic" && r[1] == t)
            .unwrap()
    };
    assert!(num(&h, traffic("hbof"), "false_dynamic_static_share") < 0.02);
    assert!(num(&h, traffic("hbof"), "map_occ_precision") > 0.5);
    // Against what the sensor saw: one row per tracker, each share its counts' ratio; the
    // static layer's DS-DOGM calls less observed structure dynamic than the paper's filter.
    let (th, ts) = csv(&root.join("dynamic_comparison/traffic_scores.csv"));
    let names: Vec<&str> = ts.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(names, &trackers[..6]);
    for r in &ts {
        let observed = num(&th, r, "observed_structure_cell_frames");
        assert!(observed > 1_000.0, "{r:?}");
        let pct = 100.0 * num(&th, r, "static_dynamic_cell_frames") / observed;
        assert!(
            (num(&th, r, "static_dynamic_pct") - pct).abs() < 1e-4,
            "{r:?}"
        );
        let never = num(&th, r, "never_observed_pct");
        assert!((0.0..100.0).contains(&never), "{r:?}");
        let visible = num(&th, r, "visible_footprint_cell_frames");
        assert!(
            visible > 0.0 && visible < num(&th, r, "footprint_cell_frames"),
            "{r:?}"
        );
        let ap = num(&th, r, "average_precision_visible");
        assert!((0.0..=1.0).contains(&ap), "{r:?}");
        assert!(num(&th, r, "movers_detected") <= num(&th, r, "movers_seen"));
    }
    let score = |t: &str, col: &str| num(&th, ts.iter().find(|r| r[0] == t).unwrap(), col);
    assert!(score("dogm", "static_dynamic_pct") < score("dogm_paper", "static_dynamic_pct"));
    // The curves: 20 thresholds per case, tracker and rule, recall falling as τ rises.
    let (ph, pr) = csv(&root.join("dynamic_comparison/precision_recall.csv"));
    assert_eq!(pr.len(), 6 * 6 * 3 * 20);
    let curve: Vec<f64> = pr
        .iter()
        .filter(|r| r[0] == "traffic" && r[1] == "hbof" && r[2] == "configured")
        .map(|r| num(&ph, r, "recall"))
        .collect();
    assert_eq!(curve.len(), 20);
    assert!(curve.windows(2).all(|w| w[1] <= w[0]), "{curve:?}");
    let (oh, objects) = csv(&root.join("dynamic_comparison/objects.csv"));
    assert!(objects
        .iter()
        .any(|r| r[0] == "traffic" && r[2] == "car" && num(&oh, r, "movers_seen") == 3.0));
    let (sh, steps) = csv(&root.join("dynamic_comparison/step_convergence.csv"));
    assert_eq!(steps.len(), 6 * 3);
    assert!(steps
        .iter()
        .all(|r| num(&sh, r, "converged_runs") <= num(&sh, r, "runs")
            && num(&sh, r, "object_converged_runs") <= num(&sh, r, "runs")));
    // The bound: 2.5 s, or a second before a shorter run's end (the 15 m/s car's 2.67 s).
    let within = |object: &str| {
        num(
            &sh,
            steps.iter().find(|r| r[1] == object).unwrap(),
            "within_s",
        )
    };
    assert_eq!((within("step_car"), within("step_car_fast")), (2.5, 1.67));
    // The grid moving by whole cells carries the map exactly; a turning grid aliases.
    let (ah, alias) = csv(&root.join("dynamic_comparison/aliasing.csv"));
    let way = |w: &str| alias.iter().find(|r| r[0] == w).unwrap();
    let aligned = way("axis_aligned_whole_cells");
    assert!(num(&ah, aligned, "cells_compared") > 10_000.0);
    assert_eq!(num(&ah, aligned, "mean_abs_occupancy_error"), 0.0);
    for w in ["rotating_bilinear", "rotating_nearest"] {
        assert!(num(&ah, way(w), "mean_abs_occupancy_error") > 0.0);
        assert!(num(&ah, way(w), "occupied_lost_share") > 0.0);
    }
    let (ch, conv) = csv(&root.join("dynamic_comparison/convergence.csv"));
    let converged = |tracker: &str| -> Vec<f64> {
        conv.iter()
            .filter(|r| r[0] == "step_car" && r[1] == tracker)
            .map(|r| num(&ch, r, "object_converged"))
            .collect()
    };
    let (hb, dg) = (converged("hbof"), converged("dogm"));
    assert_eq!(hb.len(), 2);
    // The table's count is the runs' flags summed.
    for (t, runs) in [("hbof", &hb), ("dogm", &dg)] {
        let r = steps
            .iter()
            .find(|r| r[0] == t && r[1] == "step_car")
            .unwrap();
        assert_eq!(
            num(&sh, r, "object_converged_runs"),
            runs.iter().sum::<f64>()
        );
    }
    let diffs: Vec<f64> = hb.iter().zip(&dg).map(|(a, b)| b - a).collect();
    let c = &entry(reports, "dynamic_comparison").claims[0];
    assert_eq!(
        c.verdict,
        Effect::over_seeds(&diffs, 0.1).verdict(),
        "{}",
        c.measured
    );
    assert_eq!(c.figure, "§5.4");
    // The traffic paragraph's DS-DOGM without its static layer is the CSV's row.
    let traffic = |t: &str| {
        let r = rows
            .iter()
            .find(|r| r[0] == "traffic" && r[1] == t)
            .unwrap();
        (
            num(&h, r, "false_dynamic_static_cells"),
            num(&h, r, "static_structure_cells"),
        )
    };
    let ((fpp, cells), (fp, _)) = (traffic("dogm_paper"), traffic("dogm"));
    let said = format!(
        "the DS-DOGM lists {:.2} % ({fpp} of {cells} cell-frames) ({:.3} × that share with the layer",
        100.0 * fpp / cells,
        fp / fpp
    );
    let notes = entry(reports, "dynamic_comparison").notes.join(" ");
    assert!(notes.contains(&said), "{said}\n{notes}");
    // The paragraph against what the sensor saw states the table's numbers.
    let said = format!(
        "the HBOF calls {:.3} % dynamic, the DS-DOGM {:.3} % ({:.3} % without its static layer)",
        score("hbof", "static_dynamic_pct"),
        score("dogm", "static_dynamic_pct"),
        score("dogm_paper", "static_dynamic_pct")
    );
    assert!(notes.contains(&said), "{said}\n{notes}");
    let said = format!(
        "HBOF {:.3}, DS-DOGM {:.3}; F1",
        score("hbof", "average_precision_visible"),
        score("dogm", "average_precision_visible")
    );
    assert!(notes.contains(&said), "{said}\n{notes}");
}
