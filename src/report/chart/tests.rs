//! Contours, log axes and the best point on hand-made slices.

use super::map::contour;
use super::*;

fn slice_of(f: impl Fn(f64, f64) -> f64, log_y: bool) -> Slice {
    let xs: Vec<f64> = (0..5).map(|i| i as f64 * 0.25).collect();
    let ys: Vec<f64> = if log_y {
        (0..4).map(|j| 10f64.powi(j)).collect()
    } else {
        (0..4).map(|j| j as f64).collect()
    };
    let mut z = vec![];
    for y in &ys {
        for x in &xs {
            z.push(Some(f(*x, *y)));
        }
    }
    Slice {
        title: "t".into(),
        x: Axis::new("b", xs),
        y: Axis::new("k2", ys),
        z_name: "zs_peak".into(),
        z,
        fixed: vec![],
        units: Units::default(),
        marked: None,
        infeasible: None,
        context: String::new(),
        z_min: None,
        z_max: None,
        log_z: false,
    }
}

#[test]
fn contour_of_a_plane_is_the_straight_level_line() {
    let s = slice_of(|x, _| x, false);
    let segs = contour(&s, 0.6);
    assert_eq!(segs.len(), 3, "one segment per row of cells");
    for sg in &segs {
        for p in sg {
            assert!((p.0 - 0.6).abs() < 1e-12, "{p:?}");
        }
    }
    // On a log axis the crossing is interpolated in log10(y): z = log10(y) = 1.5 → y = 10^1.5.
    let s = slice_of(|_, y| y.log10(), true);
    for sg in contour(&s, 1.5) {
        for p in sg {
            assert!((p.1 - 10f64.powf(1.5)).abs() < 1e-9, "{p:?}");
        }
    }
}

#[test]
fn log_axes_are_detected_from_the_grid() {
    assert!(Axis::new("k2", vec![1e3, 1e4, 1e5]).log);
    assert!(!Axis::new("b", vec![0.0, 500.0, 1000.0]).log);
    assert!(!Axis::new("c", vec![800.0, 944.0, 1500.0]).log);
    let e = Axis::new("k2", vec![1e3, 1e4, 1e5]).edges();
    assert!((e[1] - 10f64.powf(3.5)).abs() < 1e-6 && (e[0] - 10f64.powf(2.5)).abs() < 1e-9);
}

#[test]
fn best_point_and_numbers() {
    let s = slice_of(|x, y| (x - 0.5).powi(2) + (y - 2.0).powi(2), false);
    assert_eq!(best(&s, false), Some((2, 2, 0.0)));
    assert_eq!(best(&s, true).map(|b| (b.0, b.1)), Some((0, 0)));
    assert_eq!(num(0.028281234), "0.02828");
    assert_eq!(num(50118.7), "50119");
    assert_eq!(num(1e6), "1e6");
    assert_eq!(num(2.5e-4), "2.5e-4");
    assert_eq!(
        nice_ticks(0.0281, 0.0402, 8),
        vec![0.03, 0.032, 0.034, 0.036, 0.038, 0.04]
    );
    assert_eq!(
        Scale {
            lo: 0.3,
            hi: 30.0,
            log: true
        }
        .ticks(10),
        vec![0.5, 1.0, 2.0, 5.0, 10.0, 20.0]
    );
}
