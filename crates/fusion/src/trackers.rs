//! Which tracker to build, and building it: the factory above every implementation of
//! [`Tracker`], so that the interface and the trackers know nothing of each other's
//! choice.

use serde::{Deserialize, Serialize};

use crate::dogm::{Dogm, DogmParams};
use crate::grid::GridGeometry;
use crate::hbof::{Hbof, HbofParams};
use crate::tracker::Tracker;

/// Which tracker a tracking run uses (a tracker config's `tracker` field).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum TrackerKind {
    /// The Hybrid Bayesian Occupancy Filter of the thesis ([`crate::hbof`]).
    #[default]
    Hbof,
    /// The Dempster–Shafer dynamic occupancy grid of Nuss et al. (2018) ([`crate::dogm`]).
    Dogm,
}

impl TrackerKind {
    /// The name [`Tracker::name`] gives.
    pub fn name(self) -> &'static str {
        match self {
            TrackerKind::Hbof => "hbof",
            TrackerKind::Dogm => "dogm",
        }
    }

    /// The name figures and the report print (`HBOF`, `DS-DOGM`).
    pub fn title(self) -> &'static str {
        match self {
            TrackerKind::Hbof => "HBOF",
            TrackerKind::Dogm => "DS-DOGM",
        }
    }
}

/// A tracker to build: its kind with its settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackerSpec {
    /// An HBOF with these parameters.
    Hbof(HbofParams),
    /// A DS-DOGM with these parameters.
    Dogm(DogmParams),
}

impl TrackerSpec {
    /// The tracker on `geometry`, before its first cycle.
    pub fn build(&self, geometry: GridGeometry) -> Box<dyn Tracker> {
        match self {
            TrackerSpec::Hbof(p) => Box::new(Hbof::new(geometry, *p)),
            TrackerSpec::Dogm(p) => Box::new(Dogm::new(geometry, *p)),
        }
    }

    /// Particles it keeps (what its memory grows with).
    pub fn particles(&self) -> usize {
        match self {
            TrackerSpec::Hbof(p) => p.particles,
            TrackerSpec::Dogm(p) => p.particles + p.newborn_particles,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names the configs and the report use, and the particles each spec keeps.
    #[test]
    fn kinds_name_themselves_and_specs_count_their_particles() {
        assert_eq!(
            (TrackerKind::Hbof.name(), TrackerKind::Hbof.title()),
            ("hbof", "HBOF")
        );
        assert_eq!(
            (TrackerKind::Dogm.name(), TrackerKind::Dogm.title()),
            ("dogm", "DS-DOGM")
        );
        let dogm = DogmParams {
            particles: 300,
            newborn_particles: 30,
            ..DogmParams::default()
        };
        assert_eq!(TrackerSpec::Dogm(dogm).particles(), 330);
        let hbof = HbofParams {
            particles: 1234,
            ..HbofParams::default()
        };
        assert_eq!(TrackerSpec::Hbof(hbof).particles(), 1234);
    }
    use crate::cell_mass::CellMass;
    use crate::hbof::HbofParams;
    use crate::mass::Mass;
    use crate::tracker::TrackerInput;

    /// An HBOF seen through the interface answers as it does itself, names itself, and is
    /// the HBOF its `as_any` downcasts to.
    #[test]
    fn an_hbof_behind_the_interface_answers_as_itself() {
        let g = GridGeometry::centered(0.0, 0.0, 4.0, 4.0, 0.2);
        let params = HbofParams {
            particles: 2_000,
            ..Default::default()
        };
        let mut t: Box<dyn Tracker> = Box::new(Hbof::new(g, params));
        // A block of cells turns occupied where the grid believed it free, twice, moving
        // one cell between the cycles: births, then velocities.
        for (cycle, first) in [(1, 40u32), (2, 41)] {
            let measurement: Vec<CellMass> = (first..first + 3)
                .map(|index| CellMass {
                    index,
                    mass: Mass::occupied(0.9),
                })
                .collect();
            let prior = vec![Mass::free(0.8); measurement.len()];
            t.step(&TrackerInput {
                measurement: &measurement,
                prior: &prior,
                dt: 0.1,
            });
            assert_eq!(t.cycles(), cycle);
        }
        assert_eq!(t.name(), "hbof");
        assert_eq!(t.name(), TrackerKind::Hbof.name());
        let spec = TrackerSpec::Hbof(params);
        assert_eq!(spec.particles(), 2_000);
        let built = spec.build(g);
        assert_eq!(
            (built.name(), built.geometry(), built.cycles()),
            ("hbof", &g, 0)
        );
        assert_eq!(t.geometry(), &g);
        let h = t.as_any().downcast_ref::<Hbof>().expect("an HBOF");
        assert_eq!(h.particles().len(), 2_000);
        let cells: Vec<u32> = (0..g.len() as u32).collect();
        assert!(t.velocity_of(&cells).is_some());
        assert_eq!(t.velocity_of(&cells), h.velocity_of(&cells));
        let mut dynamic = 0;
        for c in 0..g.len() {
            assert_eq!(t.static_part(c), h.static_part(c));
            assert_eq!(t.dynamic_mass(c), h.dynamic_mass(c));
            assert_eq!(t.cell_velocity(c), h.cell_velocity(c));
            dynamic += usize::from(t.dynamic_mass(c) > 0.0);
        }
        assert!(dynamic >= 3, "{dynamic}");
        let listed = t.moving_cells();
        assert_eq!(listed.len(), dynamic);
        assert!(listed
            .iter()
            .all(|v| v.dynamic_mass > 0.0 && Some(*v) == t.cell_velocity(v.index as usize)));
        let rule = crate::label::LabelRule::default();
        let labelled = rule.dynamic_cells(t.as_ref());
        assert!(labelled.len() < listed.len());
        assert!(labelled
            .iter()
            .all(|v| rule.is_dynamic(v) && listed.contains(v)));
    }
}
