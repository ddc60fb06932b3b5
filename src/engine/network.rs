//! A point's linear networks, one per road phase and strut region: the damper values the
//! law can select (times rebound_ratio on an asymmetric damper's extending side), the
//! region's stop spring and tyre, the harmonic road's exosystem appended, the test whether
//! the masses see the damper at all, and the modes' constant terms and equilibria.

use faer::Mat;

use super::guards::{BLIND_TOLERANCE, UNSTABLE_GROWTH};
use super::job::{SimError, StepJob};
use super::phase::{Exo, Phase};
use super::strut::strut_state;
use super::strut::Cfg;
use crate::comfort::{WkStates, WK_STATES};
use crate::control::Law;
use crate::model::{Param, PhysicsError, PointModel, StateSpace, StrutState, NODE_S, NODE_U};
use crate::numerics::dense::{checked_solve, dot, row_major, row_times};
use crate::numerics::eigen::eigenvalues;

/// The network of one phase and strut region: its damper values (an asymmetric damper's
/// times rebound_ratio while it extends), the region's stops and tyre, and the phase's
/// exosystem appended; with [`point_model`]'s blind flag.
pub(super) fn phase_model(
    job: &StepJob,
    phase: &Phase,
    cfg: Cfg,
    load: f64,
) -> Result<(PointModel, Vec<f64>, bool), SimError> {
    let v = &job.values;
    let side = if cfg.extend {
        v[Param::ReboundRatio.index()]
    } else {
        1.0
    };
    let dampers = match job.law {
        Law::Passive => vec![side * v[Param::C.index()]],
        _ => vec![side * v[Param::CMin.index()], side * v[Param::CMax.index()]],
    };
    let (mut pm, dampers, blind) = point_model(job, dampers, &strut_state(job, cfg, load))?;
    if phase.exo == Exo::Ramp && !cfg.air {
        // The ramp's modes take the Taylor form, which has no growth check of its own:
        // the network's modes on the road are checked here.
        for ss in &pm.modes {
            stable(&ss.a)?;
        }
    }
    if job.comfort {
        let wk = crate::comfort::Wk::new().states();
        for ss in &mut pm.modes {
            *ss = with_comfort(ss, &wk);
        }
        for f in &mut pm.forced {
            f.extend([0.0; WK_STATES]);
        }
    }
    if let Some(w) = phase.exo.matrix() {
        for ss in &mut pm.modes {
            *ss = with_exosystem(ss, w);
        }
        for f in &mut pm.forced {
            f.extend([0.0, 0.0]);
        }
    }
    Ok((pm, dampers, blind))
}

/// Fails a network whose free motion grows (max Re λ above `UNSTABLE_GROWTH` of the
/// largest |λ|, as the modal form's check).
fn stable(a: &Mat<f64>) -> Result<(), SimError> {
    let n = a.nrows();
    let lam = eigenvalues(&row_major(a.as_ref()), n).ok_or(crate::numerics::ModalError::Eigen)?;
    let grow = lam.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
    let scale = lam.iter().map(|l| l.norm()).fold(0.0, f64::max);
    if grow > UNSTABLE_GROWTH * scale.max(1.0) {
        return Err(SimError::Unstable(grow));
    }
    Ok(())
}

/// The point's modes at its damper values. c_min = 0 takes the only damping off a node
/// damped by c alone (the seed's inerter node at b = 0), so the state has another shape
/// there. If the masses do not see the damper at any positive value, the motion does not
/// depend on it at all: the point is the passive suspension (at c_max; any value gives it),
/// flagged by the returned `true`.
pub(super) fn point_model(
    job: &StepJob,
    dampers: Vec<f64>,
    st: &StrutState,
) -> Result<(PointModel, Vec<f64>, bool), SimError> {
    let v = &job.values;
    match PointModel::with_struts(&job.layout, v, &dampers, st) {
        Err(PhysicsError::Singular("damping", nodes))
            if dampers.len() == 2 && dampers[0] == 0.0 && dampers[1] > 0.0 =>
        {
            let alt = vec![dampers[1], 2.0 * dampers[1]];
            let pm = PointModel::with_struts(&job.layout, v, &alt, st)?;
            if !masses_blind(&pm, job.height) {
                return Err(PhysicsError::Singular("damping", nodes).into());
            }
            Ok((pm, alt, true))
        }
        r => Ok((r?, dampers, false)),
    }
}

/// Whether the motion of the masses is the same under every damper value: the rows
/// z·A^k (and their road terms) of z_s and z_u agree between the modes up to order n, so
/// the damper's branch carries no force to them (the inerter node of the seed's ISD at
/// b = 0, held by k2 and c alone).
pub(super) fn masses_blind(pm: &PointModel, h: f64) -> bool {
    let nx = pm.modes[0].a.nrows();
    let (m0, m1) = (&pm.modes[0], &pm.modes[1]);
    let entries = |m: &crate::model::StateSpace| {
        (0..nx * nx)
            .map(|k| m.a[(k / nx, k % nx)].abs())
            .fold(0.0, f64::max)
    };
    let scale = entries(m0).max(entries(m1)).max(1.0);
    let (g0, g1) = (affine(pm, 0, h), affine(pm, 1, h));
    let g_scale = g0.iter().map(|v| v.abs()).fold(0.0, f64::max);
    [NODE_S, NODE_U].into_iter().all(|node| {
        let mut r0: Vec<f64> = (0..nx).map(|j| m0.pos[(node, j)]).collect();
        let mut r1 = r0.clone();
        let mut norm = 1.0;
        for _ in 0..=nx {
            let (c0, c1) = (dot(&r0, &g0), dot(&r1, &g1));
            let rows_agree = r0
                .iter()
                .zip(&r1)
                .all(|(a, b)| (a - b).abs() <= BLIND_TOLERANCE * norm);
            if !rows_agree || (c0 - c1).abs() > BLIND_TOLERANCE * norm * g_scale {
                return false;
            }
            r0 = row_times(&r0, &m0.a);
            r1 = row_times(&r1, &m1.a);
            norm *= scale;
        }
        true
    })
}

/// One mode's state space with the road's exosystem `w' = W w` appended (the road meets the
/// network through springs only, `Layout::check`, so z_r is its whole input):
/// `x' = A x + g (h + w₁)`. Node positions and velocities read w₁ as they read the road
/// (pos_u, vel_u); g stays the input of the constant level h.
pub(super) fn with_exosystem(ss: &StateSpace, w: [[f64; 2]; 2]) -> StateSpace {
    let n = ss.a.nrows();
    let m = n + 2;
    let a = Mat::from_fn(m, m, |i, j| match (i, j) {
        _ if i < n && j < n => ss.a[(i, j)],
        _ if i < n && j == n => ss.g[i],
        _ if i >= n && j >= n => w[i - n][j - n],
        _ => 0.0,
    });
    let mut g = ss.g.clone();
    g.extend([0.0, 0.0]);
    let nodes = ss.pos.nrows();
    let widen = |p: &Mat<f64>, u: &[f64]| {
        Mat::from_fn(nodes, m, |i, j| match j {
            _ if j < n => p[(i, j)],
            _ if j == n => u[i],
            _ => 0.0,
        })
    };
    StateSpace {
        a,
        g,
        pos: widen(&ss.pos, &ss.pos_u),
        pos_u: ss.pos_u.clone(),
        vel: widen(&ss.vel, &ss.vel_u),
        vel_u: ss.vel_u.clone(),
        has_pos: ss.has_pos.clone(),
    }
}

/// One mode's state space with the Wk filter's states appended, driven by the body's
/// position `z_s = pos_s · x + pos_u,s z_r` ([`crate::comfort::WkStates`]). Nothing reads them
/// back: the block is lower triangular, so the modes' spectra gain the filter's poles and
/// the masses move as before.
pub(super) fn with_comfort(ss: &StateSpace, wk: &WkStates) -> StateSpace {
    let n = ss.a.nrows();
    let m = n + WK_STATES;
    let a = Mat::from_fn(m, m, |i, j| match (i, j) {
        _ if i < n && j < n => ss.a[(i, j)],
        _ if i < n => 0.0,
        _ if j < n => wk.b[i - n] * ss.pos[(NODE_S, j)],
        _ => wk.a[(i - n) * WK_STATES + (j - n)],
    });
    let mut g = ss.g.clone();
    g.extend(wk.b.iter().map(|b| b * ss.pos_u[NODE_S]));
    let nodes = ss.pos.nrows();
    let widen = |p: &Mat<f64>| Mat::from_fn(nodes, m, |i, j| if j < n { p[(i, j)] } else { 0.0 });
    StateSpace {
        a,
        g,
        pos: widen(&ss.pos),
        pos_u: ss.pos_u.clone(),
        vel: widen(&ss.vel),
        vel_u: ss.vel_u.clone(),
        has_pos: ss.has_pos.clone(),
    }
}

/// Mode k's constant term: the road level's input plus the strut's constant forces.
pub(super) fn affine(pm: &PointModel, k: usize, h: f64) -> Vec<f64> {
    pm.modes[k]
        .g
        .iter()
        .zip(&pm.forced[k])
        .map(|(g, f)| g * h + f)
        .collect()
}

pub(super) fn equilibrium(a: &Mat<f64>, g: &[f64]) -> Result<Vec<f64>, SimError> {
    // A tiny mass scales its rows of A by 1/m (k_t/m_u = 2e11 at m_u = 1e-6): where the
    // plain solve cannot vouch for its answer, the rows scaled to unit size can.
    let x = checked_solve(a, g)
        .or_else(|| {
            let n = a.nrows();
            let scale: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| a[(i, j)].abs()).fold(0.0, f64::max))
                .collect();
            if scale.contains(&0.0) {
                return None;
            }
            let scaled = Mat::from_fn(n, n, |i, j| a[(i, j)] / scale[i]);
            let rhs: Vec<f64> = (0..n).map(|i| g[i] / scale[i]).collect();
            checked_solve(&scaled, &rhs)
        })
        .ok_or(PhysicsError::NoEquilibrium)?;
    Ok(x.into_iter().map(|v| -v).collect())
}
