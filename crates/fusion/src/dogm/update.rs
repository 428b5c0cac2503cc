//! The per-cell part of a cycle: predicted masses, Dempster's rule with the measurement, the
//! split into persistent and new-born mass, the persistent particles' weights and their
//! velocity statistics.
//!
//! Every particle enters the cycle with the weight the last resampling gave them all, so a
//! cell's predicted mass is its particle count times p_S times that weight, its persistent
//! particles share ρ_p equally, and their weighted moments are plain ones: the weights are
//! never stored per particle (the resampling draws by index, [`super::resample`]).

use rayon::prelude::*;

use super::params::DogmParams;
use super::state::{Dogm, OccupiedCell};
use crate::cell_mass::CellMass;
use crate::mass::Mass;
use crate::particles::storage::split_at_all;

/// Work items the cells are cut into (by cells and by particles, so neither a dense grid
/// nor a crowded region makes one item the bottleneck; the cut does not change results).
const ITEMS: usize = 64;

/// Updates every cell (particles grouped by slot in `d.cell_start`) and returns the cells
/// holding occupied mass afterwards, in slot order. `measurement` is sorted by cell of the
/// grid; cells it does not list keep their predicted masses.
pub(super) fn update_cells(d: &mut Dogm, measurement: &[CellMass], dt: f64) -> Vec<OccupiedCell> {
    let measurement = in_slot_order(&d.window, measurement);
    let measurement = &measurement[..];
    let n = d.geometry.len();
    let start = &d.cell_start;
    let total = start[n] as usize;
    let mut cuts: Vec<usize> = (0..=ITEMS)
        .flat_map(|k| {
            let by_particles = start.partition_point(|&s| (s as usize) < total * k / ITEMS);
            [n * k / ITEMS, by_particles.min(n)]
        })
        .collect();
    cuts.sort_unstable();
    cuts.dedup();
    let alpha = d.params.free_discount.powf(dt.max(0.0));
    let beta = d.params.static_discount.powf(dt.max(0.0));
    let params = d.params;
    let young_params = DogmParams {
        birth_probability: 1.0,
        ..params
    };
    let (cycle, moved) = (d.cycle as u32, d.moved);
    // Each particle's predicted weight: p_S times the weight they all share.
    let weight = params.persistence * f64::from(d.weight);
    let (vx, vy) = (&d.particles.vx, &d.particles.vy);
    let occupied = split_at_all(&mut d.occupied[..], &cuts, 0);
    let free = split_at_all(&mut d.free[..], &cuts, 0);
    let statics = split_at_all(&mut d.static_mass[..], &cuts, 0);
    let known = split_at_all(&mut d.known_since[..], &cuts, 0);
    let layered = params.static_layer;
    let parts: Vec<Vec<OccupiedCell>> = occupied
        .into_par_iter()
        .zip(free.into_par_iter().zip(statics))
        .zip(known)
        .zip(cuts.par_windows(2))
        .map(|(((occ, (free, statics)), known), range)| {
            let mut m = measurement.partition_point(|m| (m.index as usize) < range[0]);
            let mut out = Vec::new();
            for (k, c) in (range[0]..range[1]).enumerate() {
                let measured = if m < measurement.len() && measurement[m].index as usize == c {
                    m += 1;
                    Some(measurement[m - 1].mass)
                } else {
                    None
                };
                let (mut a, b) = (start[c] as usize, start[c + 1] as usize);
                // Cycles since the cell was first measured after it entered the moving
                // grid (0: this one).
                let age = if moved {
                    match known[k] {
                        super::state::UNMEASURED if measured.is_some() => {
                            known[k] = cycle;
                            0
                        }
                        super::state::UNMEASURED | super::state::FROM_THE_START => u32::MAX,
                        at => cycle.wrapping_sub(at),
                    }
                } else {
                    u32::MAX
                };
                // The static layer has no young cells: what a cell first shows is static.
                let young = if layered { 0 } else { params.young_cycles };
                if age == 0 && young > 0 {
                    // Measured for the first time since it entered, the cell had no
                    // state: the particles predicted into it explain nothing there; its
                    // occupied mass is all new-born.
                    a = b;
                }
                // Young: nothing flows in from the unmeasured side, so the particles that
                // stay at the edge of the measured longest — those moving with it — would
                // be raised cycle after cycle; the unexplained mass is new-born.
                let params = if age < young { &young_params } else { &params };
                let cell = Cell {
                    weight,
                    vx: &vx[a..b],
                    vy: &vy[a..b],
                };
                let (post, occupied_cell) = if layered {
                    let before = (f64::from(statics[k]), f64::from(free[k]));
                    let pb = params.birth_probability;
                    let (post, stat, cell) =
                        update_layered(c as u32, cell, before, (beta, alpha), measured, pb);
                    statics[k] = stat as f32;
                    (post, cell)
                } else {
                    update_cell(c as u32, cell, f64::from(free[k]), alpha, measured, params)
                };
                occ[k] = post.occupied as f32;
                free[k] = post.free as f32;

                out.extend(occupied_cell);
            }
            out
        })
        .collect();
    parts.concat()
}

/// The measurement by slot, in slot order ([`crate::window::Window::slot_order`]).
/// Borrowed unchanged before the grid first moves.
pub(super) fn in_slot_order<'a>(
    window: &crate::window::Window,
    measurement: &'a [CellMass],
) -> std::borrow::Cow<'a, [CellMass]> {
    match window.slot_order(measurement) {
        None => std::borrow::Cow::Borrowed(measurement),
        Some(order) => order
            .into_iter()
            .map(|(slot, k)| CellMass {
                index: slot,
                mass: measurement[k as usize].mass,
            })
            .collect(),
    }
}

/// One cell's particles: their velocities and the predicted weight of each.
pub(super) struct Cell<'a> {
    /// Predicted weight of each particle (p_S times the weight they share).
    pub weight: f64,
    /// Velocity x, m/s.
    pub vx: &'a [f32],
    /// Velocity y, m/s.
    pub vy: &'a [f32],
}

/// Updates one cell: returns its posterior masses, and, where it holds occupied mass, its
/// split and velocity statistics (its particles then share ρ_p equally; nothing persists
/// where the cell has no velocity).
pub(super) fn update_cell(
    index: u32,
    cell: Cell<'_>,
    free_before: f64,
    alpha: f64,
    measured: Option<Mass>,
    params: &DogmParams,
) -> (Mass, Option<OccupiedCell>) {
    let Cell { weight, vx, vy } = cell;
    if vx.is_empty() {
        // No particle: nothing predicted occupied, the free mass discounted; with a
        // measurement that holds no occupied mass Dempster's rule has no conflict and
        // keeps m(O) = 0 (the common case: free space), so it is the free masses'
        // combination f + f_z − f·f_z.
        let free = alpha * free_before;
        match measured {
            None => return (Mass::new(0.0, free), None),
            Some(m) if m.occupied == 0.0 => {
                return (Mass::new(0.0, free + m.free - free * m.free), None);
            }
            Some(_) => {}
        }
    }
    let sum = vx.len() as f64 * weight;
    // Many particles in one cell cannot make more than certainty; the free mass is what
    // the occupied leaves at most (`Mass::new` caps it there).
    let predicted = sum.min(1.0);
    let prior = Mass::new(predicted, alpha * free_before);
    let post = match measured {
        Some(m) => prior.dempster(&m).mass,
        None => prior,
    };
    if post.occupied <= 0.0 {
        return (post, None);
    }
    let pb = params.birth_probability;
    let unexplained = pb * (1.0 - predicted);
    let newborn = post.occupied * unexplained / (predicted + unexplained);
    let persistent = (post.occupied - newborn).max(0.0);
    let split = (predicted, persistent, newborn);
    (post, Some(occupied_cell(index, split, (vx, vy), sum)))
}

/// Updates one cell with the static layer ([`super::layer`]): `before` its (static, free)
/// masses, `discounts` (β, α), `pb` the birth probability p_B. Returns its posterior masses, its static mass, and where it
/// holds dynamic mass its split and velocity statistics.
pub(super) fn update_layered(
    index: u32,
    cell: Cell<'_>,
    before: (f64, f64),
    discounts: (f64, f64),
    measured: Option<Mass>,
    pb: f64,
) -> (Mass, f64, Option<OccupiedCell>) {
    let Cell { weight, vx, vy } = cell;
    let sum = vx.len() as f64 * weight;
    let predicted = sum.min(1.0);
    let l = super::layer::combine(pb, predicted, before, discounts, measured);
    let post = l.mass();
    if l.persistent <= 0.0 && l.newborn <= 0.0 {
        return (post, l.static_mass, None);
    }
    let split = (predicted, l.persistent, l.newborn);
    let out = occupied_cell(index, split, (vx, vy), sum);
    (post, l.static_mass, Some(out))
}

/// The occupied cell of a split (predicted, ρ_p, ρ_b), with the velocity moments of its
/// particles where the persistent part has weight (`sum` the particles' predicted weight).
fn occupied_cell(
    index: u32,
    (predicted, persistent, newborn): (f64, f64, f64),
    (vx, vy): (&[f32], &[f32]),
    sum: f64,
) -> OccupiedCell {
    let mut out = OccupiedCell {
        index,
        predicted,
        persistent,
        newborn,
        mean: [0.0; 2],
        covariance: [[0.0; 2]; 2],
        has_velocity: false,
    };
    if sum > 0.0 && persistent > 0.0 {
        if let Some((mean, cov)) = moments(vx, vy) {
            out.mean = mean;
            out.covariance = cov;
            out.has_velocity = true;
        }
    }
    out
}

/// Mean and covariance of equally weighted velocities (two passes in f64); None without
/// any.
pub(super) fn moments(vx: &[f32], vy: &[f32]) -> Option<([f64; 2], [[f64; 2]; 2])> {
    if vx.is_empty() {
        return None;
    }
    let (mut mx, mut my) = (0.0f64, 0.0f64);
    for (&x, &y) in vx.iter().zip(vy) {
        mx += f64::from(x);
        my += f64::from(y);
    }
    let n = vx.len() as f64;
    let mean = [mx / n, my / n];
    let mut c = [[0.0; 2]; 2];
    for (&x, &y) in vx.iter().zip(vy) {
        let (dx, dy) = (f64::from(x) - mean[0], f64::from(y) - mean[1]);
        c[0][0] += dx * dx;
        c[0][1] += dx * dy;
        c[1][1] += dy * dy;
    }
    c[0][0] /= n;
    c[0][1] /= n;
    c[1][1] /= n;
    c[1][0] = c[0][1];
    Some((mean, c))
}
