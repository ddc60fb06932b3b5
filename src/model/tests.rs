//! The presets' matrices by hand, the networks' checks and the reduction of massless nodes.

use super::layout::{el, owned};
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

/// The stack path of the reduction (every node with inertance) gives the general path's
/// bits, on every preset where it applies, with loose nodes and a singular mass matrix.
#[test]
fn the_all_inertial_reduction_gives_the_general_paths_bits() {
    let bits = |ss: &StateSpace| -> Vec<u64> {
        let m = |x: &faer::Mat<f64>| -> Vec<u64> {
            (0..x.nrows())
                .flat_map(|i| (0..x.ncols()).map(move |j| x[(i, j)].to_bits()))
                .collect()
        };
        let v = |x: &[f64]| -> Vec<u64> { x.iter().map(|y| y.to_bits()).collect() };
        [
            m(&ss.a),
            v(&ss.g),
            m(&ss.pos),
            v(&ss.pos_u),
            m(&ss.vel),
            v(&ss.vel_u),
        ]
        .concat()
    };
    let mut fast = 0;
    for name in Layout::PRESETS {
        let layout = Layout::preset(name).unwrap();
        for (b, c) in [(220.0, 944.0), (500.0, 0.0), (1e-3, 3000.0), (0.0, 944.0)] {
            let mut v = seed();
            v[Param::B.index()] = b;
            let net = layout.assemble(&v, c);
            let Ok(red) = Reduction::classify(std::slice::from_ref(&net), &layout.nodes) else {
                continue;
            };
            if !(red.algebraic.is_empty() && red.damped.is_empty()) {
                continue;
            }
            fast += 1;
            let one = StateSpace::reduce_inertial(&net, &red, &layout.nodes).unwrap();
            let two = StateSpace::reduce_general(&net, &red, &layout.nodes).unwrap();
            assert_eq!(bits(&one), bits(&two), "{name} b = {b} c = {c}");
            assert_eq!(one.has_pos, two.has_pos);
        }
    }
    assert!(fast >= 10, "only {fast} all-inertial points");
    // A singular inertance matrix (no unsprung mass: u and b held by the inerter alone) is
    // the same error on both paths.
    let layout = Layout::preset("shen-isd").unwrap();
    let mut v = seed();
    v[Param::Mu.index()] = 0.0;
    let net = layout.assemble(&v, 944.0);
    let red = Reduction::classify(std::slice::from_ref(&net), &layout.nodes).unwrap();
    let err = StateSpace::reduce_inertial(&net, &red, &layout.nodes).unwrap_err();
    assert!(
        matches!(err, PhysicsError::Singular("inertance", _)),
        "{err}"
    );
    assert_eq!(
        err,
        StateSpace::reduce_general(&net, &red, &layout.nodes).unwrap_err()
    );
}

/// The parameter table is in `Param` order (a parameter's row is its index), names are
/// unique and each spec key ends in its name (a road key in its own: `road.speed`).
#[test]
fn the_parameter_table_is_in_param_order_with_unique_names() {
    for (k, r) in PARAMS.iter().enumerate() {
        assert_eq!(r.param.index(), k, "{}", r.name);
        assert_eq!(Param::from_name(r.name), Some(r.param));
        assert!(
            r.spec_key.ends_with(r.name)
                || r.spec_key.ends_with("speed")
                || r.spec_key.ends_with("length"),
            "{}",
            r.spec_key
        );
    }
    let mut names: Vec<&str> = PARAMS.iter().map(|r| r.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), PARAMS.len());
    assert_eq!(Param::ALL.len(), PARAMS.len());
}
