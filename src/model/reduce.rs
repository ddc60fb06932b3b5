//! The reduction of a network to a first-order state-space system `x' = A x + g z_r` that
//! stays valid for massless nodes (see the module doc of [`crate::model`]).

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::Mat;

use super::{Element, Layout, Network, Terminal, Values, NODE_S, NODE_U};
use crate::numerics::dense::{add_row_times, checked_inverse_into, Dense};

/// The most nodes [`StateSpace::reduce`] reduces on the stack when all have inertance.
const FAST_NODES: usize = 8;

/// Why a grid point has no valid linear model. Becomes the row's `status`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    #[error("node {0} floats: no mass, inerter, damper or spring of non-zero value holds it")]
    Floating(String),
    #[error("the {0} matrix of nodes {1} is singular")]
    Singular(&'static str, String),
    #[error("no unique static equilibrium: a node has no stiffness path to the road")]
    NoEquilibrium,
    #[error("non-finite value in the {0}")]
    NonFinite(&'static str),
    #[error("a continuous law needs the state matrix affine in the damper value (the controlled damper between nodes with inertia); it is not here (a massless damped node, e.g. b = 0)")]
    NotAffine,
    #[error("{0}")]
    Unsupported(String),
}

/// How each node is reduced; the same for every damping mode of a point.
#[derive(Clone, Debug, PartialEq)]
pub struct Reduction {
    /// Nodes with inertance: position and velocity are states.
    pub inertial: Vec<usize>,
    /// Nodes with damping but no inertance: position is a state.
    pub damped: Vec<usize>,
    /// Nodes with neither: position condensed out.
    pub algebraic: Vec<usize>,
    /// Inertial or damped nodes with no stiffness (no spring of non-zero value): no force
    /// depends on their position, so it is not a state (its offset would be a free
    /// integration constant); their velocity still is, or follows from the others'.
    pub loose: Vec<usize>,
}

impl Reduction {
    /// Classifies the nodes from the networks of all modes (a node is damped if any mode damps it).
    pub fn classify(nets: &[Network], names: &[String]) -> Result<Reduction, PhysicsError> {
        let n = names.len();
        let (mut inertial, mut damped, mut algebraic) = (vec![], vec![], vec![]);
        for i in 0..n {
            let has = |f: &dyn Fn(&Network) -> f64| nets.iter().any(|net| f(net) > 0.0);
            if has(&|net| net.m[(i, i)]) {
                inertial.push(i);
            } else if has(&|net| net.c[(i, i)]) {
                damped.push(i);
            } else if has(&|net| net.k[(i, i)]) {
                algebraic.push(i);
            } else {
                return Err(PhysicsError::Floating(names[i].to_string()));
            }
        }
        let loose = inertial
            .iter()
            .chain(&damped)
            .copied()
            .filter(|&i| nets.iter().all(|net| net.k[(i, i)] == 0.0))
            .collect();
        Ok(Reduction {
            inertial,
            damped,
            algebraic,
            loose,
        })
    }

    /// The state: positions of the inertial nodes, their velocities, positions of the
    /// damped nodes (loose nodes have no position state).
    pub fn state_len(&self) -> usize {
        self.inertial.len() + self.damped.len() - self.loose.len() + self.inertial.len()
    }

    /// State index of the position of R node k (inertial nodes first, then damped), if any.
    fn position_state(&self, k: usize) -> Option<usize> {
        let ni = self.inertial.len();
        let node = if k < ni {
            self.inertial[k]
        } else {
            self.damped[k - ni]
        };
        if self.loose.contains(&node) {
            return None;
        }
        let held = |nodes: &[usize], upto: usize| {
            nodes[..upto]
                .iter()
                .filter(|i| !self.loose.contains(i))
                .count()
        };
        let npi = held(&self.inertial, ni);
        Some(if k < ni {
            held(&self.inertial, k)
        } else {
            npi + ni + held(&self.damped, k - ni)
        })
    }

    /// State index of the velocity of inertial node k.
    fn velocity_state(&self, k: usize) -> usize {
        let npi = self
            .inertial
            .iter()
            .filter(|i| !self.loose.contains(i))
            .count();
        npi + k
    }

    /// Whether node i has a position (loose nodes do not).
    pub fn has_position(&self, i: usize) -> bool {
        !self.loose.contains(&i)
    }
}

/// A linear time-invariant mode `x' = A x + g z_r` with output rows for node positions:
/// `q_j = pos[j] · x + pos_u[j] z_r`.
#[derive(Clone, Debug)]
pub struct StateSpace {
    pub a: Mat<f64>,
    pub g: Vec<f64>,
    pub pos: Mat<f64>,
    pub pos_u: Vec<f64>,
    /// Node velocities, `v_j = vel[j] · x + vel_u[j] z_r`.
    pub vel: Mat<f64>,
    pub vel_u: Vec<f64>,
    /// False for loose nodes, whose `pos` row is zero (no position state).
    pub has_pos: Vec<bool>,
}

fn names(layout_names: &[String], idx: &[usize]) -> String {
    idx.iter()
        .map(|&i| layout_names[i].as_str())
        .collect::<Vec<_>>()
        .join(",")
}

impl StateSpace {
    /// Reduces one mode's network. State order: positions of inertial nodes, their velocities,
    /// then positions of damped massless nodes.
    pub fn reduce(
        net: &Network,
        red: &Reduction,
        node_names: &[String],
    ) -> Result<StateSpace, PhysicsError> {
        if red.algebraic.is_empty() && red.damped.is_empty() && red.inertial.len() <= FAST_NODES {
            return StateSpace::reduce_inertial(net, red, node_names);
        }
        StateSpace::reduce_general(net, red, node_names)
    }

    /// [`StateSpace::reduce`] for any classification, on heap temporaries.
    pub(super) fn reduce_general(
        net: &Network,
        red: &Reduction,
        node_names: &[String],
    ) -> Result<StateSpace, PhysicsError> {
        let (ii, dd, aa) = (&red.inertial, &red.damped, &red.algebraic);
        let (ni, nd) = (ii.len(), dd.len());
        let nx = red.state_len();
        let n = node_names.len();
        // R = I ∪ D, in state order.
        let rr: Vec<usize> = ii.iter().chain(dd.iter()).copied().collect();
        let nr = rr.len();
        // Position of each R node as a state index (none for loose nodes, whose columns
        // of K are zero), and the velocity state of each inertial node.
        let pos_state: Vec<Option<usize>> = (0..nr).map(|k| red.position_state(k)).collect();
        let state_of_r = |k: usize| pos_state[k];
        let vel_state: Vec<usize> = (0..ni).map(|k| red.velocity_state(k)).collect();
        // `m` times the rows that pick R positions (or inertial velocities) out of the
        // state: m's columns scattered to their states. Each state is picked once, so
        // this is the product exactly.
        let scatter = |m: &Dense, to: &dyn Fn(usize) -> Option<usize>| -> Dense {
            let mut out = Dense::zeros(m.rows, nx);
            for i in 0..m.rows {
                for k in 0..m.cols {
                    if let Some(j) = to(k) {
                        out.set(i, j, m.at(i, k));
                    }
                }
            }
            out
        };
        let to_velocity = |k: usize| Some(vel_state[k]);

        // Static condensation of algebraic nodes: q_A = Kaa⁻¹ (r_A u − K_AR q_R). Without
        // algebraic nodes every term it adds is zero, and is left out (the same sums: no
        // entry of K or r is −0).
        let r_r = Dense::from_fn(nr, 1, |i, _| net.r[rr[i]]);
        let (qa_q, qa_u, k_hat, r_hat) = if aa.is_empty() {
            let none = Dense::zeros(0, nr);
            (
                none,
                Dense::zeros(0, 1),
                Dense::select(&net.k, &rr, &rr),
                r_r,
            )
        } else {
            let kaa = Dense::select(&net.k, aa, aa);
            let kaa_inv = kaa
                .checked_inverse()
                .ok_or_else(|| PhysicsError::Singular("stiffness", names(node_names, aa)))?;
            let kar = Dense::select(&net.k, aa, &rr);
            let r_a = Dense::from_fn(aa.len(), 1, |i, _| net.r[aa[i]]);
            let qa_q = kaa_inv.mul(&kar).neg(); // nA × nR
            let qa_u = kaa_inv.mul(&r_a); // nA × 1
            let kra = Dense::select(&net.k, &rr, aa);
            // K_RR − K_RA Kaa⁻¹ K_AR
            let k_hat = Dense::select(&net.k, &rr, &rr).add_scaled(1.0, &kra.mul(&qa_q));
            let r_hat = r_r.add_scaled(1.0, &kra.mul(&qa_u));
            (qa_q, qa_u, k_hat, r_hat)
        };

        // K̂ q_R as rows over x (nR × nx).
        let k_hat_x = scatter(&k_hat, &state_of_r);

        // Damped massless nodes: v_D = Cdd⁻¹ (r̂_D u − C_DI v_I − K̂_D q_R).
        let (vd_x, vd_u) = if dd.is_empty() {
            (Dense::zeros(0, nx), Dense::zeros(0, 1))
        } else {
            let cdd = Dense::select(&net.c, dd, dd);
            let cdd_inv = cdd
                .checked_inverse()
                .ok_or_else(|| PhysicsError::Singular("damping", names(node_names, dd)))?;
            let cdi = Dense::select(&net.c, dd, ii);
            let k_hat_d = Dense::from_fn(nd, nx, |i, j| k_hat_x.at(ni + i, j));
            let r_hat_d = Dense::from_fn(nd, 1, |i, _| r_hat.at(ni + i, 0));
            let vd_x = cdd_inv
                .mul(&scatter(&cdi, &to_velocity).add_scaled(1.0, &k_hat_d))
                .neg(); // nD × nx
            (vd_x, cdd_inv.mul(&r_hat_d)) // nD × 1
        };

        // Inertial nodes: a_I = Mii⁻¹ (r̂_I u − C_II v_I − C_ID v_D − K̂_I q_R) (the C_ID
        // terms left out without damped nodes, as above).
        let mii = Dense::select(&net.m, ii, ii);
        let mii_inv = mii
            .checked_inverse()
            .ok_or_else(|| PhysicsError::Singular("inertance", names(node_names, ii)))?;
        let cii = Dense::select(&net.c, ii, ii);
        let k_hat_i = Dense::from_fn(ni, nx, |i, j| k_hat_x.at(i, j));
        let r_hat_i = Dense::from_fn(ni, 1, |i, _| r_hat.at(i, 0));
        let mut force_x = scatter(&cii, &to_velocity);
        let mut force_u = r_hat_i;
        if !dd.is_empty() {
            let cid = Dense::select(&net.c, ii, dd);
            force_x = force_x.add_scaled(1.0, &cid.mul(&vd_x));
            force_u = force_u.add_scaled(-1.0, &cid.mul(&vd_u));
        }
        let force_x = force_x.add_scaled(1.0, &k_hat_i).neg();
        let ai_x = mii_inv.mul(&force_x);
        let ai_u = mii_inv.mul(&force_u);

        let mut a = Mat::<f64>::zeros(nx, nx);
        let mut g = vec![0.0; nx];
        for k in 0..ni {
            let v = vel_state[k];
            if let Some(p) = state_of_r(k) {
                a[(p, v)] = 1.0;
            }
            for j in 0..nx {
                a[(v, j)] = ai_x.at(k, j);
            }
            g[v] = ai_u.at(k, 0);
        }
        for k in 0..nd {
            if let Some(p) = state_of_r(ni + k) {
                for j in 0..nx {
                    a[(p, j)] = vd_x.at(k, j);
                }
                g[p] = vd_u.at(k, 0);
            }
        }

        let (pos, pos_u, vel, vel_u) =
            StateSpace::output_rows(red, n, (&qa_q, &qa_u), (&vd_x, &vd_u));

        let finite = a.col_iter().all(|c| c.iter().all(|x| x.is_finite()))
            && g.iter().all(|x| x.is_finite());
        if !finite {
            return Err(PhysicsError::NonFinite("state matrix"));
        }
        let has_pos = (0..n).map(|i| red.has_position(i)).collect();
        Ok(StateSpace {
            a,
            g,
            pos,
            pos_u,
            vel,
            vel_u,
            has_pos,
        })
    }

    /// Every node's position and velocity rows over the state (and their road terms), from
    /// the condensation `q_A = qa_q q_R + qa_u u` of the algebraic nodes and the damped
    /// nodes' velocities `v_D = vd_x x + vd_u u` of [`StateSpace::reduce_general`].
    fn output_rows(
        red: &Reduction,
        n: usize,
        (qa_q, qa_u): (&Dense, &Dense),
        (vd_x, vd_u): (&Dense, &Dense),
    ) -> (Mat<f64>, Vec<f64>, Mat<f64>, Vec<f64>) {
        let (ii, dd, aa) = (&red.inertial, &red.damped, &red.algebraic);
        let nx = red.state_len();
        let rr: Vec<usize> = ii.iter().chain(dd.iter()).copied().collect();
        let nr = rr.len();
        let state_of_r = |k: usize| red.position_state(k);
        let vel_state: Vec<usize> = (0..ii.len()).map(|k| red.velocity_state(k)).collect();
        // Output rows for every node's position.
        let mut pos = Mat::<f64>::zeros(n, nx);
        let mut pos_u = vec![0.0; n];
        for (k, &node) in rr.iter().enumerate() {
            if let Some(j) = state_of_r(k) {
                pos[(node, j)] = 1.0;
            }
        }
        for (k, &node) in aa.iter().enumerate() {
            for kr in 0..nr {
                if let Some(j) = state_of_r(kr) {
                    pos[(node, j)] = qa_q.at(k, kr);
                }
            }
            pos_u[node] = qa_u.at(k, 0);
        }
        // Velocity rows: inertial nodes' are states, damped nodes' follow from the state
        // (v_D above), an algebraic node's from the nodes it is condensed on (the road's own
        // rate left out: the step road is at rest after t = 0).
        let mut vel = Mat::<f64>::zeros(n, nx);
        let mut vel_u = vec![0.0; n];
        for (k, &node) in ii.iter().enumerate() {
            vel[(node, vel_state[k])] = 1.0;
        }
        for (k, &node) in dd.iter().enumerate() {
            for j in 0..nx {
                vel[(node, j)] = vd_x.at(k, j);
            }
            vel_u[node] = vd_u.at(k, 0);
        }
        for (k, &node) in aa.iter().enumerate() {
            for (kr, &src) in rr.iter().enumerate() {
                let w = qa_q.at(k, kr);
                for j in 0..nx {
                    vel[(node, j)] += w * vel[(src, j)];
                }
                vel_u[node] += w * vel_u[src];
            }
        }
        (pos, pos_u, vel, vel_u)
    }

    /// [`StateSpace::reduce`] where every node has inertance (no damped or algebraic
    /// node), on stack buffers: `a_I = M⁻¹ (r u − C v − K q)` by the same operations in the
    /// same order as the general path, so the same bits.
    pub(super) fn reduce_inertial(
        net: &Network,
        red: &Reduction,
        node_names: &[String],
    ) -> Result<StateSpace, PhysicsError> {
        const F: usize = FAST_NODES;
        let ii = &red.inertial;
        let ni = ii.len();
        let nx = red.state_len();
        let n = node_names.len();
        let (mut pos_state, mut vel_state) = ([None; F], [0usize; F]);
        for k in 0..ni {
            pos_state[k] = red.position_state(k);
            vel_state[k] = red.velocity_state(k);
        }
        let mut mii = [0.0; F * F];
        for i in 0..ni {
            for j in 0..ni {
                mii[i * ni + j] = net.m[(ii[i], ii[j])];
            }
        }
        let mut inv = [0.0; F * F];
        if !checked_inverse_into(&mii[..ni * ni], ni, &mut inv) {
            return Err(PhysicsError::Singular("inertance", names(node_names, ii)));
        }
        // The force rows −(C v + K q) over the state: C's columns scattered to the
        // velocities, K's to the positions (loose nodes have none), summed and negated as
        // the general path's `add_scaled` and `neg` do; the road's force r_I as one more
        // column, so M⁻¹ takes it in the same product.
        let w = nx + 1;
        let mut force = [0.0; F * (2 * F + 1)];
        for i in 0..ni {
            let (mut cv, mut kq) = ([0.0; 2 * F], [0.0; 2 * F]);
            for k in 0..ni {
                cv[vel_state[k]] = net.c[(ii[i], ii[k])];
                if let Some(j) = pos_state[k] {
                    kq[j] = net.k[(ii[i], ii[k])];
                }
            }
            for j in 0..nx {
                force[i * w + j] = -(cv[j] + 1.0 * kq[j]);
            }
            force[i * w + nx] = net.r[ii[i]];
        }
        let mut a = Mat::<f64>::zeros(nx, nx);
        let mut g = vec![0.0; nx];
        for i in 0..ni {
            let mut ax = [0.0; 2 * F + 1];
            add_row_times(&mut ax[..w], &inv[i * ni..(i + 1) * ni], &force[..ni * w]);
            let (ax, au) = (&ax[..nx], ax[nx]);
            let v = vel_state[i];
            if let Some(p) = pos_state[i] {
                a[(p, v)] = 1.0;
            }
            for j in 0..nx {
                a[(v, j)] = ax[j];
            }
            g[v] = au;
        }
        let mut pos = Mat::<f64>::zeros(n, nx);
        let mut vel = Mat::<f64>::zeros(n, nx);
        for (k, &node) in ii.iter().enumerate() {
            if let Some(j) = pos_state[k] {
                pos[(node, j)] = 1.0;
            }
            vel[(node, vel_state[k])] = 1.0;
        }
        let finite = a.col_iter().all(|c| c.iter().all(|x| x.is_finite()))
            && g.iter().all(|x| x.is_finite());
        if !finite {
            return Err(PhysicsError::NonFinite("state matrix"));
        }
        Ok(StateSpace {
            a,
            g,
            pos,
            pos_u: vec![0.0; n],
            vel,
            vel_u: vec![0.0; n],
            has_pos: (0..n).map(|i| red.has_position(i)).collect(),
        })
    }

    pub fn len(&self) -> usize {
        self.g.len()
    }

    /// The velocity of `from` relative to `to` as a row of the state and a road
    /// coefficient, `v = row · x + u z_r`.
    pub fn relative_velocity(&self, from: Terminal, to: Terminal) -> (Vec<f64>, f64) {
        let nx = self.a.nrows();
        let r = |t: Terminal| -> (Vec<f64>, f64) {
            match t {
                Terminal::Node(i) => ((0..nx).map(|j| self.vel[(i, j)]).collect(), self.vel_u[i]),
                Terminal::Road => (vec![0.0; nx], 0.0),
            }
        };
        let ((a, ua), (b, ub)) = (r(from), r(to));
        (a.iter().zip(&b).map(|(x, y)| x - y).collect(), ua - ub)
    }

    /// For an element with a loose terminal (no position), its stroke rate as a velocity
    /// row (the rate of a position row serves otherwise).
    pub fn loose_stroke(&self, e: &Element) -> Option<(Vec<f64>, f64)> {
        let loose = |t: Terminal| matches!(t, Terminal::Node(i) if !self.has_pos[i]);
        (loose(e.from) || loose(e.to)).then(|| self.relative_velocity(e.from, e.to))
    }

    pub fn is_empty(&self) -> bool {
        self.g.is_empty()
    }
}

/// The linear modes of one grid point: one per damper value the law can select.
#[derive(Clone, Debug)]
pub struct PointModel {
    pub layout: Layout,
    pub reduction: Reduction,
    pub modes: Vec<StateSpace>,
    pub dampers: Vec<f64>,
    /// Per mode, the state's response to the constant forces of the strut state
    /// ([`StrutState`]): `x' = A x + g z_r + forced` (zeros without them).
    pub forced: Vec<Vec<f64>>,
}

/// What a strut's nonlinear elements add to a point's network in one of their regions
/// (each region is linear): an engaged end stop, a spring `stop_k` between the sprung and
/// the unsprung mass with the constant force `stop_preload` on the sprung mass (its
/// opposite on the unsprung), and a tyre off the road, its spring gone and the static
/// load `airborne_load` (N) no longer carried, so it acts on the unsprung mass downward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StrutState {
    pub stop_k: f64,
    pub stop_preload: f64,
    pub airborne_load: Option<f64>,
}

impl StrutState {
    fn is_none(&self) -> bool {
        *self == StrutState::default()
    }
}

impl StateSpace {
    /// The one mode of a point with the controlled damper at `c` (what the frequency job
    /// needs, without a [`PointModel`]'s copy of the layout).
    pub fn of_point(layout: &Layout, values: &Values, c: f64) -> Result<Self, PhysicsError> {
        let net = layout.assemble(values, c);
        let reduction = Reduction::classify(std::slice::from_ref(&net), &layout.nodes)?;
        StateSpace::reduce(&net, &reduction, &layout.nodes)
    }

    /// Checks that the state matrix is affine in the controlled damper's value between the
    /// modes `lo` (at c_min) and `hi` (at c_max): the matrix at the band's middle is the mean
    /// of its ends, so any damper value between them is the blend of the two modes (what a
    /// continuous law integrated on the blend needs).
    pub fn check_affine(
        layout: &Layout,
        values: &Values,
        (c_lo, lo): (f64, &StateSpace),
        (c_hi, hi): (f64, &StateSpace),
    ) -> Result<(), PhysicsError> {
        let n = lo.a.nrows();
        if hi.a.nrows() != n {
            return Err(PhysicsError::NotAffine);
        }
        if c_hi <= c_lo {
            return Ok(());
        }
        let mid = StateSpace::of_point(layout, values, 0.5 * (c_lo + c_hi))?;
        if mid.a.nrows() != n {
            return Err(PhysicsError::NotAffine);
        }
        let scale = (0..n * n)
            .map(|q| hi.a[(q / n, q % n)].abs())
            .fold(1.0f64, f64::max);
        let off = (0..n * n).any(|q| {
            let (i, j) = (q / n, q % n);
            (mid.a[(i, j)] - 0.5 * (lo.a[(i, j)] + hi.a[(i, j)])).abs() > AFFINE_TOLERANCE * scale
        });
        if off {
            return Err(PhysicsError::NotAffine);
        }
        Ok(())
    }
}

/// How far (relative to the largest entry) the state matrix at the band's middle may be from
/// the mean of its ends for the model to count as affine in the damper value.
pub const AFFINE_TOLERANCE: f64 = 1e-9;

impl PointModel {
    /// Builds one mode per controlled-damper value in `dampers`.
    pub fn new(layout: &Layout, values: &Values, dampers: &[f64]) -> Result<Self, PhysicsError> {
        PointModel::with_struts(layout, values, dampers, &StrutState::default())
    }

    /// The point's modes in one region of its strut's nonlinear elements. The state is
    /// the same as without them (the reduction is the plain network's), so a march can
    /// move between regions; an engaged stop and an airborne tyre need both masses to
    /// have a position state.
    pub fn with_struts(
        layout: &Layout,
        values: &Values,
        dampers: &[f64],
        st: &StrutState,
    ) -> Result<Self, PhysicsError> {
        let nets: Vec<Network> = dampers
            .iter()
            .map(|&c| layout.assemble(values, c))
            .collect();
        let reduction = Reduction::classify(&nets, &layout.nodes)?;
        let n = layout.nodes.len();
        if !st.is_none()
            && ![NODE_S, NODE_U]
                .iter()
                .all(|i| reduction.inertial.contains(i))
        {
            return Err(PhysicsError::Unsupported(
                "end stops and tyre lift-off need the sprung and the unsprung mass to have inertia"
                    .into(),
            ));
        }
        let mut force = vec![0.0; n];
        force[NODE_S] += st.stop_preload;
        force[NODE_U] -= st.stop_preload;
        if let Some(load) = st.airborne_load {
            force[NODE_U] -= load;
        }
        let tyre = layout.tyre_stiffness(values);
        let mut modes = vec![];
        let mut forced = vec![];
        for mut net in nets {
            if st.stop_k != 0.0 {
                let k = st.stop_k;
                net.k[(NODE_S, NODE_S)] += k;
                net.k[(NODE_U, NODE_U)] += k;
                net.k[(NODE_S, NODE_U)] -= k;
                net.k[(NODE_U, NODE_S)] -= k;
            }
            if st.airborne_load.is_some() {
                net.k[(NODE_U, NODE_U)] -= tyre;
                net.r[NODE_U] -= tyre;
            }
            let ss = StateSpace::reduce(&net, &reduction, &layout.nodes)?;
            forced.push(if force.iter().all(|&f| f == 0.0) {
                vec![0.0; ss.len()]
            } else {
                // The constant forces enter as the road does, through the force vector.
                let mut by_force = net.clone();
                by_force.r = force.clone();
                StateSpace::reduce(&by_force, &reduction, &layout.nodes)?.g
            });
            modes.push(ss);
        }
        Ok(PointModel {
            layout: layout.clone(),
            reduction,
            modes,
            dampers: dampers.to_vec(),
            forced,
        })
    }
}
