//! Rules on where things are, over the run: nothing inside anything it must not be in.

use nalgebra::Point3;

use super::checker::{num64, Checker};
use crate::scenario::Scenario;
use crate::simulator::Simulator;

/// Most times at which the geometric rules are checked: every frame of a shorter run,
/// this many evenly spaced frames (first and last included) of a longer one.
pub const GEOMETRY_SAMPLES: usize = 2_000;

/// The frame times the geometric rules look at.
fn sample_times(sim: &Simulator) -> Vec<f64> {
    let n = sim.frame_count();
    if n <= GEOMETRY_SAMPLES {
        (0..n).map(|k| sim.frame_time(k)).collect()
    } else {
        (0..GEOMETRY_SAMPLES)
            .map(|k| sim.frame_time(k * (n - 1) / (GEOMETRY_SAMPLES - 1)))
            .collect()
    }
}

/// Rules on where things are, checked at every frame (sampled, [`GEOMETRY_SAMPLES`]) of the
/// run, each reported once at the first time it breaks: a mover overlapping a static
/// object; a sensor (placed by the ego's full pose, its roll and pitch included) inside a
/// static object, inside a mover or below the ground; the ego's `base_link` (0.1 m above
/// the ground) inside a static object or a mover.
pub(super) fn geometry(c: &mut Checker, s: &Scenario, movers_ok: &[bool], ego_ok: bool) {
    let sim = Simulator::new(s);
    let world = sim.scene();
    let ground = world.ground();
    let objects = &s.world.objects;
    let mut mover_hit = vec![false; s.movers.len()];
    let mut sensor_hit = vec![false; s.sensors.len()];
    let mut base_hit = false;
    for t in sample_times(&sim) {
        let movers = sim.movers_at(t);
        for (i, m) in s.movers.iter().enumerate() {
            if !movers_ok[i] || mover_hit[i] {
                continue;
            }
            if let Some(k) = world
                .objects()
                .iter()
                .position(|o| o.intersects(&movers[i]))
            {
                mover_hit[i] = true;
                c.fail(
                    format!("movers[{i}].trajectory"),
                    format!(
                        "mover \"{}\" overlaps static object \"{}\" (world.objects[{k}]) at t = {} s",
                        m.name, objects[k].name, num64(t)
                    ),
                );
            }
        }
        if !ego_ok {
            continue;
        }
        let ego = sim.ego_pose(t);
        let inside = |p: &Point3<f32>| -> Option<String> {
            if let Some(k) = world.objects().iter().position(|o| o.contains(p)) {
                return Some(format!(
                    "static object \"{}\" (world.objects[{k}])",
                    objects[k].name
                ));
            }
            let j = movers.iter().position(|m| m.contains(p))?;
            Some(format!("mover \"{}\" (movers[{j}])", s.movers[j].name))
        };
        for (i, l) in s.sensors.iter().enumerate() {
            if sensor_hit[i] {
                continue;
            }
            let p = ego * Point3::from(l.position.map(f64::from));
            let g = ground.height(p.x, p.y).0;
            if p.z <= g {
                sensor_hit[i] = true;
                c.fail(
                    format!("sensors[{i}].position"),
                    format!(
                        "the ego's roll and pitch put the sensor below the ground at t = {} s (z = {:.2} m, ground at {} m)",
                        num64(t), p.z, num64(g)
                    ),
                );
            } else if let Some(what) = inside(&p.cast::<f32>()) {
                sensor_hit[i] = true;
                c.fail(
                    format!("sensors[{i}].position"),
                    format!("the sensor is inside {what} at t = {} s", num64(t)),
                );
            }
        }
        if !base_hit {
            let base = ego.translation.vector;
            let p = Point3::new(base.x as f32, base.y as f32, (base.z + 0.1) as f32);
            if let Some(what) = inside(&p) {
                base_hit = true;
                c.fail(
                    "ego.trajectory",
                    format!("the ego drives through {what} at t = {} s", num64(t)),
                );
            }
        }
    }
}
