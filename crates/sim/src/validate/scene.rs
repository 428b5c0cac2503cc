//! The scenario's own fields, its world and its movers: names that can become file names,
//! the duration and start, the ground, every object's and mover's shape, trajectory and
//! reflectivity, and names unique across objects, movers and sensors.

use super::checker::{num64, Checker, MAX_DURATION_S};
use crate::scenario::Scenario;

/// The scenario's name, duration and start, its sensors' names, the ground and the static
/// objects; whether the ground and every object passed.
pub(super) fn world(c: &mut Checker, s: &Scenario) -> bool {
    // The scenario's name names its output folder, a sensor's its PCD files.
    if let Some(p) = dsgrid_io::name::problem(&s.name) {
        c.fail("name", p);
    }
    for (i, l) in s.sensors.iter().enumerate() {
        if let Some(p) = dsgrid_io::name::problem(&l.name) {
            c.fail(format!("sensors[{i}].name"), p);
        }
    }
    if !(s.duration.is_finite() && s.duration > 0.0 && s.duration <= MAX_DURATION_S) {
        c.fail(
            "duration",
            format!(
                "expected a duration in (0, {MAX_DURATION_S}] s, found {}",
                num64(s.duration)
            ),
        );
    }
    c.time("start_time", s.start_time);
    let ground_ok = c.coord("world.ground_height", s.world.ground_height)
        & c.ground("world.ground", &s.world.ground);
    let mut objects_ok = ground_ok;
    for (i, o) in s.world.objects.iter().enumerate() {
        objects_ok &= c.shape(&format!("world.objects[{i}].shape"), &o.shape);
        c.reflectivity(&format!("world.objects[{i}].reflectivity"), o.reflectivity);
    }
    objects_ok
}

/// Every mover's shape, trajectory and reflectivity; per mover whether its shape and
/// trajectory passed.
pub(super) fn movers(c: &mut Checker, s: &Scenario) -> Vec<bool> {
    let mut movers_ok = Vec::new();
    for (i, m) in s.movers.iter().enumerate() {
        let a = c.shape(&format!("movers[{i}].shape"), &m.shape);
        let b = c.trajectory(&format!("movers[{i}].trajectory"), &m.trajectory);
        c.reflectivity(&format!("movers[{i}].reflectivity"), m.reflectivity);
        movers_ok.push(a && b);
    }
    movers_ok
}

/// Names unique across the world's objects, the movers and the sensors.
pub(super) fn unique_names(c: &mut Checker, s: &Scenario) {
    c.names(
        s.world
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| (format!("world.objects[{i}].name"), o.name.as_str()))
            .chain(
                s.movers
                    .iter()
                    .enumerate()
                    .map(|(i, m)| (format!("movers[{i}].name"), m.name.as_str())),
            )
            .chain(
                s.sensors
                    .iter()
                    .enumerate()
                    .map(|(i, l)| (format!("sensors[{i}].name"), l.name.as_str())),
            ),
    );
}
