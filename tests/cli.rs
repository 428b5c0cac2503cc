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

/// Messages per topic of a bag.
fn bag_topics(path: &Path) -> std::collections::BTreeMap<String, usize> {
    let bag = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut topics = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bag).unwrap() {
        *topics.entry(m.unwrap().channel.topic.clone()).or_default() += 1;
    }
    topics
}

/// The number printed right after `key` in `text`.
fn number_after(text: &str, key: &str) -> f64 {
    let at = text.find(key).unwrap_or_else(|| panic!("{key} in {text}")) + key.len();
    text[at..]
        .split(|c: char| c != '.' && c != '-' && !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|e| panic!("{key} in {text}: {e}"))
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
    assert_eq!(confusion.lines().count(), 1 + 15 * 2 * 5);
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
    // The maps users take away: map_server pairs and NumPy arrays per algorithm.
    for algo in ["ds_mean", "ds_per_point", "zdiff", "log_odds", "octomap"] {
        for suffix in [".pgm", ".yaml", "_occupancy.npy"] {
            let f = dir.join(format!("small_street/maps/{algo}{suffix}"));
            assert!(f.is_file(), "{}", f.display());
        }
    }
    let npy = std::fs::read(dir.join("small_street/maps/ds_mean_masses.npy")).unwrap();
    assert_eq!(&npy[..8], b"\x93NUMPY\x01\x00");
}

/// With `grid.follow_vehicle` the mapping comparison runs on the window: its maps have the
/// window's size, wherever the scene reaches.
#[test]
fn run_maps_on_a_grid_that_follows_the_vehicle() {
    let dir = temp_dir("run_follow");
    let config = dir.with_extension("ron");
    std::fs::write(
        &config,
        "PipelineConfig(grid: (size_x: 12.0, size_y: 8.0, center_x: 5.0, follow_vehicle: true))",
    )
    .unwrap();
    let out = dsgrid(&[
        "run",
        &repo("tests/data/small_street.ron"),
        "--config",
        config.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let yaml = std::fs::read_to_string(dir.join("small_street/maps/octomap.yaml")).unwrap();
    let pgm = std::fs::read(dir.join("small_street/maps/octomap.pgm")).unwrap();
    assert!(pgm.starts_with(b"P5\n120 80\n"), "{:?}", &pgm[..16]);
    // The window at the last frame: 5 m ahead of the vehicle, which has driven 4.5 m.
    let origin = yaml.lines().find(|l| l.starts_with("origin:")).unwrap();
    let x: f64 = origin
        .trim_start_matches("origin: [")
        .split(',')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!((x - (4.5 + 5.0 - 6.0)).abs() < 0.5, "{origin}");
    let summary = std::fs::read_to_string(dir.join("small_street/summary.csv")).unwrap();
    assert!(summary.lines().count() > 1, "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&config);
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
        "--bag",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    // The run's bag: clouds and poses per frame, four maps once a second and at the end, the
    // tracker's markers per frame (scripts/check_run_bag.py checks the contents in CI).
    let topics = bag_topics(&dir.join("bag/run.mcap"));
    let bag = std::fs::read(dir.join("bag/run.mcap")).unwrap();
    for (topic, n) in [
        ("/tf", 25),
        ("/map/ds_mean", 4),
        ("/map/log_odds", 4),
        ("/cells", 4),
        ("/tracking/velocities", 25),
        ("/tracking/clusters", 25),
        ("/tracking/cells", 4),
    ] {
        assert_eq!(topics.get(topic), Some(&n), "{topic}: {topics:?}");
    }
    // The cell layers are clouds in the map frame at 5 cm, at the last frame too.
    let cells = dsgrid_formats::bag::read_clouds(&bag, "/tracking/cells").unwrap();
    assert_eq!(cells.len(), 4);
    assert!(cells.iter().all(|c| c.frame_id == "map"
        && !c.points.is_empty()
        && c.points.iter().all(|p| p.xyz[2] == 0.05)));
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

/// A small valid scenario with `edit` applied (`from` → `to` pairs).
fn scene(edits: &[(&str, &str)]) -> String {
    let mut s = String::from(
        r#"Scenario(
    name: "hostile",
    duration: 1.0,
    world: (objects: [(name: "b", shape: Box(center: (10, 0, 0.5), half_extents: (0.5, 0.5, 0.5)))]),
    movers: [],
    ego: (trajectory: Stationary((x: 0, y: 0))),
    sensors: [(name: "s", position: (1.2, 0.7, 1.9))],
)"#,
    );
    for (from, to) in edits {
        assert!(s.contains(from), "{from}");
        s = s.replacen(from, to, 1);
    }
    s
}

fn no_temporary_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return found;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            found.extend(no_temporary_files(&p));
        } else if p.to_string_lossy().contains(".tmp") {
            found.push(p);
        }
    }
    found
}

/// Issue 10: hostile inputs give one clear message and exit 1 — no panic, no hang, no
/// allocation until the machine dies.
#[test]
fn hostile_inputs_get_a_clear_error() {
    let dir = temp_dir("hostile");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let far = write(
        "far.ron",
        &scene(&[("center: (10, 0, 0.5)", "center: (99999, 0, 0.5)")]),
    );
    let day = write("day.ron", &scene(&[("duration: 1.0", "duration: 86400")]));
    let dotdot = write("dotdot.ron", &scene(&[("\"hostile\"", "\"../x\"")]));
    let slash = write("slash.ron", &scene(&[("name: \"s\"", "name: \"a/b\"")]));
    let bom = write("bom.ron", &format!("\u{feff}{}", scene(&[])));
    let big = write("big.ron", "(grid: (size_x: 2000, size_y: 2000))");
    let fine = write("fine.ron", "(grid: (resolution: 0.001))");
    let movers = repo("scenarios/step_response.ron");
    let fifo = dir.join("fifo");
    let made_fifo = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    let out = |n: &str| dir.join(n).display().to_string();
    let mut cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["run".into(), far, "--out".into(), out("far")],
            "the mapping grids would need",
        ),
        (
            vec!["simulate".into(), day, "--out".into(), out("day")],
            "the simulation output would need",
        ),
        (
            vec![
                "run".into(),
                movers.clone(),
                "--tracker".into(),
                big,
                "--out".into(),
                out("big"),
            ],
            "the tracker would need",
        ),
        (
            vec![
                "run".into(),
                movers,
                "--config".into(),
                fine,
                "--out".into(),
                out("fine"),
            ],
            "grid.resolution: expected a cell edge in [0.01, 10] m, found 0.001",
        ),
        (
            // `run` names its output folder after the scenario: `../x` would write
            // beside --out.
            vec!["run".into(), dotdot, "--out".into(), out("dotdot")],
            "name: expected a name that does not start with '.'",
        ),
        (
            vec!["check".into(), slash],
            "sensors[0].name: expected only letters",
        ),
        (
            vec!["check".into(), "/dev/zero".into()],
            "/dev/zero: expected a regular file, found a device",
        ),
        (
            vec![
                "--threads".into(),
                "100000".into(),
                "check".into(),
                bom.clone(),
            ],
            "--threads: expected 1..=",
        ),
        (
            vec![
                "--max-memory".into(),
                "1K".into(),
                "run".into(),
                bom.clone(),
                "--out".into(),
                out("tiny"),
            ],
            "over the budget of 1.0 KiB; change the input or raise --max-memory",
        ),
        (
            vec![
                "--max-input".into(),
                "100".into(),
                "check".into(),
                bom.clone(),
            ],
            "over the input cap of 100 B",
        ),
    ];
    if made_fifo {
        cases.push((
            vec!["check".into(), fifo.display().to_string()],
            "expected a regular file, found a FIFO",
        ));
    }
    for (args, expect) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let started = std::time::Instant::now();
        let o = dsgrid(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(
            e.contains(expect) && !e.contains("panicked"),
            "{args:?}: {e}"
        );
        assert!(
            started.elapsed().as_secs() < 30,
            "{args:?} took {:?}",
            started.elapsed()
        );
    }
    // A BOM is not an error.
    let o = dsgrid(&["check", &bom]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Usage errors exit 2 (README, "Command line").
    assert_eq!(dsgrid(&["bogus"]).status.code(), Some(2));
    assert!(!dir.join("x").exists(), "a name wrote outside --out");
}

/// Issue 10: an output folder holding an earlier run is refused unless --force, which
/// replaces that run; a folder that is not dsgrid's is refused even with --force; stale
/// temporary files of a killed run are removed.
#[test]
fn output_folders_are_claimed() {
    let dir = temp_dir("claim");
    let file = dir.join("s.ron");
    std::fs::write(&file, scene(&[("duration: 1.0", "duration: 0.3")])).unwrap();
    let file = file.display().to_string();
    let out = dir.join("out");
    let o = out.display().to_string();
    assert!(dsgrid(&["simulate", &file, "--out", &o]).status.success());
    let manifest = std::fs::read_to_string(out.join("dsgrid-manifest.txt")).unwrap();
    assert!(
        manifest.contains("simulate: 6 files") && manifest.contains("pcd/000002_s.pcd"),
        "{manifest}"
    );
    let again = dsgrid(&["simulate", &file, "--out", &o]);
    assert_eq!(again.status.code(), Some(1));
    assert!(
        stderr(&again).contains("holds an earlier run (dsgrid"),
        "{}",
        stderr(&again)
    );
    // A stale temporary file of a process that cannot exist, and a stale cloud of a longer run.
    std::fs::write(out.join("pcd/000009_s.4294967295-0.tmp.pcd"), b"x").unwrap();
    std::fs::write(out.join("pcd/000009_s.pcd"), b"x").unwrap();
    let forced = dsgrid(&["simulate", &file, "--out", &o, "--force"]);
    assert!(forced.status.success(), "{}", stderr(&forced));
    let pcds = std::fs::read_dir(out.join("pcd")).unwrap().count();
    assert_eq!(pcds, 3, "only this run's clouds are left");
    let foreign = dir.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), b"keep me").unwrap();
    let f = dsgrid(&[
        "simulate",
        &file,
        "--out",
        foreign.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(f.status.code(), Some(1));
    assert!(
        stderr(&f).contains("not a dsgrid output folder"),
        "{}",
        stderr(&f)
    );
    assert!(foreign.join("thesis.tex").exists());
}

/// Issue 10: SIGINT removes the run's temporary files and exits 130.
#[test]
fn an_interrupted_run_leaves_no_temporary_files() {
    let dir = temp_dir("sigint");
    let file = dir.join("long.ron");
    std::fs::write(&file, scene(&[("duration: 1.0", "duration: 600")])).unwrap();
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dsgrid"))
        .args([
            "simulate",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until it writes clouds, then interrupt it.
    let started = std::time::Instant::now();
    while std::fs::read_dir(out.join("pcd")).map_or(0, |d| d.count()) < 3 {
        assert!(started.elapsed().as_secs() < 60, "no clouds written");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert_eq!(no_temporary_files(&out), Vec::<PathBuf>::new());
    assert!(
        !out.join("poses.csv").exists(),
        "no partial poses.csv under its final name"
    );
}

/// Issue 10: a run shorter than one second writes no NaN into its report.
#[test]
fn a_run_shorter_than_a_second_reports_no_nan() {
    let dir = temp_dir("short");
    let text = std::fs::read_to_string(repo("scenarios/step_response.ron"))
        .unwrap()
        .replace("duration: 4.5", "duration: 0.5");
    assert!(text.contains("duration: 0.5"));
    let file = dir.join("short.ron");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let o = dsgrid(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(!report.contains("NaN"), "{report}");
    assert!(
        report.contains("the run ends within its first second"),
        "{report}"
    );
}

/// Issue 13: `run` on a recording: a simulated capture with its poses is mapped; a missing
/// capture or a foreign file is an error naming it.
#[test]
fn run_maps_a_recording_and_names_a_bad_capture() {
    let dir = temp_dir("recording");
    let scenario = dir.join("s.ron");
    std::fs::write(&scenario, scene(&[])).unwrap();
    let sim = dir.join("sim");
    let o = dsgrid(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--out",
        sim.to_str().unwrap(),
        "--format",
        "pcap",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The true poses as TUM: the scene's ego stands at the origin, level.
    std::fs::write(
        sim.join("poses.tum"),
        "1767225600.0 0 0 0 0 0 0 1\n1767225700.0 0 0 0 0 0 0 1\n",
    )
    .unwrap();
    let sensors = |pcap: &str| {
        format!(
            "Recording(name: \"r\", sensors: [(name: \"s\", pcap: \"{pcap}\", position: (1.2, 0.7, 1.9))], poses: Tum(\"poses.tum\"))"
        )
    };
    let rec = sim.join("r.ron");
    std::fs::write(&rec, sensors("pcap/s.pcap")).unwrap();
    let out = dir.join("out");
    let o = dsgrid(&["run", rec.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    // Ten revolutions, and perhaps a tail of the last cycle's returns cut past the front.
    assert!(
        text.contains("revolutions fused: 10\n") || text.contains("revolutions fused: 11\n"),
        "{text}"
    );
    assert!(out.join("map.pgm").is_file() && out.join("report.md").is_file());
    // Per revolution its ground returns and cells by state, in the CSV and the report.
    let csv = std::fs::read_to_string(out.join("revolutions.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let fused = text
        .lines()
        .find_map(|l| l.strip_prefix("revolutions fused: "))
        .unwrap();
    assert_eq!(rows.len().to_string(), fused);
    // The trajectory the map was made with: one TUM pose per fused revolution, here the
    // origin the poses give.
    let tum = std::fs::read_to_string(out.join("poses.tum")).unwrap();
    let poses: Vec<&str> = tum.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(poses.len().to_string(), fused, "{tum}");
    assert!(
        poses.iter().all(|l| l.ends_with(
            " 0.000000 0.000000 0.000000 0.000000000 0.000000000 0.000000000 1.000000000"
        )),
        "{tum}"
    );
    // The scene is open ground: whole revolutions' returns are nearly all ground (a tail
    // past the front may hold few).
    let n = |r: &Vec<&str>, k: usize| r[k].parse::<usize>().unwrap();
    assert!(n(&rows[0], 2) > 10_000, "{csv}");
    assert!(rows.iter().all(|r| n(r, 3) * 10 >= n(r, 2) * 9), "{csv}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Revolutions") && report.contains("ground returns per revolution"));
    // The recording default sweeps free space: more empty cells than the thesis model.
    let empty = |o: &std::process::Output| -> usize {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .find_map(|l| l.strip_prefix("empty cells: ").map(|v| v.parse().unwrap()))
            .unwrap()
    };
    let thesis = dir.join("thesis");
    let t = dsgrid(&[
        "run",
        rec.to_str().unwrap(),
        "--config",
        &repo("configs/thesis.ron"),
        "--out",
        thesis.to_str().unwrap(),
    ]);
    assert!(t.status.success(), "{}", stderr(&t));
    assert!(empty(&o) > 2 * empty(&t), "{} vs {}", empty(&o), empty(&t));
    // The capture is read from its file as it goes, never held: under an input cap far
    // below its size (which the small files read whole still meet) the map is the same.
    let pcap_bytes = std::fs::metadata(sim.join("pcap/s.pcap")).unwrap().len();
    assert!(pcap_bytes > 500_000, "{pcap_bytes}");
    let capped = dir.join("capped");
    let c = dsgrid(&[
        "--max-input",
        "100000",
        "run",
        rec.to_str().unwrap(),
        "--out",
        capped.to_str().unwrap(),
    ]);
    assert!(c.status.success(), "{}", stderr(&c));
    assert_eq!(
        std::fs::read(capped.join("map.pgm")).unwrap(),
        std::fs::read(out.join("map.pgm")).unwrap()
    );
    // Poses a year after the capture, or a capture with no packet: refused, saying why no
    // revolution was fused (was an empty map and exit 0).
    let refused = |rec: &std::path::Path| {
        let o = dsgrid(&[
            "run",
            rec.to_str().unwrap(),
            "--out",
            dir.join("refused").to_str().unwrap(),
            "--force",
        ]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        stderr(&o)
    };
    let year = 365.0 * 86_400.0;
    std::fs::write(
        sim.join("late.tum"),
        format!(
            "{} 0 0 0 0 0 0 1\n{} 0 0 0 0 0 0 1\n",
            1767225600.0 + year,
            1767225700.0 + year
        ),
    )
    .unwrap();
    let late = sim.join("late.ron");
    std::fs::write(
        &late,
        sensors("pcap/s.pcap").replace("poses.tum", "late.tum"),
    )
    .unwrap();
    let e = refused(&late);
    assert!(
        e.contains("late.ron")
            && e.contains("no revolution to fuse")
            && e.contains("the poses span 1798761600.000 to 1798761700.000 s")
            && e.contains("the poses begin 365.0 days after the last revolution"),
        "{e}"
    );
    // A pcap of its global header alone.
    let header = std::fs::read(sim.join("pcap/s.pcap")).unwrap()[..24].to_vec();
    std::fs::write(sim.join("empty.pcap"), header).unwrap();
    let empty_rec = sim.join("empty.ron");
    std::fs::write(&empty_rec, sensors("empty.pcap")).unwrap();
    let e = refused(&empty_rec);
    assert!(
        e.contains("empty.ron") && e.contains("no revolution to fuse") && e.contains("empty.pcap"),
        "{e}"
    );
    // A capture that is a directory or a FIFO: refused before it is opened (a FIFO would
    // block), naming the file.
    std::fs::create_dir_all(sim.join("folder.pcap")).unwrap();
    let mut not_files = vec!["folder.pcap"];
    #[cfg(unix)]
    {
        let fifo = sim.join("fifo.pcap");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            not_files.push("fifo.pcap");
        }
    }
    for name in not_files {
        std::fs::write(&rec, sensors(name)).unwrap();
        let o = dsgrid(&[
            "run",
            rec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
        ]);
        assert_eq!(o.status.code(), Some(1), "{name}");
        let e = stderr(&o);
        assert!(
            e.contains(name) && e.contains("expected a regular file"),
            "{e}"
        );
    }
    // A capture that is not there, or not a pcap.
    std::fs::write(&rec, sensors("pcap/missing.pcap")).unwrap();
    let e = refused(&rec);
    assert!(e.contains("missing.pcap"), "{e}");
    std::fs::write(sim.join("fake.pcap"), "not a capture at all, just text").unwrap();
    std::fs::write(&rec, sensors("fake.pcap")).unwrap();
    let e = refused(&rec);
    assert!(
        e.contains("fake.pcap") && e.contains("not a pcap capture"),
        "{e}"
    );
    // A declared model that both the product id and the timing contradict: refused with
    // both; forced, obeyed with a warning on stderr and the reason in the report.
    let declared = |model: &str| {
        format!(
            "Recording(name: \"r\", sensors: [(name: \"s\", pcap: \"pcap/s.pcap\", model: {model}, position: (1.2, 0.7, 1.9))], poses: Tum(\"poses.tum\"))"
        )
    };
    std::fs::write(&rec, declared("\"HDL-32E\"")).unwrap();
    let e = refused(&rec);
    assert!(
        e.contains("s.pcap")
            && e.contains("model: declares HDL-32E")
            && e.contains("product id 0x22 is the VLP-16's")
            && e.contains("the VLP-16's period")
            && e.contains("Force(\"HDL-32E\")"),
        "{e}"
    );
    std::fs::write(&rec, declared("Force(\"HDL-32E\")")).unwrap();
    let forced = dir.join("forced");
    let o = dsgrid(&[
        "run",
        rec.to_str().unwrap(),
        "--out",
        forced.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("warning: ") && e.contains("read as HDL-32E"),
        "{e}"
    );
    let report = std::fs::read_to_string(forced.join("report.md")).unwrap();
    assert!(report.contains("forced by model: Force(..)"), "{report}");
    std::fs::write(&rec, declared("Forse(\"HDL-32E\")")).unwrap();
    let e = refused(&rec);
    assert!(e.contains("Force(\"…\")"), "{e}");
}

/// `tests/data/SCENARIO.ron` simulated into `dir/sim` as pcaps and a bag, and the recording
/// file `dir/sim/r.ron` that reads them back (the bundled two-sensor rig, the bag's /tf as
/// poses).
fn recorded(dir: &std::path::Path, scenario: &str) -> std::path::PathBuf {
    let sim = dir.join("sim");
    let o = dsgrid(&[
        "simulate",
        &repo(&format!("tests/data/{scenario}.ron")),
        "--out",
        sim.to_str().unwrap(),
        "--format",
        "pcap,mcap",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rec = sim.join("r.ron");
    std::fs::write(
        &rec,
        format!("Recording(name: \"{scenario}\", sensors: [\
         (name: \"front_left\", pcap: \"pcap/front_left.pcap\", position: (1.2, 0.7, 1.9), pitch: 4, yaw: 20),\
         (name: \"front_right\", pcap: \"pcap/front_right.pcap\", position: (1.2, -0.7, 1.9), pitch: 4, yaw: -20)],\
         poses: Bag(file: \"bag/simulation.mcap\", topic: \"/tf\"))"),
    )
    .unwrap();
    rec
}

/// Issue 28: on a recording, a pipeline config whose grid follows the vehicle maps a window
/// that ends centred ahead of the last pose (not the poses' extent), and a tracker config
/// whose grid follows tracks the walker that the same grid left in place never sees.
#[test]
fn run_follows_the_vehicle_on_a_recording() {
    let dir = temp_dir("recording_follow");
    let rec = recorded(&dir, "small_street");
    // The walker crosses at x = 12 m; the vehicle drives from x = 0 to 4.5 m.
    let window = "size_x: 8.0, size_y: 10.0, center_x: 7.5";
    let run = |name: &str, follow: bool| {
        let config = dir.join(format!("{name}_config.ron"));
        let tracker = dir.join(format!("{name}_tracker.ron"));
        std::fs::write(
            &config,
            format!("PipelineConfig(grid: ({window}, follow_vehicle: {follow}))"),
        )
        .unwrap();
        std::fs::write(
            &tracker,
            // Labelled by moving mass alone: the window, not the rule, is under test.
            format!("TrackingConfig(hbof: (particles: 30000), label: (min_mahalanobis: 0.0, min_speed_mps: 0.0), grid: ({window}, follow_vehicle: {follow}))"),
        )
        .unwrap();
        let out = dir.join(name);
        let o = dsgrid(&[
            "run",
            rec.to_str().unwrap(),
            "--config",
            config.to_str().unwrap(),
            "--tracker",
            tracker.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        out
    };
    let origin = |out: &std::path::Path| -> (f64, f64, String) {
        let yaml = std::fs::read_to_string(out.join("map.yaml")).unwrap();
        let line = yaml.lines().find(|l| l.starts_with("origin:")).unwrap();
        let v: Vec<f64> = line
            .trim_start_matches("origin:")
            .trim()
            .trim_matches(['[', ']'])
            .split(',')
            .map(|x| x.trim().parse().unwrap())
            .collect();
        let pgm = std::fs::read(out.join("map.pgm")).unwrap();
        let size = String::from_utf8_lossy(&pgm[..16])
            .lines()
            .nth(1)
            .unwrap()
            .to_string();
        (v[0], v[1], size)
    };
    // Frames with a cluster of at least 5 cells within 1 m of the walker, which starts at
    // (12, 4) at the recording's start (1767225600 s) and walks in −y at 1 m/s.
    let walker_frames = |out: &std::path::Path| -> usize {
        let csv = std::fs::read_to_string(out.join("tracking.csv")).unwrap_or_default();
        csv.lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .filter(|r| {
                let y = 4.0 - (r[1] - 1_767_225_600.0);
                (r[3] - 12.0).hypot(r[4] - y) < 1.0 && r[7] >= 5.0
            })
            .map(|r| r[0] as usize)
            .collect::<std::collections::BTreeSet<_>>()
            .len()
    };
    let moved = run("follow", true);
    let (x, y, size) = origin(&moved);
    assert_eq!(size, "80 100", "an 8 m × 10 m window at 0.1 m");
    // The last pose is at x ≈ 4.5 m: the window's centre 7.5 m ahead of it, within a frame.
    assert!(
        (x + 4.0 - 12.0).abs() < 0.45 && (y + 5.0).abs() < 0.15,
        "{x}, {y}"
    );
    let fixed = run("fixed", false);
    let (x0, _, size0) = origin(&fixed);
    assert_ne!(
        size0, size,
        "left in place the map covers the poses' extent"
    );
    assert!(x0 < -30.0, "{x0}");
    let (seen, missed) = (walker_frames(&moved), walker_frames(&fixed));
    assert!(
        seen >= 2 && missed == 0,
        "walker in {seen} frames following, {missed} fixed"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 13: a recording is tracked and written as a bag like a scenario: the crossing box
/// of tests/data/crossing.ron, recorded as pcaps with the bag's /tf as poses, is found as a
/// cluster moving at its 2 m/s.
#[test]
fn run_tracks_a_recording_and_writes_its_bag() {
    let dir = temp_dir("recording_tracked");
    let rec = recorded(&dir, "crossing");
    let out = dir.join("out");
    let o = dsgrid(&[
        "run",
        rec.to_str().unwrap(),
        "--tracker",
        &repo("configs/pedestrians.ron"),
        "--out",
        out.to_str().unwrap(),
        "--bag",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("tracking.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("frame,time_s,cluster,x_m,y_m,vx_mps,vy_mps,cells,dynamic_mass")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let t_end = rows.iter().map(|r| r[1]).fold(f64::MIN, f64::max);
    // In the last second, the biggest cluster of each frame is the box at x ≈ 8 m moving
    // at vy ≈ 2 m/s.
    let mut frames = 0;
    for k in rows
        .iter()
        .filter(|r| r[1] > t_end - 1.0)
        .map(|r| r[0] as usize)
        .collect::<std::collections::BTreeSet<_>>()
    {
        let biggest = rows
            .iter()
            .filter(|r| r[0] as usize == k)
            .max_by(|a, b| a[8].total_cmp(&b[8]))
            .unwrap();
        assert!((biggest[3] - 8.0).abs() < 0.6, "frame {k}: {biggest:?}");
        assert!(
            (biggest[6] - 2.0).abs() < 0.5 && biggest[5].abs() < 0.5,
            "frame {k}: {biggest:?}"
        );
        frames += 1;
    }
    assert!(
        frames >= 9,
        "{frames} frames with clusters in the last second"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("tracking.csv"), "{report}");
    // The bag: the recorded clouds and poses, the DS map and the tracker's markers.
    let topics = bag_topics(&out.join("bag/run.mcap"));
    let frames = topics["/tf"];
    assert!((24..=26).contains(&frames), "{topics:?}");
    for (topic, n) in [
        ("/front_left/points", frames),
        ("/map/ds", 4),
        ("/cells", 4),
        ("/tracking/velocities", frames),
        ("/tracking/clusters", frames),
    ] {
        assert_eq!(topics.get(topic), Some(&n), "{topic}: {topics:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 14: `calibrate` recovers the bundled rig's relative mount from the calibration
/// scene and writes paste-able mounts; a scene without a wall is an error naming it.
#[test]
fn calibrate_recovers_the_rig_and_names_a_missing_wall() {
    let dir = temp_dir("calibrate");
    let out = dir.join("cal");
    let o = dsgrid(&[
        "calibrate",
        &repo("scenarios/calibration.ron"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(number_after(&text, "rotation error ") < 0.1, "{text}");
    assert!(number_after(&text, "translation error ") < 2.0, "{text}");
    let mounts = std::fs::read_to_string(out.join("mounts.ron")).unwrap();
    // The relative yaw (20° each way) to within 0.05°: the sensors' range biases and
    // repeating errors tilt each plane by a few hundredths.
    let right = mounts
        .lines()
        .find(|l| l.contains("front_right"))
        .unwrap_or("");
    assert!(
        mounts.contains("(name: \"front_left\", position: (")
            && (number_after(right, "yaw: ") + 20.0).abs() < 0.05,
        "{mounts}"
    );
    let planes = std::fs::read_to_string(out.join("planes.csv")).unwrap();
    assert_eq!(planes.lines().count(), 5, "{planes}");
    // Without the wall.
    let scene = dir.join("no_wall.ron");
    let text = std::fs::read_to_string(repo("scenarios/calibration.ron")).unwrap();
    let start = text.find("objects: [").unwrap();
    let end = start + text[start..].find("],").unwrap() + 2;
    std::fs::write(
        &scene,
        format!("{}objects: [],{}", &text[..start], &text[end..]),
    )
    .unwrap();
    let o = dsgrid(&["calibrate", scene.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("no_wall.ron")
            && e.contains("front_left")
            && e.contains("a wall must be in view"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 14: `run --poses` maps with the true, estimated or odometry poses and says how far
/// they are from the truth; an unknown source is refused before any work.
#[test]
fn run_maps_with_odometry_poses() {
    let dir = temp_dir("poses");
    let scenario = dir.join("drive.ron");
    let text = std::fs::read_to_string(repo("scenarios/urban_static.ron")).unwrap();
    std::fs::write(&scenario, text.replace("duration: 60.0", "duration: 3.0")).unwrap();
    let out = dir.join("odometry");
    let o = dsgrid(&[
        "run",
        scenario.to_str().unwrap(),
        "--poses",
        "odometry",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let rms = number_after(
        &text,
        "poses (odometry): RMS position error against the truth, m: ",
    );
    // 3 s of driving (6.9 m) tracked above the ground (measured 0.13 m RMS).
    assert!(rms < 0.25, "{rms}");
    let o = dsgrid(&[
        "run",
        scenario.to_str().unwrap(),
        "--poses",
        "gps",
        "--out",
        dir.join("gps").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--poses: expected truth, estimate or odometry, found \"gps\""));
    assert!(!dir.join("gps").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 14: `calibrate` on a recording — the calibration scene captured as two pcaps —
/// gives the same relative mount as on the scenario.
#[test]
fn calibrate_reads_a_recording() {
    let dir = temp_dir("calibrate_recording");
    let sim = dir.join("sim");
    let o = dsgrid(&[
        "simulate",
        &repo("scenarios/calibration.ron"),
        "--out",
        sim.to_str().unwrap(),
        "--format",
        "pcap",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(
        sim.join("poses.tum"),
        "1767225600.0 0 0 0 0 0 0 1\n1767225700.0 0 0 0 0 0 0 1\n",
    )
    .unwrap();
    let rec = sim.join("r.ron");
    std::fs::write(
        &rec,
        "Recording(name: \"cal\", sensors: [\
         (name: \"front_left\", pcap: \"pcap/front_left.pcap\", position: (1.2, 0.7, 1.9), pitch: 4, yaw: 20),\
         (name: \"front_right\", pcap: \"pcap/front_right.pcap\", position: (1.2, -0.7, 1.9), pitch: 4, yaw: -20)],\
         poses: Tum(\"poses.tum\"))",
    )
    .unwrap();
    let o = dsgrid(&["calibrate", rec.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let rot = number_after(&text, "rotation error ");
    let tr = number_after(&text, "translation error ");
    // 2 mm distances and 0.01° azimuths: as on the scenario, to a tenth of a degree and cm.
    assert!(rot < 0.1 && tr < 1.0, "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 30: every bad input of the list gets a message that names the field or argument,
/// the value and the limit or what to do — and no parser jargon that blames the wrong
/// thing.
#[test]
fn bad_inputs_get_messages_that_name_field_value_and_limit() {
    let dir = temp_dir("messages");
    let scenario = std::fs::read_to_string(repo("scenarios/pedestrians.ron")).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let out = dir.join("out").display().to_string();
    let a_file = write("a_file", "not a folder");
    let nan_fit = write(
        "nan_fit.ron",
        "(ground: (method: Ransac, ransac: (fit_max_height: NaN)))",
    );
    let late = write(
        "late.ron",
        &scenario.replace("seed: 4,", "seed: 4, start_time: 1000000,"),
    );
    let reversal = write(
        "reversal.ron",
        &scenario.replace(
            "points: [(x: 6, y: -4), (x: 6, y: 6)], speed: 0.75",
            "points: [(x: 6, y: -4), (x: 6, y: 6), (x: 6, y: -2)], speed: 0.75, turn_radius: 1",
        ),
    );
    let fraction = write("fraction.ron", &scenario.replace("seed: 4,", "seed: 7.5,"));
    let negative_zero = write(
        "negative_zero.ron",
        &scenario.replace("seed: 4,", "seed: -0.0,"),
    );
    let beyond_f32 = write(
        "beyond_f32.ron",
        &scenario.replace(
            "radius: 0.25, height: 1.75),\n            trajectory: Waypoints(points: [(x: 6,",
            "radius: 1e308, height: 1.75),\n            trajectory: Waypoints(points: [(x: 6,",
        ),
    );
    let unclosed = write(
        "unclosed.ron",
        &scenario.replace("name: \"Front\",", "name: \"Front,"),
    );
    let open_line = unclosed_line(&std::fs::read_to_string(&unclosed).unwrap());
    let empty = write(
        "empty_scene.ron",
        &std::fs::read_to_string(repo("scenarios/urban_static.ron")).unwrap(),
    );
    let ped = repo("scenarios/pedestrians.ron");
    // fit-errors' arguments are checked before the captures are read: any folder serves.
    let real_dir = dir.display().to_string();
    let calibration = repo("sweeps/calibration.ron");
    let huge_tracker = write(
        "huge_tracker.ron",
        "(grid: (resolution: 0.01, size_x: 2000, size_y: 2000))",
    );
    let coarse_tracker = write(
        "coarse_tracker.ron",
        "(grid: (resolution: 10, size_x: 0.01, size_y: 0.01))",
    );
    let tracker = repo("configs/pedestrians.ron");
    let following = write(
        "following.ron",
        "PipelineConfig(grid: (follow_vehicle: true))",
    );
    let cases: Vec<(Vec<&str>, Vec<String>)> = vec![
        (
            vec!["reproduce", "--config", &following, "--out", &out],
            vec![
                "following.ron".into(),
                "grid.follow_vehicle".into(),
                "dsgrid run".into(),
            ],
        ),
        (
            vec!["run", &ped, "--config", &nan_fit, "--out", &out],
            vec![
                "ground.ransac.fit_max_height".into(),
                "NaN".into(),
                "(0, 10] m".into(),
            ],
        ),
        (
            vec!["run", &empty, "--tracker", &tracker, "--out", &out],
            vec![
                "--tracker".into(),
                "has no movers".into(),
                "drop --tracker".into(),
            ],
        ),
        (
            vec!["check", &late],
            vec!["start_time".into(), "1000000".into(), "±86400 s".into()],
        ),
        (
            vec!["check", &reversal],
            vec![
                "turn_radius".into(),
                "180°".into(),
                "no arc of any radius".into(),
            ],
        ),
        (
            vec!["run", &ped, "--out", "/dev/null"],
            vec!["/dev/null".into(), "not a folder".into()],
        ),
        (
            vec!["run", &ped, "--out", &a_file],
            vec!["a_file".into(), "not a folder (it is a file)".into()],
        ),
        (
            vec!["check", &fraction],
            vec!["fraction.ron:".into(), "whole number".into()],
        ),
        (
            vec!["check", &negative_zero],
            vec!["negative_zero.ron:".into(), "whole number".into()],
        ),
        (
            vec!["check", &beyond_f32],
            vec!["radius".into(), "single precision".into(), "1e308".into()],
        ),
        (
            vec!["--threads", "-1", "check", &ped],
            vec!["--threads".into(), "-1".into(), "in 1..=".into()],
        ),
        (
            vec!["run", &ped, "--tracker", &huge_tracker, "--out", &out],
            vec![
                "huge_tracker.ron: its grid and hbof.particles".into(),
                "over the budget".into(),
            ],
        ),
        (
            vec!["run", &ped, "--tracker", &coarse_tracker, "--out", &out],
            vec!["grid.size_x: expected an extent of at least one cell (resolution = 10 m)".into()],
        ),
        (
            vec!["--threads", "18446744073709551615", "check", &ped],
            vec![
                "--threads: expected 1..=".into(),
                "found 18446744073709551615".into(),
            ],
        ),
        (
            vec!["sweep", &calibration, "--shard", "-1/2", "--out", &a_file],
            vec!["--shard: expected K/N with 0 ≤ K < N".into(), "-1/2".into()],
        ),
        (
            vec!["fit-errors", "--real", &real_dir, "--range-noise-std", "-1"],
            vec!["sensors[0].range_noise_std: expected a noise in [0, 1] m, found -1".into()],
        ),
        (
            vec!["fit-errors", "--real", &real_dir, "--set", "gain_range_m: "],
            vec!["--set \"gain_range_m: \": column 14".into()],
        ),
        (
            vec![
                "fit-errors",
                "--real",
                &real_dir,
                "--set",
                "gain_range_m: 45)], x: (",
            ],
            vec!["--set".into(), "column 18".into(), "trailing".into()],
        ),
        (
            vec!["fit-errors", "--real", &real_dir, "--set", "bogus: 1"],
            vec!["--set".into(), "bogus".into(), "gain_range_m".into()],
        ),
        (vec!["check", ""], vec!["an empty path".into()]),
        (
            vec!["run", &ped, "--out", ""],
            vec!["--out".into(), "an empty path".into()],
        ),
        (
            vec!["check", &unclosed],
            vec![
                format!("unclosed.ron:{open_line}:"),
                "not closed on its line".into(),
            ],
        ),
    ];
    for (args, expected) in cases {
        let o = dsgrid(&args);
        let e = stderr(&o);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(!e.contains("panicked"), "{args:?}: {e}");
        for want in &expected {
            assert!(e.contains(want.as_str()), "{args:?}: {want:?} not in {e}");
        }
        for jargon in [
            "Expected comma:",
            "unexpected argument",
            "none was supplied",
            "os error 17",
        ] {
            assert!(!e.contains(jargon), "{args:?}: {jargon:?} in {e}");
        }
    }
    assert!(!Path::new(&out).join("report.md").exists());
}

/// The 1-based line of the first `"` that has no closing quote on its line.
fn unclosed_line(text: &str) -> usize {
    text.lines()
        .position(|l| l.matches('"').count() % 2 == 1)
        .expect("an unclosed string")
        + 1
}

/// A sweep file over the small street, `alpha` α_FA values × 2 seeds.
fn small_sweep(path: &Path, alphas: &str) {
    let text = format!(
        "Sweep(scenario: {:?}, axes: [(path: \"sensor_model.alpha_fa\", values: [{alphas}])], seeds: 2)",
        repo("tests/data/small_street.ron")
    );
    std::fs::write(path, text).unwrap();
}

/// A sweep table without its timing columns (`cycle_ms…`, `item_s…`), which depend on the
/// machine.
fn without_timing(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let rows: Vec<Vec<String>> = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let keep: Vec<usize> = (0..rows[0].len())
        .filter(|&c| !rows[0][c].starts_with("cycle_ms") && !rows[0][c].starts_with("item_s"))
        .collect();
    rows.iter()
        .map(|r| keep.iter().map(|&c| r[c].clone()).collect())
        .collect()
}

#[test]
fn sweep_runs_resumes_shards_and_merges_bit_for_bit() {
    let dir = temp_dir("sweep");
    let file = dir.join("sweep.ron");
    small_sweep(&file, "0.05, 0.15");
    let (whole, sharded) = (dir.join("whole"), dir.join("sharded"));
    let run = |extra: &[&str]| {
        let mut args = vec!["sweep", file.to_str().unwrap()];
        args.extend_from_slice(extra);
        dsgrid(&args)
    };
    let out = run(&["--out", whole.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let said = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(said.contains("4 items run, 0 kept"), "{said}");
    let results = without_timing(&whole.join("results.csv"));
    assert_eq!(results.len(), 5, "{results:?}");
    assert_eq!(
        results[0][..5],
        [
            "item",
            "point",
            "seed",
            "sensor_model.alpha_fa",
            "occ_occ_cells"
        ]
        .map(String::from)
    );
    // Every mapping metric is a number; the seeds differ, the points' α_FA are the file's.
    for (k, r) in results[1..].iter().enumerate() {
        assert_eq!(r[0], k.to_string());
        assert_eq!(r[3], ["0.05", "0.15"][k / 2]);
        let occ: f64 = r[4].parse().unwrap();
        assert!(occ > 0.0, "{r:?}");
    }
    assert_ne!(
        results[1][4..],
        results[2][4..],
        "two seeds gave the same item"
    );
    let summary = without_timing(&whole.join("summary.csv"));
    assert_eq!(summary.len(), 3);
    assert_eq!(
        summary[0][..4],
        [
            "point",
            "sensor_model.alpha_fa",
            "occ_occ_cells_mean",
            "occ_occ_cells_std"
        ]
        .map(String::from)
    );
    let mean: f64 = summary[1][2].parse().unwrap();
    let items: Vec<f64> = results[1..3]
        .iter()
        .map(|r| r[4].parse().unwrap())
        .collect();
    assert!(
        (mean - (items[0] + items[1]) / 2.0).abs() < 1e-9,
        "{mean} vs {items:?}"
    );
    let figure = "figures/occ_occ_cells_vs_sensor_model_alpha_fa.svg";
    assert!(std::fs::read_to_string(whole.join(figure))
        .unwrap()
        .contains("<svg"));
    let report = std::fs::read_to_string(whole.join("report.md")).unwrap();
    assert!(report.contains(&figure.replace(".svg", ".png")), "{report}");

    // Two shards, in either order, and the merge: the same tables and figures. The folder
    // already holds the scheduler's log folder, as the Slurm script makes it.
    std::fs::create_dir_all(sharded.join("slurm")).unwrap();
    for k in ["1/2", "0/2"] {
        let out = run(&["--out", sharded.to_str().unwrap(), "--shard", k]);
        assert!(out.status.success(), "{k}: {}", stderr(&out));
        assert!(String::from_utf8_lossy(&out.stdout).contains("2 items run"));
        assert!(!sharded.join("results.csv").exists());
    }
    let out = dsgrid(&["sweep", "merge", sharded.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    for table in ["results.csv", "summary.csv"] {
        assert_eq!(
            without_timing(&whole.join(table)),
            without_timing(&sharded.join(table)),
            "{table}"
        );
    }
    assert_eq!(
        std::fs::read(whole.join(figure)).unwrap(),
        std::fs::read(sharded.join(figure)).unwrap()
    );

    // Taken again without --resume: refused; an item lost: --resume runs only it.
    let out = run(&["--out", whole.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("pass --resume"), "{}", stderr(&out));
    let items = whole.join("items");
    let lost = items.join("2.csv");
    std::fs::remove_file(&lost).unwrap();
    let out = run(&["--out", whole.to_str().unwrap(), "--resume"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("1 items run, 3 kept"));
    assert_eq!(
        without_timing(&whole.join("results.csv")),
        without_timing(&sharded.join("results.csv"))
    );

    // Another sweep: refused in this folder, and its item refused by the merge.
    let other = dir.join("other.ron");
    small_sweep(&other, "0.05, 0.3");
    let out = dsgrid(&[
        "sweep",
        other.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
        "--resume",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("holds another sweep"),
        "{}",
        stderr(&out)
    );
    let foreign = dir.join("foreign");
    let out = dsgrid(&[
        "sweep",
        other.to_str().unwrap(),
        "--out",
        foreign.to_str().unwrap(),
        "--shard",
        "0/4",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    std::fs::copy(foreign.join("items/0.csv"), items.join("0.csv")).unwrap();
    let out = dsgrid(&["sweep", "merge", whole.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("an item of another sweep"),
        "{}",
        stderr(&out)
    );
    std::fs::remove_file(items.join("0.csv")).unwrap();
    let out = dsgrid(&["sweep", "merge", whole.to_str().unwrap()]);
    assert!(
        stderr(&out).contains("1 of 4 items are missing (first: 0)"),
        "{}",
        stderr(&out)
    );
    // A manifest edited to fewer items than the folder holds, or to none: refused.
    let manifest = whole.join("sweep-manifest.txt");
    let text = std::fs::read_to_string(&manifest).unwrap();
    assert!(text.contains("\nitems: 4\n"), "{text}");
    for (items, expect) in [
        ("items: 0", "items: expected a count ≥ 1"),
        ("items: 2", "holds item 2 where its manifest counts 2 items"),
    ] {
        std::fs::write(&manifest, text.replace("items: 4", items)).unwrap();
        let out = dsgrid(&["sweep", "merge", whole.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1), "{items}");
        assert!(stderr(&out).contains(expect), "{items}: {}", stderr(&out));
    }
    std::fs::write(&manifest, text).unwrap();

    // The Slurm script: an array over the items and the merge after it.
    let out = run(&[
        "--out",
        "/shared/sweep",
        "--emit",
        "slurm",
        "--items-per-task",
        "3",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let script = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(script.contains("indices=${1:-0-1}"), "{script}");
    assert!(script.contains("--array=\"$indices\""), "{script}");
    assert!(script.contains("--dependency=afterok:"), "{script}");
    assert!(script.contains("--kill-on-invalid-dep=yes"), "{script}");
    assert!(
        script.contains("--shard \"$SLURM_ARRAY_TASK_ID\"/2"),
        "{script}"
    );
    // Printed into a pipe nobody reads (`dsgrid … | head` after head has ended): a quiet
    // exit 141, as a shell reports SIGPIPE, not a panic.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_dsgrid"))
        .args(["sweep", file.to_str().unwrap(), "--emit", "slurm"])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(141), "{}", stderr(&out));
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

/// An error names its file once, whether the file is named as context and again by its
/// reader (a scenario over the input cap) or by the error alone (a missing file).
#[test]
fn errors_name_their_file_once() {
    let scenario = repo("scenarios/traffic.ron");
    let dir = temp_dir("named_once");
    let out = dir.join("out");
    for (args, expected) in [
        (
            vec!["--max-input", "10", "run", scenario.as_str()],
            "over the input cap of 10 B",
        ),
        (vec!["run", "/nonexistent/s.ron"], "No such file"),
    ] {
        let mut args = args;
        args.extend(["--out", out.to_str().unwrap()]);
        let o = dsgrid(&args);
        assert_eq!(o.status.code(), Some(1));
        let e = stderr(&o);
        let file = args[args.len() - 3];
        assert_eq!(e.matches(file).count(), 1, "{e}");
        assert!(e.contains(expected), "{e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
