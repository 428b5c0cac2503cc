//! The per-cell update (thesis Eq. 3.7, 3.9–3.11) and dynamics identification (Eq. 3.2).

use std::borrow::Cow;

use rayon::prelude::*;

use super::state::Hbof;
use crate::cell_mass::CellMass;
use crate::mass::Mass;
use crate::tracker::TrackerInput;

/// The outcome of one cell's update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellUpdate {
    /// New P(occupied, v = 0).
    pub p_occ0: f64,
    /// New P(empty, v = 0).
    pub p_emp0: f64,
    /// Factor every particle weight of the cell is multiplied by.
    pub weight_factor: f64,
    /// Mass newly identified as dynamic (to become unknown-velocity particles).
    pub newborn: f64,
}

/// Updates one cell with static part (`p_occ0`, `p_emp0`), particle weights summing to
/// `dynamic`, and the measurement `z` = (measured mass, prior grid mass), if any.
///
/// Prediction (Eq. 3.7, 3.9) with T = [[1−ε, ε], [ε, 1−ε]]:
/// α(OCC,0) = p_occ0(1−ε) + p_emp0 ε, α(EMP,0) = p_occ0 ε + p_emp0(1−ε), α(OCC,v_i) = w_i(1−ε),
/// normalised. Measurement (Eq. 3.10–3.11): β = P(Z|state)·α with P(Z|OCC) ∝ m_z(O) + m_z(Ω)
/// and P(Z|EMP) ∝ m_z(F) + m_z(Ω) (METHOD.md §4, a choice), normalised by d = Σβ; without a
/// measurement the likelihoods are 1 and this step changes nothing. Dynamics identification
/// (Eq. 3.2): K_App = m_z(O)·m_prior(F); where it exceeds the cell's dynamic mass the
/// difference moves from the static part (proportionally) to new unknown-velocity mass.
pub fn update_cell(
    p_occ0: f64,
    p_emp0: f64,
    dynamic: f64,
    z: Option<(Mass, Mass)>,
    epsilon: f64,
) -> CellUpdate {
    let (l_o, l_e, k_app) = z.map_or((1.0, 1.0, 0.0), likelihoods);
    let (o, e, weight_factor, newborn) =
        update_math(p_occ0, p_emp0, dynamic, l_o, l_e, k_app, epsilon);
    CellUpdate {
        p_occ0: o,
        p_emp0: e,
        weight_factor,
        newborn,
    }
}

/// P(Z|OCC), P(Z|EMP) and K_App of a cell's (measured mass, prior grid mass).
#[inline(always)]
fn likelihoods((m, prior): (Mass, Mass)) -> (f64, f64, f64) {
    (
        m.plausibility_occupied(),
        m.plausibility_free(),
        m.occupied * prior.free,
    )
}

/// The arithmetic of [`update_cell`] on (likelihoods, K_App), returning (p_occ0, p_emp0,
/// weight factor, newborn).
#[inline(always)]
fn update_math(
    p_occ0: f64,
    p_emp0: f64,
    dynamic: f64,
    l_o: f64,
    l_e: f64,
    k_app: f64,
    epsilon: f64,
) -> (f64, f64, f64, f64) {
    let a_o = p_occ0 * (1.0 - epsilon) + p_emp0 * epsilon;
    let a_e = p_occ0 * epsilon + p_emp0 * (1.0 - epsilon);
    let a_d = dynamic * (1.0 - epsilon);
    let (b_o, b_e, b_d) = (l_o * a_o, l_e * a_e, l_o * a_d);
    let d = b_o + b_e + b_d;
    // d ≤ 1e-12: nothing is consistent with the measurement (cannot happen with masses
    // summing to one): keep the prediction, normalised.
    let ok = d > 1e-12;
    let s = (a_o + a_e + a_d).max(1e-12);
    let (den, o, e, l, dy) = if ok {
        (d, b_o, b_e, l_o, b_d)
    } else {
        (s, a_o, a_e, 1.0, a_d)
    };
    // 1/statics as den/(o + e) before normalising: its division need not wait for inv's
    // (finite where the static part is empty: δ is 0 there).
    let (inv, statics_inv) = (1.0 / den, den / (o + e).max(f64::MIN_POSITIVE));
    let (o, e, factor, dyn_after) = (o * inv, e * inv, (1.0 - epsilon) * l * inv, dy * inv);
    let (o, e, delta) = to_newborn(o, e, statics_inv, k_app - dyn_after);
    (o, e, factor, delta)
}

/// Dynamics identification's last step: the appearing conflict beyond the dynamic mass,
/// `excess`, at most the static part o + e, moves from the static part to newborn mass in
/// proportion (`statics_inv` = 1/(o + e)). Returns (o, e, δ).
#[inline(always)]
fn to_newborn(o: f64, e: f64, statics_inv: f64, excess: f64) -> (f64, f64, f64) {
    let delta = excess.max(0.0).min(o + e);
    let share = delta * statics_inv;
    ((o - o * share).max(0.0), (e - e * share).max(0.0), delta)
}

/// [`update_math`] of a cell without particles, without branches (selects only, both
/// divisions always done), so a run of such cells vectorises; the same results bit for
/// bit (tested).
#[inline(always)]
fn static_math(
    p_occ0: f64,
    p_emp0: f64,
    l_o: f64,
    l_e: f64,
    k_app: f64,
    epsilon: f64,
) -> (f64, f64, f64) {
    let a_o = p_occ0 * (1.0 - epsilon) + p_emp0 * epsilon;
    let a_e = p_occ0 * epsilon + p_emp0 * (1.0 - epsilon);
    // The general sums with the dynamic terms 0 (x + 0 = x: the terms are ≥ 0, never −0).
    let (b_o, b_e) = (l_o * a_o, l_e * a_e);
    let d = b_o + b_e;
    let ok = d > 1e-12;
    let s = (a_o + a_e).max(1e-12);
    let (den, o, e) = if ok { (d, b_o, b_e) } else { (s, a_o, a_e) };
    let (inv, statics_inv) = (1.0 / den, den / (o + e).max(f64::MIN_POSITIVE));
    to_newborn(o * inv, e * inv, statics_inv, k_app)
}

/// The dynamic mass of a cell after the update, for the draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicCell {
    /// Row-major cell index.
    pub cell: u32,
    /// Σw of the cell's particles after the update.
    pub existing: f64,
    /// The update's weight factor: the particles' weights after the update are their
    /// stored weights times this (the draw applies it; the weights are not rewritten).
    pub factor: f64,
    /// Mass newly identified as dynamic (to become unknown-velocity particles).
    pub newborn: f64,
}

impl DynamicCell {
    /// The cell's dynamic mass to draw: existing plus newborn.
    pub fn mass(&self) -> f64 {
        self.existing + self.newborn
    }
}

/// Σ of f32 values in f64, in four interleaved partial sums (a single running sum makes
/// every addition wait for the previous one).
pub(crate) fn sum_f64(v: &[f32]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut quads = v.chunks_exact(4);
    for q in &mut quads {
        for (a, &x) in acc.iter_mut().zip(q) {
            *a += f64::from(x);
        }
    }
    let tail: f64 = quads.remainder().iter().map(|&x| f64::from(x)).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Cells per parallel work item.
const CHUNK: usize = 4096;

/// Updates every cell; returns the cells with particles or newborn mass, sorted by cell.
/// After the grid has moved, the cells are slots ([`crate::window`]) and the measurement
/// and prior are taken in slot order.
pub fn update_cells(h: &mut Hbof, input: &TrackerInput<'_>) -> Vec<DynamicCell> {
    let eps = h.params.epsilon;
    let (z, prior): (Cow<[CellMass]>, Cow<[Mass]>) = match h.window.slot_order(input.measurement) {
        None => (input.measurement.into(), input.prior.into()),
        Some(order) => {
            let (z, prior): (Vec<CellMass>, Vec<Mass>) = order
                .into_iter()
                .map(|(slot, k)| {
                    let k = k as usize;
                    let m = CellMass {
                        index: slot,
                        mass: input.measurement[k].mass,
                    };
                    (m, input.prior.get(k).copied().unwrap_or(Mass::VACUOUS))
                })
                .unzip();
            (z.into(), prior.into())
        }
    };
    let (z, prior) = (&z[..], &prior[..]);
    let start = &h.cell_start;
    let w = &h.particles.w;
    h.p_occ0
        .par_chunks_mut(CHUNK)
        .zip(h.p_emp0.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(k, (occ, emp))| {
            let c0 = k * CHUNK;
            let chunk = Chunk {
                c0,
                start: &start[c0..c0 + occ.len() + 1],
                occ,
                emp,
                w,
            };
            // The measurement's first entry at or after c0 (z is sorted and unique, so an
            // entry c0 at position c0 means every earlier cell is measured).
            let zi = if z.get(c0).is_some_and(|m| m.index as usize == c0) {
                c0
            } else {
                z.partition_point(|m| (m.index as usize) < c0)
            };
            let len = chunk.occ.len();
            // A chunk measured in every cell (the usual case with swept free space) reads
            // the measurement and prior side by side, without matching indices.
            if zi + len <= z.len().min(prior.len())
                && z[zi + len - 1].index as usize == c0 + len - 1
            {
                chunk.update_dense(&z[zi..zi + len], &prior[zi..zi + len], eps)
            } else {
                chunk.update_sparse(&z[zi..], prior.get(zi..).unwrap_or(&[]), eps)
            }
        })
        .collect::<Vec<_>>()
        .concat()
}

/// One parallel work item of [`update_cells`]: consecutive cells from `c0`, their static
/// parts, their particle ranges (`start`, slots in `w`) and all particle weights.
struct Chunk<'a> {
    c0: usize,
    start: &'a [u32],
    occ: &'a mut [f32],
    emp: &'a mut [f32],
    w: &'a [f32],
}

impl Chunk<'_> {
    /// The full update of local cell `j` with likelihoods and K_App. Returns the cell's
    /// dynamic mass after the update, the weight factor and its newborn mass.
    fn update_one(
        &mut self,
        j: usize,
        (l_o, l_e, k_app): (f64, f64, f64),
        eps: f64,
    ) -> DynamicCell {
        let (a, b) = (self.start[j] as usize, self.start[j + 1] as usize);
        let dynamic = sum_f64(&self.w[a..b]);
        let (o, e, factor, newborn) = update_math(
            f64::from(self.occ[j]),
            f64::from(self.emp[j]),
            dynamic,
            l_o,
            l_e,
            k_app,
            eps,
        );
        self.occ[j] = o as f32;
        self.emp[j] = e as f32;
        DynamicCell {
            cell: (self.c0 + j) as u32,
            existing: factor * dynamic,
            factor,
            newborn,
        }
    }

    /// Every cell measured: `z` and `prior` are aligned with the chunk's cells. The cells
    /// without particles — nearly all — go through one loop without branches on the
    /// particles, so consecutive cells' arithmetic overlaps; the few cells with particles
    /// are updated first, on their own, and their results put back afterwards.
    fn update_dense(mut self, z: &[CellMass], prior: &[Mass], eps: f64) -> Vec<DynamicCell> {
        let len = self.occ.len();
        let mut with_particles = Vec::new();
        for j in (0..len).filter(|&j| self.start[j + 1] > self.start[j]) {
            let d = self.update_one(j, likelihoods((z[j].mass, prior[j])), eps);
            with_particles.push((j, self.occ[j], self.emp[j], d));
        }
        let mut newborn = vec![0.0f64; len];
        for j in 0..len {
            let (l_o, l_e, k_app) = likelihoods((z[j].mass, prior[j]));
            let (o, e, nb) = static_math(
                f64::from(self.occ[j]),
                f64::from(self.emp[j]),
                l_o,
                l_e,
                k_app,
                eps,
            );
            self.occ[j] = o as f32;
            self.emp[j] = e as f32;
            newborn[j] = nb;
        }
        // Put back the cells with particles, merged with the newborn-only cells.
        let mut out = Vec::with_capacity(with_particles.len());
        let mut next = 0;
        for &(j, o, e, d) in &with_particles {
            out.extend(self.newborn_only(&newborn[next..j], next));
            self.occ[j] = o;
            self.emp[j] = e;
            out.push(d);
            next = j + 1;
        }
        out.extend(self.newborn_only(&newborn[next..], next));
        out
    }

    /// The cells of `newborn` (local cells from `from` on) with newborn mass.
    fn newborn_only<'b>(
        &self,
        newborn: &'b [f64],
        from: usize,
    ) -> impl Iterator<Item = DynamicCell> + 'b {
        let c0 = self.c0 + from;
        newborn
            .iter()
            .enumerate()
            .filter(|(_, &m)| m > 0.0)
            .map(move |(j, &m)| DynamicCell {
                cell: (c0 + j) as u32,
                existing: 0.0,
                factor: 0.0,
                newborn: m,
            })
    }

    /// The general case: `z` (sorted by cell, from this chunk's first cell on) and its
    /// `prior` are matched to the cells; a cell without measurement is updated as one with
    /// the vacuous measurement (likelihoods 1, no appearing conflict), and skipped when
    /// that changes nothing (ε = 0, no particles).
    fn update_sparse(mut self, z: &[CellMass], prior: &[Mass], eps: f64) -> Vec<DynamicCell> {
        let mut born = Vec::new();
        let mut zi = 0;
        for j in 0..self.occ.len() {
            let c = self.c0 + j;
            let lik = if zi < z.len() && z[zi].index as usize == c {
                zi += 1;
                let pr = prior.get(zi - 1).copied().unwrap_or(Mass::VACUOUS);
                likelihoods((z[zi - 1].mass, pr))
            } else if self.start[j + 1] == self.start[j] && eps == 0.0 {
                continue;
            } else {
                (1.0, 1.0, 0.0)
            };
            let d = self.update_one(j, lik, eps);
            if d.newborn > 0.0 || self.start[j + 1] > self.start[j] {
                born.push(d);
            }
        }
        born
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridGeometry;
    use crate::hbof::HbofParams;
    use crate::particles::Particles;
    use rand::{Rng, SeedableRng};

    /// Every cell of `update_cells` — dense chunks, sparse chunks, cells with and without
    /// particles — against [`update_cell`] on the same inputs.
    #[test]
    fn every_cell_is_updated_as_update_cell_says() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            resolution: 0.1,
            width: 100,
            height: 100, // 10,000 cells: two full chunks and a partial one
        };
        let mut rng = rand::rngs::SmallRng::seed_from_u64(11);
        let mut h = Hbof::new(g, HbofParams::default());
        let mut p = Particles::default();
        for _ in 0..3000 {
            let (x, y) = (rng.random_range(3.0..6.0), rng.random_range(0.0..10.0));
            p.push(x, y, 0.0, 0.0, rng.random_range(0.0..0.001));
        }
        h.set_particles(p);
        for c in 0..g.len() {
            let o = rng.random_range(0.0..0.5f32);
            h.p_occ0[c] = o;
            h.p_emp0[c] = (1.0 - o - h.dynamic_mass(c) as f32) * rng.random_range(0.0..1.0);
        }
        // One measured mass in five has no occupied mass (no newborn mass: the cell is
        // listed only if it has particles).
        let mass = |rng: &mut rand::rngs::SmallRng| {
            let o = if rng.random_bool(0.2) {
                0.0
            } else {
                rng.random_range(0.0..1.0)
            };
            Mass::new(o, (1.0 - o) * rng.random_range(0.0..1.0))
        };
        // Which cells are measured: (1) chunk 0 everywhere (dense), chunk 1 in every third
        // cell, chunk 2 not; (2) chunk 0 but one cell and chunk 1 but two, so a chunk's
        // last measured entry is the next chunk's first or second cell and its first cell
        // is measured at another position than its index; chunk 2 in its first two cells,
        // then every third.
        let patterns: [Vec<usize>; 2] = [
            (0..CHUNK).chain((CHUNK..2 * CHUNK).step_by(3)).collect(),
            (0..g.len())
                .filter(|&c| match c / CHUNK {
                    0 => c != 1000,
                    1 => c != 5000 && c != 5001,
                    _ => c < 2 * CHUNK + 2 || c % 3 == 0,
                })
                .collect(),
        ];
        for (cells, eps) in patterns.iter().flat_map(|p| [(p, 0.0), (p, 0.02)]) {
            let (z, prior): (Vec<CellMass>, Vec<Mass>) = cells
                .iter()
                .map(|&c| {
                    let m = CellMass {
                        index: c as u32,
                        mass: mass(&mut rng),
                    };
                    (m, mass(&mut rng))
                })
                .unzip();
            let mut after = Hbof::new(
                g,
                HbofParams {
                    epsilon: eps,
                    ..Default::default()
                },
            );
            after.p_occ0.clone_from(&h.p_occ0);
            after.p_emp0.clone_from(&h.p_emp0);
            after.set_particles(h.particles.clone());
            assert_eq!(after.particles, h.particles);
            assert_eq!(after.cell_start, h.cell_start);
            let input = TrackerInput {
                measurement: &z,
                prior: &prior,
                dt: 0.1,
            };
            let cells = update_cells(&mut after, &input);
            let mut listed = cells.iter().peekable();
            for c in 0..g.len() {
                let meas = z
                    .binary_search_by_key(&(c as u32), |m| m.index)
                    .ok()
                    .map(|k| (z[k].mass, prior[k]));
                let dynamic =
                    sum_f64(&h.particles.w[h.cell_start[c] as usize..h.cell_start[c + 1] as usize]);
                let u = update_cell(
                    f64::from(h.p_occ0[c]),
                    f64::from(h.p_emp0[c]),
                    dynamic,
                    meas,
                    eps,
                );
                if meas.is_none() && dynamic == 0.0 && eps == 0.0 {
                    assert_eq!(after.p_occ0[c], h.p_occ0[c]);
                } else {
                    assert_eq!(after.p_occ0[c], u.p_occ0 as f32, "cell {c}, ε {eps}");
                    assert_eq!(after.p_emp0[c], u.p_emp0 as f32, "cell {c}, ε {eps}");
                }
                let has_particles = h.cell_start[c + 1] > h.cell_start[c];
                if has_particles || u.newborn > 0.0 {
                    let d = listed.next().expect("a listed cell");
                    assert_eq!(d.cell as usize, c);
                    assert_eq!(d.newborn, u.newborn, "cell {c}");
                    assert!((d.existing - u.weight_factor * dynamic).abs() < 1e-15);
                }
            }
            assert!(listed.next().is_none());
        }
    }

    #[test]
    fn static_update_against_a_hand_computation() {
        // p_occ0 = 0.3, p_emp0 = 0.5, Σw = 0.2, ε = 0.1.
        // α_o = 0.3·0.9 + 0.5·0.1 = 0.32, α_e = 0.3·0.1 + 0.5·0.9 = 0.48, α_d = 0.18.
        // z = (0.6, 0.1, 0.3): P(Z|OCC) = 0.9, P(Z|EMP) = 0.4.
        // β_o = 0.288, β_e = 0.192, β_d = 0.162, d = 0.642.
        // Prior (0.2, 0.5, 0.3): K_App = 0.6·0.5 = 0.3 > β_d/d = 0.252336 ⇒ δ = 0.047664.
        let z = Mass::new(0.6, 0.1);
        let prior = Mass::new(0.2, 0.5);
        let u = update_cell(0.3, 0.5, 0.2, Some((z, prior)), 0.1);
        let (o, e, dy) = (0.288 / 0.642, 0.192 / 0.642, 0.162 / 0.642);
        let delta = 0.3 - dy;
        assert!((u.newborn - delta).abs() < 1e-12);
        assert!((u.p_occ0 - (o - delta * o / (o + e))).abs() < 1e-12);
        assert!((u.p_emp0 - (e - delta * e / (o + e))).abs() < 1e-12);
        assert!((u.weight_factor - 0.9 * 0.9 / 0.642).abs() < 1e-12);
        // p_occ0 + p_emp0 + Σw + newborn = 1.
        assert!((u.p_occ0 + u.p_emp0 + 0.2 * u.weight_factor + u.newborn - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_cell_without_measurement_is_unchanged_by_the_measurement_step() {
        // With ε = 0 the prediction is the identity, so the whole update must be too.
        let u = update_cell(0.25, 0.6, 0.15, None, 0.0);
        assert!((u.p_occ0 - 0.25).abs() < 1e-12 && (u.p_emp0 - 0.6).abs() < 1e-12);
        assert!((u.weight_factor - 1.0).abs() < 1e-12 && u.newborn == 0.0);
        // A vacuous measurement is no measurement.
        let v = update_cell(
            0.25,
            0.6,
            0.15,
            Some((Mass::VACUOUS, Mass::new(0.0, 0.9))),
            0.0,
        );
        assert!((v.p_occ0 - 0.25).abs() < 1e-12 && v.newborn == 0.0);
    }

    /// A measurement in total conflict with the prediction (d = 0) leaves the prediction,
    /// normalised, and the appearing conflict still moves static mass to newborn.
    #[test]
    fn a_measurement_in_total_conflict_keeps_the_prediction() {
        // Certainly empty, measured certainly occupied where the prior was free: nothing
        // consistent (d = 0); K_App = 1 moves the whole static part to newborn.
        let u = update_cell(
            0.0,
            1.0,
            0.0,
            Some((Mass::occupied(1.0), Mass::free(1.0))),
            0.0,
        );
        assert_eq!((u.p_occ0, u.p_emp0, u.newborn), (0.0, 0.0, 1.0));
        assert_eq!(u.weight_factor, 1.0);
        // Certainly not empty (0.7 static, 0.3 dynamic), measured certainly free: the
        // prediction stays as it was, no newborn (K_App = 0).
        let v = update_cell(0.7, 0.0, 0.3, Some((Mass::free(1.0), Mass::free(1.0))), 0.0);
        assert!((v.p_occ0 - 0.7).abs() < 1e-12 && v.p_emp0 == 0.0, "{v:?}");
        assert!(
            (v.weight_factor - 1.0).abs() < 1e-12 && v.newborn == 0.0,
            "{v:?}"
        );
    }

    /// The consistency threshold of both arithmetics: at d = b_o + b_e + b_d = 1e-12
    /// exactly the measurement is taken as inconsistent and the prediction kept (0.5,
    /// 0.5); at twice it the measurement is applied (0.75, 0.25).
    #[test]
    fn consistency_threshold_is_exclusive() {
        // b_o = 0.5·l_o, b_e = 0.5·l_e = 1e-12 − b_o exactly (Sterbenz: b_o in
        // [0.5e-12, 1e-12]), so d = 1e-12 to the bit.
        let l_o = 1.5e-12;
        let l_e = 2.0 * (1e-12 - 0.5 * l_o);
        assert_eq!(0.5 * l_o + 0.5 * l_e, 1e-12);
        let (o, e, factor, newborn) = update_math(0.5, 0.5, 0.0, l_o, l_e, 0.0, 0.0);
        assert_eq!((o, e, factor, newborn), (0.5, 0.5, 1.0, 0.0));
        assert_eq!(static_math(0.5, 0.5, l_o, l_e, 0.0, 0.0), (0.5, 0.5, 0.0));
        let up = 4.0 * 1e-12;
        let (o, e, _, _) = update_math(0.5, 0.5, 0.0, up * 0.75, up * 0.25, 0.0, 0.0);
        assert!(
            (o - 0.75).abs() < 1e-12 && (e - 0.25).abs() < 1e-12,
            "{o} {e}"
        );
        let (o, e, _) = static_math(0.5, 0.5, up * 0.75, up * 0.25, 0.0, 0.0);
        assert!(
            (o - 0.75).abs() < 1e-12 && (e - 0.25).abs() < 1e-12,
            "{o} {e}"
        );
    }

    /// The four interleaved partial sums against a plain sum, for every remainder length
    /// (values exact in binary, so any order gives the same sum).
    #[test]
    fn sum_f64_is_the_plain_sum() {
        for len in 0..14 {
            let v: Vec<f32> = (0..len).map(|k| (k * k + 1) as f32 / 1024.0).collect();
            let plain: f64 = v.iter().map(|&x| f64::from(x)).sum();
            assert_eq!(sum_f64(&v), plain, "length {len}");
        }
        assert_eq!(sum_f64(&[0.5, -0.25, 2.0, 1.0, 0.125]), 3.375);
    }

    /// The branch-free arithmetic equals the general one bit for bit also where the
    /// random cases never go: total conflict, a static part below 1e-12, an empty cell,
    /// no appearing conflict.
    #[test]
    fn static_arithmetic_matches_the_general_one_at_the_edges() {
        let certain_o = Mass::occupied(1.0);
        for (occ, emp, z, prior, eps) in [
            (0.0, 1.0, certain_o, Mass::free(1.0), 0.0),
            (0.0, 1e-13, certain_o, Mass::free(1.0), 0.0),
            (0.0, 1e-13, certain_o, Mass::free(0.5), 0.0),
            (0.0, 0.0, certain_o, Mass::free(1.0), 0.0),
            (0.0, 0.0, Mass::new(0.3, 0.3), Mass::free(1.0), 0.1),
            (0.6, 0.4, Mass::free(0.7), Mass::free(1.0), 0.05),
            (0.6, 0.4, Mass::VACUOUS, Mass::free(1.0), 0.0),
        ] {
            let (l_o, l_e, k_app) = likelihoods((z, prior));
            let (o, e, _, nb) = update_math(occ, emp, 0.0, l_o, l_e, k_app, eps);
            let (o2, e2, nb2) = static_math(occ, emp, l_o, l_e, k_app, eps);
            let case = format!("{occ} {emp} {z:?} {prior:?} {eps}");
            assert_eq!(o.to_bits(), o2.to_bits(), "{case}");
            assert_eq!(e.to_bits(), e2.to_bits(), "{case}");
            assert_eq!(nb.to_bits(), nb2.to_bits(), "{case}");
            assert!(o.is_finite() && e.is_finite() && nb.is_finite(), "{case}");
        }
        // A static part of 1e-13 measured certainly occupied where the prior was free:
        // normalised to 0.1 of empty, all of it newborn.
        let (o, e, nb) = static_math(0.0, 1e-13, 1.0, 0.0, 1.0, 0.0);
        assert_eq!((o, e), (0.0, 0.0));
        assert!((nb - 0.1).abs() < 1e-12, "{nb}");
        let (_, e, nb) = static_math(0.0, 1e-13, 1.0, 0.0, 0.05, 0.0);
        assert!(
            (e - 0.05).abs() < 1e-12 && (nb - 0.05).abs() < 1e-12,
            "{e} {nb}"
        );
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config { rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed), ..proptest::test_runner::Config::default() })]
        /// The branch-free arithmetic of cells without particles gives the general
        /// arithmetic's results bit for bit, so a cell's update does not depend on which
        /// loop ran it.
        #[test]
        fn static_arithmetic_matches_the_general_one(
            occ in 0.0f64..1.0,
            share in 0.0f64..1.0,
            z_occ in 0.0f64..1.0,
            z_share in 0.0f64..1.0,
            p_free in 0.0f64..1.0,
            eps in 0.0f64..0.5,
        ) {
            let emp = (1.0 - occ) * share;
            let z = Mass::new(z_occ, (1.0 - z_occ) * z_share);
            let (l_o, l_e, k_app) = likelihoods((z, Mass::new(0.0, p_free)));
            let (o, e, _, nb) = update_math(occ, emp, 0.0, l_o, l_e, k_app, eps);
            let (o2, e2, nb2) = static_math(occ, emp, l_o, l_e, k_app, eps);
            proptest::prop_assert_eq!(o.to_bits(), o2.to_bits());
            proptest::prop_assert_eq!(e.to_bits(), e2.to_bits());
            proptest::prop_assert_eq!(nb.to_bits(), nb2.to_bits());
        }
    }
}
