//! The per-cell update (thesis Eq. 3.7, 3.9–3.11) and dynamics identification (Eq. 3.2).

use rayon::prelude::*;

use super::{Hbof, TrackerInput};
use crate::mass::Mass;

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
/// and P(Z|EMP) ∝ m_z(F) + m_z(Ω) (SPEC §4 decision), normalised by d = Σβ; without a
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
    let a_o = p_occ0 * (1.0 - epsilon) + p_emp0 * epsilon;
    let a_e = p_occ0 * epsilon + p_emp0 * (1.0 - epsilon);
    let a_d = dynamic * (1.0 - epsilon);
    let (l_o, l_e) = z.map_or((1.0, 1.0), |(m, _)| {
        (m.plausibility_occupied(), m.plausibility_free())
    });
    let (b_o, b_e, b_d) = (l_o * a_o, l_e * a_e, l_o * a_d);
    let d = b_o + b_e + b_d;
    let (mut o, mut e, factor, dyn_after) = if d > 1e-12 {
        (b_o / d, b_e / d, (1.0 - epsilon) * l_o / d, b_d / d)
    } else {
        // Nothing is consistent with the measurement (cannot happen with masses summing
        // to one): keep the prediction.
        let s = (a_o + a_e + a_d).max(1e-12);
        (a_o / s, a_e / s, (1.0 - epsilon) / s, a_d / s)
    };
    let mut newborn = 0.0;
    if let Some((m, prior)) = z {
        let k_app = m.occupied * prior.free;
        let statics = o + e;
        if k_app > dyn_after && statics > 0.0 {
            let delta = (k_app - dyn_after).min(statics);
            o -= delta * o / statics;
            e -= delta * e / statics;
            newborn = delta;
        }
    }
    CellUpdate {
        p_occ0: o.max(0.0),
        p_emp0: e.max(0.0),
        weight_factor: factor,
        newborn,
    }
}

/// Cells per parallel work item.
const CHUNK: usize = 4096;

/// Updates every cell; returns the (cell, newborn mass) pairs, sorted by cell.
pub fn update_cells(h: &mut Hbof, input: &TrackerInput<'_>) -> Vec<(u32, f64)> {
    let n = h.geometry.len();
    let eps = h.params.epsilon;
    let z = input.measurement;
    let prior = input.prior;
    let start = &h.cell_start;
    // Split the particle weights at chunk boundaries so chunks own their particles.
    let mut weights: Vec<&mut [f32]> = Vec::with_capacity(n.div_ceil(CHUNK));
    let mut rest: &mut [f32] = &mut h.scratch.sorted_w;
    for c0 in (0..n).step_by(CHUNK) {
        let c1 = (c0 + CHUNK).min(n);
        let len = (start[c1] - start[c0]) as usize;
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(len);
        weights.push(head);
        rest = tail;
    }
    h.p_occ0
        .par_chunks_mut(CHUNK)
        .zip(h.p_emp0.par_chunks_mut(CHUNK))
        .zip(weights.into_par_iter())
        .enumerate()
        .map(|(k, ((occ, emp), w))| {
            let c0 = k * CHUNK;
            let base = start[c0] as usize;
            let mut zi = z.partition_point(|m| (m.index as usize) < c0);
            let mut born = Vec::new();
            for j in 0..occ.len() {
                let c = c0 + j;
                let (a, b) = (start[c] as usize - base, start[c + 1] as usize - base);
                let dynamic: f64 = w[a..b].iter().map(|&v| f64::from(v)).sum();
                let meas = if zi < z.len() && z[zi].index as usize == c {
                    zi += 1;
                    Some((
                        z[zi - 1].mass,
                        prior.get(zi - 1).copied().unwrap_or(Mass::VACUOUS),
                    ))
                } else {
                    None
                };
                if meas.is_none() && b == a && eps == 0.0 {
                    continue;
                }
                let u = update_cell(f64::from(occ[j]), f64::from(emp[j]), dynamic, meas, eps);
                occ[j] = u.p_occ0 as f32;
                emp[j] = u.p_emp0 as f32;
                let f = u.weight_factor as f32;
                w[a..b].iter_mut().for_each(|v| *v *= f);
                if u.newborn > 0.0 {
                    born.push((c as u32, u.newborn));
                }
            }
            born
        })
        .collect::<Vec<_>>()
        .concat()
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
