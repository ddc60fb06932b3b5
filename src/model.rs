//! Suspensions as data: a mechanical network of two-terminal elements (spring, damper, inerter)
//! between named nodes, its assembly into M, C, K and the road input, and its reduction to a
//! first-order state-space system `x' = A x + g z_r` that stays valid for massless nodes.
//!
//! The nodes are the sprung mass `s`, the unsprung mass `u`, internal massless nodes (the
//! inerter node `b` of the ISD layout) and the prescribed road. A layout is a table entry
//! ([`Layout`]); the seed's ISD strut and the conventional spring-damper are presets of it.
//!
//! Massless nodes are reduced exactly, without regularisation:
//! - a node with inertance (a mass, or an inerter of non-zero value) keeps position and velocity
//!   as states;
//! - a node without inertance but with damping keeps only its position (a first-order state):
//!   its velocity follows from the force balance `C v + K q = f` at that node;
//! - a node with neither is algebraic: its position is condensed out of the stiffness matrix.
//!
//! So `b = 0` turns the ISD inerter node into a first-order node whose branch carries no force,
//! and no singular matrix is ever inverted. A node with no element of non-zero value at all
//! (it floats) is reported as a [`PhysicsError`], which becomes a status row, not a crash.

// Small dense kernels: explicit indices read closer to the formulas.
#![allow(clippy::needless_range_loop)]

use faer::Mat;

/// A model parameter. Values are SI: kg, N/m, Ns/m.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Param {
    Ms,
    Mu,
    Kt,
    K1,
    K2,
    C,
    B,
    CMin,
    CMax,
    /// The skyhook gain of the continuous laws, Ns/m.
    CSky,
    /// The groundhook gain, Ns/m.
    CGnd,
    /// The hybrid law's blend: 1 is skyhook, 0 groundhook.
    Alpha,
    /// The mixed SH–ADD law's crossover frequency, rad/s.
    OmegaX,
    /// The on-off law's dead band on the relative velocity, m/s: c_max only where
    /// |v_rel| exceeds it.
    DeadBand,
}

/// What a parameter measures; decides its validation and unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    Mass,
    Stiffness,
    Damping,
    Inertance,
    /// A dimensionless fraction in [0, 1].
    Ratio,
    /// An angular frequency, rad/s.
    Frequency,
    /// A velocity, m/s (zero or more).
    Velocity,
}

impl Quantity {
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Mass | Quantity::Inertance => "kg",
            Quantity::Stiffness => "N/m",
            Quantity::Damping => "Ns/m",
            Quantity::Ratio => "1",
            Quantity::Frequency => "rad/s",
            Quantity::Velocity => "m/s",
        }
    }
}

impl Param {
    pub const ALL: [Param; 14] = [
        Param::Ms,
        Param::Mu,
        Param::Kt,
        Param::K1,
        Param::K2,
        Param::C,
        Param::B,
        Param::CMin,
        Param::CMax,
        Param::CSky,
        Param::CGnd,
        Param::Alpha,
        Param::OmegaX,
        Param::DeadBand,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Param::Ms => "m_s",
            Param::Mu => "m_u",
            Param::Kt => "k_t",
            Param::K1 => "k1",
            Param::K2 => "k2",
            Param::C => "c",
            Param::B => "b",
            Param::CMin => "c_min",
            Param::CMax => "c_max",
            Param::CSky => "c_sky",
            Param::CGnd => "c_gnd",
            Param::Alpha => "alpha",
            Param::OmegaX => "omega_x",
            Param::DeadBand => "dead_band",
        }
    }

    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The seed study's Table 1.
    pub fn default_value(self) -> f64 {
        match self {
            Param::Ms => 350.0,
            Param::Mu => 50.0,
            Param::Kt => 200_000.0,
            Param::K1 => 42_000.0,
            Param::K2 => 10_000.0,
            Param::C => 944.0,
            Param::B => 220.0,
            Param::CMin => 800.0,
            Param::CMax => 1500.0,
            // Not in the seed: gains of the order of the damper's band, an even blend.
            Param::CSky => 2500.0,
            Param::CGnd => 2500.0,
            Param::Alpha => 0.5,
            // The tyre over the total mass, sqrt(k_t / (m_s + m_u)) = 22.4 rad/s, rounded.
            Param::OmegaX => 22.0,
            // No dead band: the seed's law.
            Param::DeadBand => 0.0,
        }
    }

    pub fn quantity(self) -> Quantity {
        match self {
            Param::Ms | Param::Mu => Quantity::Mass,
            Param::Kt | Param::K1 | Param::K2 => Quantity::Stiffness,
            Param::C | Param::CMin | Param::CMax | Param::CSky | Param::CGnd => Quantity::Damping,
            Param::Alpha => Quantity::Ratio,
            Param::OmegaX => Quantity::Frequency,
            Param::DeadBand => Quantity::Velocity,
            Param::B => Quantity::Inertance,
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// Slots for a custom network's own parameters (`[model.params]`), after the [`Param`]s.
pub const OWN_SLOTS: usize = 8;
/// The slot of own parameter k is `OWN_BASE + k`.
pub const OWN_BASE: usize = Param::ALL.len();

/// One value per [`Param`], indexed by [`Param::index`], then the own parameters' slots.
pub type Values = [f64; OWN_BASE + OWN_SLOTS];

pub fn default_values() -> Values {
    let mut v = [0.0; OWN_BASE + OWN_SLOTS];
    for p in Param::ALL {
        v[p.index()] = p.default_value();
    }
    v
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElementKind {
    Spring,
    Damper,
    Inerter,
}

/// One end of an element: a node of the layout or the road.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Terminal {
    Node(usize),
    Road,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Element {
    pub kind: ElementKind,
    pub from: Terminal,
    pub to: Terminal,
    /// The slot of the value in [`Values`]: a [`Param`]'s index or an own parameter's.
    pub value: usize,
}

/// Node 0 is always the sprung mass `s`, node 1 the unsprung mass `u`.
pub const NODE_S: usize = 0;
pub const NODE_U: usize = 1;

/// A suspension layout: nodes, the masses on them and the elements between them.
/// The damper whose value is [`Param::C`] is the one the damping law controls.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub name: String,
    pub nodes: Vec<String>,
    pub masses: Vec<(usize, Param)>,
    pub elements: Vec<Element>,
}

fn owned(n: &[&str]) -> Vec<String> {
    n.iter().map(|s| s.to_string()).collect()
}

fn el(kind: ElementKind, from: Terminal, to: Terminal, value: Param) -> Element {
    Element {
        kind,
        from,
        to,
        value: value.index(),
    }
}

impl Layout {
    pub const PRESETS: [&'static str; 5] = [
        "shen-isd",
        "conventional",
        "parallel-inerter",
        "series-inerter",
        "centring-inerter",
    ];

    pub fn preset(name: &str) -> Option<Layout> {
        use ElementKind::*;
        use Terminal::*;
        let (s, u) = (Node(NODE_S), Node(NODE_U));
        let masses = vec![(NODE_S, Param::Ms), (NODE_U, Param::Mu)];
        match name {
            // k1 between the masses; k2 ‖ c from s to the inerter node b; inerter b from b to u.
            "shen-isd" => Some(Layout {
                name: "shen-isd".into(),
                nodes: owned(&["s", "u", "b"]),
                masses,
                elements: vec![
                    el(Spring, s, u, Param::K1),
                    el(Spring, s, Node(2), Param::K2),
                    el(Damper, s, Node(2), Param::C),
                    el(Inerter, Node(2), u, Param::B),
                    el(Spring, u, Road, Param::Kt),
                ],
            }),
            "conventional" => Some(Layout {
                name: "conventional".into(),
                nodes: owned(&["s", "u"]),
                masses,
                elements: vec![
                    el(Spring, s, u, Param::K1),
                    el(Damper, s, u, Param::C),
                    el(Spring, u, Road, Param::Kt),
                ],
            }),
            // k1 ‖ c ‖ b, all between the masses (no internal node).
            "parallel-inerter" => Some(Layout {
                name: "parallel-inerter".into(),
                nodes: owned(&["s", "u"]),
                masses,
                elements: vec![
                    el(Spring, s, u, Param::K1),
                    el(Damper, s, u, Param::C),
                    el(Inerter, s, u, Param::B),
                    el(Spring, u, Road, Param::Kt),
                ],
            }),
            // k1 between the masses; in parallel, c from s to node b in series with the
            // inerter b from b to u (node b is loose: no spring holds it).
            "series-inerter" => Some(Layout {
                name: "series-inerter".into(),
                nodes: owned(&["s", "u", "b"]),
                masses,
                elements: vec![
                    el(Spring, s, u, Param::K1),
                    el(Damper, s, Node(2), Param::C),
                    el(Inerter, Node(2), u, Param::B),
                    el(Spring, u, Road, Param::Kt),
                ],
            }),
            // k1 between the masses; in parallel, c in series with the inerter b and its
            // centring spring k2 in parallel (node b between c and the pair).
            "centring-inerter" => Some(Layout {
                name: "centring-inerter".into(),
                nodes: owned(&["s", "u", "b"]),
                masses,
                elements: vec![
                    el(Spring, s, u, Param::K1),
                    el(Damper, s, Node(2), Param::C),
                    el(Inerter, Node(2), u, Param::B),
                    el(Spring, Node(2), u, Param::K2),
                    el(Spring, u, Road, Param::Kt),
                ],
            }),
            _ => None,
        }
    }

    /// The parameters this layout reads (the law adds c_min/c_max or c).
    pub fn uses(&self, p: Param) -> bool {
        self.masses.iter().any(|&(_, q)| q == p) || self.uses_slot(p.index())
    }

    /// Whether an element's value is read from slot `slot` of the values.
    pub fn uses_slot(&self, slot: usize) -> bool {
        self.elements.iter().any(|e| e.value == slot)
    }

    pub fn controlled_damper(&self) -> Option<&Element> {
        self.elements
            .iter()
            .find(|e| e.kind == ElementKind::Damper && e.value == Param::C.index())
    }

    /// The tyre: the spring between the unsprung mass and the road (0 if there is none).
    pub fn tyre_stiffness(&self, v: &Values) -> f64 {
        self.tyre_element().map(|e| v[e.value]).unwrap_or(0.0)
    }

    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n == name)
    }

    /// Assembles M, C, K and the road vector r (force on each node per metre of road height,
    /// from springs to the road) with `c` as the controlled damper's value.
    pub fn assemble(&self, v: &Values, c: f64) -> Network {
        let n = self.nodes.len();
        let mut net = Network {
            m: Mat::zeros(n, n),
            c: Mat::zeros(n, n),
            k: Mat::zeros(n, n),
            r: vec![0.0; n],
        };
        for &(node, p) in &self.masses {
            net.m[(node, node)] += v[p.index()];
        }
        for e in &self.elements {
            let value = if e.kind == ElementKind::Damper && e.value == Param::C.index() {
                c
            } else {
                v[e.value]
            };
            let mat = match e.kind {
                ElementKind::Spring => &mut net.k,
                ElementKind::Damper => &mut net.c,
                ElementKind::Inerter => &mut net.m,
            };
            match (e.from, e.to) {
                (Terminal::Node(i), Terminal::Node(j)) => {
                    mat[(i, i)] += value;
                    mat[(j, j)] += value;
                    mat[(i, j)] -= value;
                    mat[(j, i)] -= value;
                }
                (Terminal::Node(i), Terminal::Road) | (Terminal::Road, Terminal::Node(i)) => {
                    mat[(i, i)] += value;
                    if e.kind == ElementKind::Spring {
                        net.r[i] += value;
                    }
                }
                (Terminal::Road, Terminal::Road) => {}
            }
        }
        net
    }
}

/// Why a network is not a suspension respmap can compute (checked before any work).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NetworkError {
    #[error("node {0} is on a spring but has no path of springs to the road, so its position has no static equilibrium; add a spring from it toward the road or the masses")]
    NoStiffnessPath(String),
    #[error(
        "s and u are not connected by the strut (every path between them runs through the road)"
    )]
    MassesApart,
    #[error("there is no tyre: add a spring from u to road (value k_t)")]
    NoTyre,
    #[error("the law controls the damper of value c: the network needs exactly one, it has {0}")]
    ControlledDampers(usize),
    #[error("only springs may end at the road; a {0} there would need the road's velocity")]
    RoadElement(&'static str),
}

impl Layout {
    /// Checks the network's structure: the masses joined by the strut, every node held by
    /// springs, a tyre, one controlled damper, nothing but springs at the road.
    pub fn check(&self) -> Result<(), NetworkError> {
        for e in &self.elements {
            if matches!(e.to, Terminal::Road) || matches!(e.from, Terminal::Road) {
                match e.kind {
                    ElementKind::Spring => {}
                    ElementKind::Damper => return Err(NetworkError::RoadElement("damper")),
                    ElementKind::Inerter => return Err(NetworkError::RoadElement("inerter")),
                }
            }
        }
        let controlled = self
            .elements
            .iter()
            .filter(|e| e.kind == ElementKind::Damper && e.value == Param::C.index())
            .count();
        if controlled != 1 {
            return Err(NetworkError::ControlledDampers(controlled));
        }
        if self.tyre_element().is_none() {
            return Err(NetworkError::NoTyre);
        }
        let n = self.nodes.len();
        // Nodes reachable from `start` over elements that `pass` lets through (road = index n).
        let reach = |start: usize, pass: &dyn Fn(&Element) -> bool, through_road: bool| {
            let idx = |t: Terminal| match t {
                Terminal::Node(i) => i,
                Terminal::Road => n,
            };
            let mut seen = vec![false; n + 1];
            seen[start] = true;
            let mut stack = vec![start];
            while let Some(a) = stack.pop() {
                if a == n && !through_road && a != start {
                    continue;
                }
                for e in self.elements.iter().filter(|e| pass(e)) {
                    let (i, j) = (idx(e.from), idx(e.to));
                    for (x, y) in [(i, j), (j, i)] {
                        if x == a && !seen[y] {
                            seen[y] = true;
                            stack.push(y);
                        }
                    }
                }
            }
            seen
        };
        if !reach(NODE_S, &|_| true, false)[NODE_U] {
            return Err(NetworkError::MassesApart);
        }
        // A node on a spring must be held to the road by springs, or the springs float
        // (no static equilibrium). A node on no spring is loose: no force depends on its
        // position, only its velocity is tracked (inerter or damper nodes, such as the
        // middle of a series inerter–damper).
        let held = reach(n, &|e| e.kind == ElementKind::Spring, true);
        let sprung = |i: usize| {
            self.elements.iter().any(|e| {
                e.kind == ElementKind::Spring
                    && (e.from == Terminal::Node(i) || e.to == Terminal::Node(i))
            })
        };
        if let Some(i) = (0..n).find(|&i| !held[i] && sprung(i)) {
            return Err(NetworkError::NoStiffnessPath(self.nodes[i].clone()));
        }
        Ok(())
    }

    fn tyre_element(&self) -> Option<&Element> {
        self.elements.iter().find(|e| {
            e.kind == ElementKind::Spring
                && matches!(
                    (e.from, e.to),
                    (Terminal::Node(NODE_U), Terminal::Road)
                        | (Terminal::Road, Terminal::Node(NODE_U))
                )
        })
    }
}

/// `M q'' + C q' + K q = r z_r` in node coordinates.
#[derive(Clone, Debug)]
pub struct Network {
    pub m: Mat<f64>,
    pub c: Mat<f64>,
    pub k: Mat<f64>,
    pub r: Vec<f64>,
}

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

/// A small row-major matrix for the reduction's products: plain loops in a fixed order,
/// which at these sizes beat a general matrix library's set-up many times over.
#[derive(Clone, Debug)]
struct Dense {
    rows: usize,
    cols: usize,
    d: Vec<f64>,
}

impl Dense {
    fn zeros(rows: usize, cols: usize) -> Dense {
        Dense {
            rows,
            cols,
            d: vec![0.0; rows * cols],
        }
    }

    fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f64) -> Dense {
        let d = (0..rows * cols).map(|q| f(q / cols, q % cols)).collect();
        Dense { rows, cols, d }
    }

    /// The rows × cols block of `m` at the given indices.
    fn select(m: &Mat<f64>, rows: &[usize], cols: &[usize]) -> Dense {
        Dense::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        self.d[i * self.cols + j]
    }

    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.d[i * self.cols + j] = v;
    }

    fn mul(&self, o: &Dense) -> Dense {
        debug_assert_eq!(self.cols, o.rows);
        let mut out = Dense::zeros(self.rows, o.cols);
        for i in 0..self.rows {
            for k in 0..self.cols {
                let x = self.d[i * self.cols + k];
                if x == 0.0 {
                    continue;
                }
                for j in 0..o.cols {
                    out.d[i * o.cols + j] += x * o.d[k * o.cols + j];
                }
            }
        }
        out
    }

    /// self + s·o, element-wise.
    fn add_scaled(mut self, s: f64, o: &Dense) -> Dense {
        debug_assert_eq!((self.rows, self.cols), (o.rows, o.cols));
        for (x, y) in self.d.iter_mut().zip(&o.d) {
            *x += s * y;
        }
        self
    }

    fn neg(mut self) -> Dense {
        self.d.iter_mut().for_each(|x| *x = -*x);
        self
    }

    /// Inverse, or None when singular to working precision (residual of m·m⁻¹ − I above 1e-8).
    fn checked_inverse(&self) -> Option<Dense> {
        let n = self.rows;
        if n == 0 {
            return Some(Dense::zeros(0, 0));
        }
        let inv = Dense {
            rows: n,
            cols: n,
            d: crate::linalg::small_inverse(&self.d, n)?,
        };
        if !inv.d.iter().all(|x| x.is_finite()) {
            return None;
        }
        let prod = self.mul(&inv);
        let mut err: f64 = 0.0;
        for i in 0..n {
            for j in 0..n {
                let e = prod.at(i, j) - if i == j { 1.0 } else { 0.0 };
                err = err.max(e.abs());
            }
        }
        (err < 1e-8).then_some(inv)
    }
}

/// Inverse of a small matrix, or None when it is singular to working precision
/// ([`Dense::checked_inverse`]'s test).
pub fn checked_inverse(m: &Mat<f64>) -> Option<Mat<f64>> {
    let n = m.nrows();
    let inv = Dense::from_fn(n, n, |i, j| m[(i, j)]).checked_inverse()?;
    Some(Mat::from_fn(n, n, |i, j| inv.at(i, j)))
}

/// The solution of `m x = rhs`, or None when m is singular to working precision. One LU
/// factorisation; where its pivots spread by more than 1e6 (a possibly ill-conditioned m)
/// the decision is [`checked_inverse`]'s residual test.
pub fn checked_solve(m: &Mat<f64>, rhs: &[f64]) -> Option<Vec<f64>> {
    let n = m.nrows();
    if n > crate::linalg::MAX_LU {
        let inv = checked_inverse(m)?;
        return Some(
            (0..n)
                .map(|i| (0..n).map(|j| inv[(i, j)] * rhs[j]).sum())
                .collect(),
        );
    }
    let mut lu: Vec<f64> = (0..n * n).map(|q| m[(q / n, q % n)]).collect();
    let mut piv = [0usize; crate::linalg::MAX_LU];
    if !crate::linalg::lu_factor(&mut lu, &mut piv[..n], n) {
        return None;
    }
    let (lo, hi) = (0..n)
        .map(|i| lu[i * n + i].abs())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), p| {
            (lo.min(p), hi.max(p))
        });
    if lo < 1e-6 * hi {
        checked_inverse(m)?;
    }
    let mut x = rhs.to_vec();
    crate::linalg::lu_solve(&lu, &piv[..n], &mut x, n);
    x.iter().all(|v| v.is_finite()).then_some(x)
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
        let (ii, dd, aa) = (&red.inertial, &red.damped, &red.algebraic);
        let (ni, nd) = (ii.len(), dd.len());
        let nx = red.state_len();
        let n = node_names.len();
        // R = I ∪ D, in state order.
        let rr: Vec<usize> = ii.iter().chain(dd.iter()).copied().collect();
        let nr = rr.len();
        // Position of each R node as a state index (none for loose nodes, whose columns
        // of K are zero).
        let state_of_r = |k: usize| red.position_state(k);

        // Static condensation of algebraic nodes: q_A = Kaa⁻¹ (r_A u − K_AR q_R).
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
        let r_r = Dense::from_fn(nr, 1, |i, _| net.r[rr[i]]);
        let r_hat = r_r.add_scaled(1.0, &kra.mul(&qa_u));

        // Rows over the state for q_R.
        let mut q_r_rows = Dense::zeros(nr, nx);
        for k in 0..nr {
            if let Some(j) = state_of_r(k) {
                q_r_rows.set(k, j, 1.0);
            }
        }
        let k_hat_x = k_hat.mul(&q_r_rows); // nR × nx: K̂ q_R as rows over x
        let mut v_i_rows = Dense::zeros(ni, nx);
        for k in 0..ni {
            v_i_rows.set(k, red.velocity_state(k), 1.0);
        }

        // Damped massless nodes: v_D = Cdd⁻¹ (r̂_D u − C_DI v_I − K̂_D q_R).
        let cdd = Dense::select(&net.c, dd, dd);
        let cdd_inv = cdd
            .checked_inverse()
            .ok_or_else(|| PhysicsError::Singular("damping", names(node_names, dd)))?;
        let cdi = Dense::select(&net.c, dd, ii);
        let k_hat_d = Dense::from_fn(nd, nx, |i, j| k_hat_x.at(ni + i, j));
        let r_hat_d = Dense::from_fn(nd, 1, |i, _| r_hat.at(ni + i, 0));
        let vd_x = cdd_inv
            .mul(&cdi.mul(&v_i_rows).add_scaled(1.0, &k_hat_d))
            .neg(); // nD × nx
        let vd_u = cdd_inv.mul(&r_hat_d); // nD × 1

        // Inertial nodes: a_I = Mii⁻¹ (r̂_I u − C_II v_I − C_ID v_D − K̂_I q_R).
        let mii = Dense::select(&net.m, ii, ii);
        let mii_inv = mii
            .checked_inverse()
            .ok_or_else(|| PhysicsError::Singular("inertance", names(node_names, ii)))?;
        let cii = Dense::select(&net.c, ii, ii);
        let cid = Dense::select(&net.c, ii, dd);
        let k_hat_i = Dense::from_fn(ni, nx, |i, j| k_hat_x.at(i, j));
        let r_hat_i = Dense::from_fn(ni, 1, |i, _| r_hat.at(i, 0));
        let force_x = cii
            .mul(&v_i_rows)
            .add_scaled(1.0, &cid.mul(&vd_x))
            .add_scaled(1.0, &k_hat_i)
            .neg();
        let force_u = r_hat_i.add_scaled(-1.0, &cid.mul(&vd_u));
        let ai_x = mii_inv.mul(&force_x);
        let ai_u = mii_inv.mul(&force_u);

        let mut a = Mat::<f64>::zeros(nx, nx);
        let mut g = vec![0.0; nx];
        for k in 0..ni {
            let v = red.velocity_state(k);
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
            vel[(node, red.velocity_state(k))] = 1.0;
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
}

impl StateSpace {
    /// The one mode of a point with the controlled damper at `c` (what the frequency job
    /// needs, without a [`PointModel`]'s copy of the layout).
    pub fn of_point(layout: &Layout, values: &Values, c: f64) -> Result<Self, PhysicsError> {
        let net = layout.assemble(values, c);
        let reduction = Reduction::classify(std::slice::from_ref(&net), &layout.nodes)?;
        StateSpace::reduce(&net, &reduction, &layout.nodes)
    }
}

impl PointModel {
    /// Builds one mode per controlled-damper value in `dampers`.
    pub fn new(layout: &Layout, values: &Values, dampers: &[f64]) -> Result<Self, PhysicsError> {
        let nets: Vec<Network> = dampers
            .iter()
            .map(|&c| layout.assemble(values, c))
            .collect();
        let reduction = Reduction::classify(&nets, &layout.nodes)?;
        let modes = nets
            .iter()
            .map(|net| StateSpace::reduce(net, &reduction, &layout.nodes))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(PointModel {
            layout: layout.clone(),
            reduction,
            modes,
            dampers: dampers.to_vec(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seed() -> Values {
        default_values()
    }

    /// M, C, K of a preset, written out by hand from its diagram, with distinct values so
    /// that every entry tells which element put it there.
    #[test]
    fn every_preset_assembles_its_hand_written_matrices() {
        let mut v = seed();
        let (ms, mu, kt, k1, k2, b) = (350.0, 50.0, 2e5, 42e3, 1e4, 220.0);
        v[Param::B.index()] = b;
        let c = 944.0;
        type M3 = Vec<Vec<f64>>;
        let cases: Vec<(&str, M3, M3, M3)> = vec![
            (
                "conventional",
                vec![vec![ms, 0.0], vec![0.0, mu]],
                vec![vec![c, -c], vec![-c, c]],
                vec![vec![k1, -k1], vec![-k1, k1 + kt]],
            ),
            (
                "parallel-inerter",
                vec![vec![ms + b, -b], vec![-b, mu + b]],
                vec![vec![c, -c], vec![-c, c]],
                vec![vec![k1, -k1], vec![-k1, k1 + kt]],
            ),
            (
                "shen-isd",
                vec![vec![ms, 0.0, 0.0], vec![0.0, mu + b, -b], vec![0.0, -b, b]],
                vec![vec![c, 0.0, -c], vec![0.0, 0.0, 0.0], vec![-c, 0.0, c]],
                vec![
                    vec![k1 + k2, -k1, -k2],
                    vec![-k1, k1 + kt, 0.0],
                    vec![-k2, 0.0, k2],
                ],
            ),
            (
                "series-inerter",
                vec![vec![ms, 0.0, 0.0], vec![0.0, mu + b, -b], vec![0.0, -b, b]],
                vec![vec![c, 0.0, -c], vec![0.0, 0.0, 0.0], vec![-c, 0.0, c]],
                vec![
                    vec![k1, -k1, 0.0],
                    vec![-k1, k1 + kt, 0.0],
                    vec![0.0, 0.0, 0.0],
                ],
            ),
            (
                "centring-inerter",
                vec![vec![ms, 0.0, 0.0], vec![0.0, mu + b, -b], vec![0.0, -b, b]],
                vec![vec![c, 0.0, -c], vec![0.0, 0.0, 0.0], vec![-c, 0.0, c]],
                vec![
                    vec![k1, -k1, 0.0],
                    vec![-k1, k1 + kt + k2, -k2],
                    vec![0.0, -k2, k2],
                ],
            ),
        ];
        assert_eq!(cases.len(), Layout::PRESETS.len());
        for (name, m, cm, k) in cases {
            let net = Layout::preset(name).unwrap().assemble(&v, c);
            let n = m.len();
            for i in 0..n {
                for j in 0..n {
                    assert_eq!(net.m[(i, j)], m[i][j], "{name} M[{i},{j}]");
                    assert_eq!(net.c[(i, j)], cm[i][j], "{name} C[{i},{j}]");
                    assert_eq!(net.k[(i, j)], k[i][j], "{name} K[{i},{j}]");
                }
            }
            // The road enters through the tyre only.
            let mut r = vec![0.0; n];
            r[NODE_U] = kt;
            assert_eq!(net.r, r, "{name} road vector");
        }
    }

    #[test]
    fn every_preset_is_a_valid_network() {
        for name in Layout::PRESETS {
            assert_eq!(Layout::preset(name).unwrap().check(), Ok(()), "{name}");
        }
        // Springs that float: nodes d and e joined by a spring, held by a damper and an
        // inerter only, have no spring path to the road.
        use ElementKind::*;
        use Terminal::*;
        let floating = Layout {
            name: "floating".into(),
            nodes: owned(&["s", "u", "d", "e"]),
            masses: vec![(NODE_S, Param::Ms), (NODE_U, Param::Mu)],
            elements: vec![
                el(Spring, Node(0), Node(1), Param::K1),
                el(Damper, Node(0), Node(2), Param::C),
                el(Spring, Node(2), Node(3), Param::K2),
                el(Inerter, Node(3), Node(1), Param::B),
                el(Spring, Node(1), Road, Param::Kt),
            ],
        };
        assert_eq!(
            floating.check(),
            Err(NetworkError::NoStiffnessPath("d".into()))
        );
        let mut apart = floating.clone();
        apart.elements = vec![
            el(Spring, Node(0), Road, Param::K1),
            el(Damper, Node(0), Road, Param::C),
            el(Spring, Node(1), Road, Param::Kt),
        ];
        assert_eq!(apart.check(), Err(NetworkError::RoadElement("damper")));
        apart.elements.remove(1);
        apart.elements.push(el(Damper, Node(0), Node(0), Param::C));
        apart.nodes.truncate(2);
        apart.elements.retain(|e| {
            [e.from, e.to]
                .iter()
                .all(|t| !matches!(t, Node(i) if *i >= 2))
        });
        assert_eq!(apart.check(), Err(NetworkError::MassesApart));
    }

    #[test]
    fn isd_matrices_match_the_seed_equations() {
        let v = seed();
        let net = Layout::preset("shen-isd").unwrap().assemble(&v, 944.0);
        // M = diag(m_s, m_u, 0) + b [[0,0,0],[0,1,-1],[0,-1,1]]
        assert_eq!(net.m[(0, 0)], 350.0);
        assert_eq!(net.m[(1, 1)], 50.0 + 220.0);
        assert_eq!(net.m[(1, 2)], -220.0);
        assert_eq!(net.m[(2, 2)], 220.0);
        assert_eq!(net.k[(0, 0)], 42_000.0 + 10_000.0);
        assert_eq!(net.k[(1, 1)], 42_000.0 + 200_000.0);
        assert_eq!(net.k[(0, 2)], -10_000.0);
        assert_eq!(net.c[(0, 2)], -944.0);
        assert_eq!(net.c[(1, 1)], 0.0);
        assert_eq!(net.r, vec![0.0, 200_000.0, 0.0]);
    }

    #[test]
    fn isd_state_matrix_reproduces_the_force_balance() {
        // Pick a state and check m_s a_s = −k1 (zs−zu) − F with F = k2 (zs−zb) + c (vs−vb).
        let v = seed();
        let pm = PointModel::new(&Layout::preset("shen-isd").unwrap(), &v, &[944.0]).unwrap();
        let ss = &pm.modes[0];
        assert_eq!(ss.len(), 6);
        let x = [0.01, -0.003, 0.004, 0.2, -0.1, 0.3]; // zs zu zb vs vu vb
        let zr = 0.02;
        let acc: Vec<f64> = (0..6)
            .map(|i| (0..6).map(|j| ss.a[(i, j)] * x[j]).sum::<f64>() + ss.g[i] * zr)
            .collect();
        let f = 10_000.0 * (x[0] - x[2]) + 944.0 * (x[3] - x[5]);
        let want_s = (-42_000.0 * (x[0] - x[1]) - f) / 350.0;
        // Inerter: b (ab − au) = F; unsprung: m_u a_u = −k_t (zu − zr) + k1 (zs − zu) + F.
        let want_u = (-200_000.0 * (x[1] - zr) + 42_000.0 * (x[0] - x[1]) + f) / 50.0;
        let want_b = want_u + f / 220.0;
        assert!((acc[3] - want_s).abs() < 1e-9 * want_s.abs().max(1.0));
        assert!((acc[4] - want_u).abs() < 1e-9 * want_u.abs().max(1.0));
        assert!((acc[5] - want_b).abs() < 1e-9 * want_b.abs().max(1.0));
    }

    /// The series inerter–damper: node b is loose (no spring), so its position is not a
    /// state; the five states reproduce F = c (v_s − v_b) = b (a_b − a_u).
    #[test]
    fn series_inerter_node_keeps_only_its_velocity() {
        let v = seed();
        let pm = PointModel::new(&Layout::preset("series-inerter").unwrap(), &v, &[944.0]).unwrap();
        assert_eq!(pm.reduction.loose, vec![2]);
        let ss = &pm.modes[0];
        assert_eq!(ss.len(), 5);
        assert!(!ss.has_pos[2] && ss.has_pos[0] && ss.has_pos[1]);
        let x = [0.01, -0.003, 0.2, -0.1, 0.3]; // zs zu vs vu vb
        let zr = 0.02;
        let d: Vec<f64> = (0..5)
            .map(|i| (0..5).map(|j| ss.a[(i, j)] * x[j]).sum::<f64>() + ss.g[i] * zr)
            .collect();
        let f = 944.0 * (x[2] - x[4]);
        let want_s = (-42_000.0 * (x[0] - x[1]) - f) / 350.0;
        let want_u = (-200_000.0 * (x[1] - zr) + 42_000.0 * (x[0] - x[1]) + f) / 50.0;
        let want_b = want_u + f / 220.0;
        assert!((d[0] - x[2]).abs() < 1e-15 && (d[1] - x[3]).abs() < 1e-15);
        for (got, want) in [(d[2], want_s), (d[3], want_u), (d[4], want_b)] {
            assert!(
                (got - want).abs() < 1e-9 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
        // Its velocity row reads the state; its position row is empty.
        assert_eq!(ss.vel[(2, 4)], 1.0);
        assert!((0..5).all(|j| ss.pos[(2, j)] == 0.0));
        assert_eq!(
            ss.relative_velocity(Terminal::Node(0), Terminal::Node(2)).0,
            vec![0.0, 0.0, 1.0, 0.0, -1.0]
        );
    }

    #[test]
    fn zero_inertance_makes_the_inerter_node_first_order_and_forceless() {
        let mut v = seed();
        v[Param::B.index()] = 0.0;
        let pm = PointModel::new(&Layout::preset("shen-isd").unwrap(), &v, &[944.0]).unwrap();
        assert_eq!(pm.reduction.damped, vec![2]);
        let ss = &pm.modes[0];
        assert_eq!(ss.len(), 5);
        // The masses see only k1 and the tyre: same rows as the conventional layout with c = 0.
        let conv = PointModel::new(&Layout::preset("conventional").unwrap(), &v, &[0.0]).unwrap();
        for i in 2..4 {
            for j in 0..4 {
                assert!((ss.a[(i, j)] - conv.modes[0].a[(i, j)]).abs() < 1e-9);
            }
            assert_eq!(ss.a[(i, 4)], 0.0);
        }
        // z_b' = z_s' + (k2/c)(z_s − z_b)
        assert!((ss.a[(4, 2)] - 1.0).abs() < 1e-12);
        assert!((ss.a[(4, 0)] - 10_000.0 / 944.0).abs() < 1e-9);
        assert!((ss.a[(4, 4)] + 10_000.0 / 944.0).abs() < 1e-9);
    }

    #[test]
    fn zero_inertance_and_damping_condenses_the_node() {
        let mut v = seed();
        v[Param::B.index()] = 0.0;
        let pm = PointModel::new(&Layout::preset("shen-isd").unwrap(), &v, &[0.0]).unwrap();
        assert_eq!(pm.reduction.algebraic, vec![2]);
        let ss = &pm.modes[0];
        assert_eq!(ss.len(), 4);
        // z_b = z_s
        assert!((ss.pos[(2, 0)] - 1.0).abs() < 1e-12 && ss.pos[(2, 1)].abs() < 1e-12);
    }

    #[test]
    fn floating_node_is_an_error_not_a_nan() {
        let mut v = seed();
        v[Param::B.index()] = 0.0;
        v[Param::K2.index()] = 0.0;
        let err = PointModel::new(&Layout::preset("shen-isd").unwrap(), &v, &[0.0]).unwrap_err();
        assert_eq!(err, PhysicsError::Floating("b".into()));
    }
}
