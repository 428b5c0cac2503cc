//! End-to-end tests of the `dsgrid` program.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dsgrid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dsgrid"))
        .args(args)
        .output()
        .expect("the dsgrid binary runs")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dsgrid-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(path)
        .display()
        .to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn check_accepts_every_bundled_scenario() {
    let files: Vec<String> = std::fs::read_dir(repo("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .filter(|p| p.ends_with(".ron"))
        .collect();
    assert!(files.len() >= 6);
    let mut args = vec!["check"];
    args.extend(files.iter().map(String::as_str));
    let out = dsgrid(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).matches(": ok").count(),
        files.len()
    );
}

#[test]
fn check_rejects_bad_files_with_a_message_and_no_panic() {
    let dir = temp_dir("check");
    let cases: [(&str, &[u8], &str); 4] = [
        ("empty.ron", b"", "empty file"),
        ("binary.ron", &[0xde, 0xad, 0xbe, 0xef, 0xff], "not a text file"),
        ("syntax.ron", b"Scenario(name: \"x\" duration: 1)", "syntax.ron:1:"),
        (
            "rule.ron",
            b"Scenario(name: \"x\", duration: 1, ego: (trajectory: Stationary((x: 0, y: 0))), sensors: [(name: \"s\", position: (0, 0, 1), rotation_hz: 50)])",
            "sensors[0].rotation_hz",
        ),
    ];
    for (name, bytes, expected) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let out = dsgrid(&["check", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = stderr(&out);
        assert!(err.starts_with("error: "), "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let out = dsgrid(&["check", dir.join("missing.ron").to_str().unwrap()]);
    assert!(stderr(&out).contains("missing.ron: cannot read"));
}

#[test]
fn simulate_writes_clouds_poses_and_truth() {
    let dir = temp_dir("simulate");
    let out = dsgrid(&[
        "simulate",
        &repo("scenarios/step_response.ron"),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let pcds: Vec<_> = std::fs::read_dir(dir.join("pcd")).unwrap().collect();
    assert_eq!(pcds.len(), 45 * 2);
    let cloud = dsgrid_sim::PcdCloud::read(&dir.join("pcd/000010_front_left.pcd")).unwrap();
    assert!(cloud.points.len() > 10_000);
    let poses = std::fs::read_to_string(dir.join("poses.csv")).unwrap();
    assert!(poses.starts_with("frame,time_s,true_x_m,"));
    assert_eq!(poses.lines().count(), 46);
    let movers = std::fs::read_to_string(dir.join("movers.csv")).unwrap();
    let header: Vec<&str> = movers.lines().next().unwrap().split(',').collect();
    assert_eq!(header[8], "vx_mps");
    // The object stands still before t = 0 and moves at 5 m/s after it.
    let vx: Vec<f64> = movers
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(8).unwrap().parse().unwrap())
        .collect();
    assert_eq!(vx[0], 0.0);
    assert_eq!(vx[20], 5.0);
    assert!(!dir.read_dir().unwrap().any(|e| e
        .unwrap()
        .path()
        .extension()
        .is_some_and(|x| x == "tmp")));
    assert!(dir.join("scenario.ron").exists());
}

#[test]
fn reproduce_quick_writes_the_report() {
    let dir = temp_dir("reproduce");
    let out = dsgrid(&[
        "--threads",
        "2",
        "reproduce",
        "--quick",
        "--only",
        "alpha_md,beam_spacing",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("Fig. 2.2") && md.contains("Fig. C.1"), "{md}");
    assert!(dir.join("report.html").exists());
    assert!(
        dir.join("alpha_md/alpha_md.png").exists()
            && dir.join("beam_spacing/beam_spacing.svg").exists()
    );
    let out = dsgrid(&[
        "reproduce",
        "--only",
        "nonsense",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("unknown experiment \"nonsense\""));
    let bad = dir.join("bad.ron");
    std::fs::write(&bad, "(decay: (beta: 2.0))").unwrap();
    let out = dsgrid(&[
        "reproduce",
        "--only",
        "alpha_md",
        "--config",
        bad.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        stderr(&out).contains("decay.beta: expected a value in (0, 1]"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn run_maps_a_small_scenario_end_to_end() {
    let dir = temp_dir("run");
    let out = dsgrid(&[
        "run",
        &repo("tests/data/small_street.ron"),
        "--config",
        &repo("configs/thesis.ron"),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let run = dir.join("small_street");
    for f in [
        "confusion.csv",
        "summary.csv",
        "config.ron",
        "scenario.ron",
        "fig4_3_thesis_truth.png",
        "fig4_3_analytic_truth.svg",
        "run.gif",
        "map_0014.png",
    ] {
        assert!(run.join(f).exists(), "{f} missing");
    }
    let confusion = std::fs::read_to_string(run.join("confusion.csv")).unwrap();
    assert_eq!(confusion.lines().count(), 1 + 15 * 2 * 4);
    let summary = std::fs::read_to_string(run.join("summary.csv")).unwrap();
    // The DS grid found some of the cars (analytic truth OCC read as OCC).
    let ds = summary
        .lines()
        .find(|l| l.starts_with("analytic,ds_mean,"))
        .unwrap();
    let occ_occ: f64 = ds.split(',').nth(2).unwrap().parse().unwrap();
    assert!(occ_occ > 50.0, "{ds}");
    assert!(std::fs::read_to_string(dir.join("report.html"))
        .unwrap()
        .contains("small_street/fig4_3_thesis_truth.png"));
}

#[test]
fn run_tracks_the_movers_of_a_dynamic_scenario() {
    let dir = temp_dir("run_dynamic");
    let out = dsgrid(&[
        "run",
        &repo("tests/data/crossing.ron"),
        "--tracker",
        &repo("configs/pedestrians.ron"),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = std::fs::read_to_string(dir.join("crossing_tracking/tracking.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("frame,time_s,mover,true_vx_mps"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            vec![
                c[1].parse().unwrap(),
                c[4].parse().unwrap(),
                c[6].parse().unwrap(),
            ]
        })
        .collect();
    assert_eq!(rows.len(), 25);
    // The box crosses at vy = 2 m/s: tracked within 0.5 m/s over the last second.
    for r in rows.iter().filter(|r| r[0] >= 1.5) {
        assert!((r[1] - 2.0).abs() < 1e-6);
        assert!((r[2] - 2.0).abs() < 0.5, "t = {}: vy {}", r[0], r[2]);
    }
    assert!(dir.join("crossing_tracking/speed.png").exists());
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("crossing_tracking/speed.png"));
    // A missing tracker file is an error before any work, naming the file.
    let out = dsgrid(&[
        "run",
        &repo("tests/data/crossing.ron"),
        "--tracker",
        "/nonexistent/tracker.ron",
        "--out",
        dir.join("again").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("/nonexistent/tracker.ron"));
    assert!(!dir.join("again").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
