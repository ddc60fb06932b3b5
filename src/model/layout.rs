//! A suspension as data: two-terminal elements (spring, damper, inerter) between named
//! nodes, the preset layouts as table entries, the structural checks, and the assembly
//! into M, C, K and the road input.

use faer::Mat;

use super::{Param, Values};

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

pub(super) fn owned(n: &[&str]) -> Vec<String> {
    n.iter().map(|s| s.to_string()).collect()
}

pub(super) fn el(kind: ElementKind, from: Terminal, to: Terminal, value: Param) -> Element {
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

    /// The static tyre load, N: the weight of the layout's masses, (m_s + m_u) g for the
    /// presets (an inerter adds inertia, not weight).
    pub fn static_load(&self, v: &Values) -> f64 {
        self.masses.iter().map(|&(_, p)| v[p.index()]).sum::<f64>() * super::GRAVITY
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

    pub(crate) fn tyre_element(&self) -> Option<&Element> {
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
