//! LiDAR odometry (dsgrid-align) on simulated urban_static: both sensors' scans in
//! base_link through their mounts, with the points' times, against the true path.

use dsgrid_align::odometry::{Odometry, OdometryParams};
use dsgrid_eval::scenarios;
use dsgrid_sim::Simulator;

/// (worst position error as a share of the path, end displacement ratio, registration ms
/// per frame) over the first `seconds` of urban_static.
fn drive(seconds: f64, params: OdometryParams) -> (f64, f64, f64) {
    let mut scenario = scenarios::bundled("urban_static").unwrap().unwrap();
    scenario.duration = seconds;
    let sim = Simulator::new(&scenario);
    let mut odo = Odometry::new(params);
    let mut truth = Vec::new();
    let mut spent = std::time::Duration::ZERO;
    for k in 0..sim.frame_count() {
        let frame = sim.frame(k);
        let (points, times) = dsgrid_eval::poses::base_link_cloud(&frame, None);
        let t0 = std::time::Instant::now();
        odo.register(&points, &times, frame.time);
        spent += t0.elapsed();
        truth.push(frame.ego_true.cast::<f64>());
    }
    let first = truth[0].inverse();
    let (mut travelled, mut worst) = (0.0, 0.0f64);
    for k in 0..truth.len() {
        if k > 0 {
            travelled += (truth[k].translation.vector - truth[k - 1].translation.vector).norm();
        }
        let want = first * truth[k];
        let got = odo.poses()[k];
        assert!(
            got.translation.vector.iter().all(|v| v.is_finite()),
            "frame {k}: {got:?}"
        );
        worst = worst.max((got.translation.vector - want.translation.vector).norm());
    }
    let end = (first * truth[truth.len() - 1]).translation.vector.norm();
    let ratio = odo.poses()[truth.len() - 1].translation.vector.norm() / end;
    let ms = spent.as_secs_f64() * 1e3 / truth.len() as f64;
    eprintln!(
        "{params:?}: {travelled:.1} m, worst error {:.2} % of it, end ratio {ratio:.4}, {ms:.1} ms per frame, {} rejected",
        100.0 * worst / travelled,
        odo.rejected
    );
    (worst / travelled, ratio, ms)
}

#[test]
fn urban_static_is_tracked_above_the_ground() {
    // Above the ground (base_link z ≥ 0.3 m), deskewed: within a few percent.
    let (worst, ratio, _) = drive(
        6.0,
        OdometryParams {
            min_height: Some(0.3),
            ..OdometryParams::default()
        },
    );
    assert!(
        worst < 0.05 && (ratio - 1.0).abs() < 0.03,
        "{worst} {ratio}"
    );
    // Every point, as KISS-ICP: the ground's rings pull towards standing still — the end
    // displacement falls well short of the true one (0.74 here, the README's figure) —
    // while the poses stay finite and moving (a registration that leaves the
    // correspondence distance is rejected).
    let (_, ratio, _) = drive(6.0, OdometryParams::default());
    assert!(ratio > 0.5 && ratio < 0.9, "{ratio}");
}
