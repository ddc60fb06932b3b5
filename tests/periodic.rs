//! The periodic frequency job: the steady states of every law under a sine road, against the
//! linear job (passive), homogeneity, the shared reference (groundhook) and long simulations.

#[allow(unused_imports)]
use crate::util::*;

use respmap::frequency::periodic::{at_frequency, periodic_response, steady_state};
use respmap::frequency::{frequency_response, FreqGrid};

fn sine_job(layout: &str, law: Law, set: &[(Param, f64)], amplitude: f64) -> StepJob {
    let mut j = job(layout, law, set);
    j.height = amplitude;
    j.road = respmap::step::RoadShape::Sine { frequency: 1.0 };
    j
}

#[test]
fn passive_periodic_gains_equal_the_linear_job() {
    for (layout, b) in [
        ("shen-isd", 220.0),
        ("shen-isd", 500.0),
        ("conventional", 0.0),
    ] {
        let j = sine_job(layout, Law::Passive, &[(Param::B, b)], 0.01);
        let grid = FreqGrid::new(0.5, 20.0, 25, true, true);
        let (pm, pc) = periodic_response(&j, &grid, true).unwrap();
        let (lm, lc) =
            frequency_response(&j.layout, &j.values, &grid, true, &mut Default::default()).unwrap();
        let (pc, lc) = (pc.unwrap(), lc.unwrap());
        let mut worst: f64 = 0.0;
        for o in 0..4 {
            for i in 0..grid.hz.len() {
                let rel = (pc.gain[o][i] - lc.gain[o][i]).abs() / lc.gain[o][i];
                worst = worst.max(rel);
                let dphi = (pc.phase[o][i] - lc.phase[o][i] + std::f64::consts::PI)
                    .rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
                assert!(
                    dphi.abs() <= 1e-9,
                    "{layout} b={b} output {o} at {} Hz: phase {} vs {}",
                    grid.hz[i],
                    pc.phase[o][i],
                    lc.phase[o][i]
                );
                // A linear response is a pure sine: half its peak-to-peak is its amplitude.
                let p2p = pc.p2p.as_ref().unwrap()[o][i];
                assert!(
                    (p2p - lc.gain[o][i]).abs() <= 1e-9 * lc.gain[o][i],
                    "p2p {o} {p2p} vs {}",
                    lc.gain[o][i]
                );
            }
            let rel = (pm.peak[o] - lm.peak[o]).abs() / lm.peak[o];
            assert!(
                rel <= 1e-9,
                "{layout} peak {o}: {} vs {}",
                pm.peak[o],
                lm.peak[o]
            );
        }
        assert!(pc.periodic.unwrap().iter().all(|p| *p));
        assert_eq!(pm.non_periodic, Some(0));
        eprintln!("{layout} b={b}: worst gain error {worst:.2e}");
        assert!(worst <= 1e-9);
    }
}

#[test]
fn on_off_and_skyhook_steady_states() {
    for law in [Law::OnOff, Law::Skyhook, Law::Groundhook] {
        let j = sine_job("shen-isd", law, &[], 0.01);
        let grid = FreqGrid::new(0.5, 20.0, 40, true, true);
        let t = std::time::Instant::now();
        let (m, c) = periodic_response(&j, &grid, true).unwrap();
        let c = c.unwrap();
        eprintln!(
            "{law:?}: {:?} non-periodic {:?} in {:?}",
            m.peak,
            m.non_periodic,
            t.elapsed()
        );
        for i in 0..grid.hz.len() {
            let s = steady_state(&at_frequency(&j, grid.hz[i]), None, None).unwrap();
            eprintln!(
                "  {:.3} Hz gain {:.6} p2p {:.6} periodic {} periods {} res {:.1e}",
                grid.hz[i],
                c.gain[0][i],
                c.p2p.as_ref().unwrap()[0][i],
                c.periodic.as_ref().unwrap()[i],
                s.periods,
                s.residual
            );
        }
    }
}

#[test]
#[ignore]
fn profile_on_off_band() {
    let j = sine_job("shen-isd", Law::OnOff, &[], 0.01);
    let grid = FreqGrid::new(0.5, 20.0, 100, true, true);
    let t = std::time::Instant::now();
    for _ in 0..20 {
        periodic_response(&j, &grid, false).unwrap();
    }
    eprintln!("{:?} per point", t.elapsed() / 20);
}

#[test]
#[ignore]
fn profile_counts() {
    let j = sine_job("shen-isd", Law::OnOff, &[], 0.01);
    let hi: f64 = std::env::var("HI")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20.0);
    let grid = FreqGrid::new(0.5, hi, 100, true, true);
    let t = std::time::Instant::now();
    let (mut np, mut pp, mut nn) = (0, 0, 0);
    let mut tn = std::time::Duration::ZERO;
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    for _ in 0..reps {
        let mut guess: Option<Vec<f64>> = None;
        let mut motion: Option<Vec<f64>> = None;
        for &f in &grid.hz {
            let t1 = std::time::Instant::now();
            let s =
                steady_state(&at_frequency(&j, f), guess.as_deref(), motion.as_deref()).unwrap();
            if s.periodic {
                pp += s.periods;
            } else {
                np += s.periods;
                nn += 1;
                tn += t1.elapsed();
            }
            guess = Some(s.x);
            motion = s.motion;
        }
    }
    eprintln!(
        "grid {:?}: periodic periods {pp}, non-periodic {nn} freqs {np} periods in {tn:?}",
        t.elapsed()
    );
}

#[test]
#[ignore]
fn debug_sequence() {
    let j = sine_job("shen-isd", Law::OnOff, &[], 0.01);
    let grid = FreqGrid::new(0.5, 20.0, 100, true, true);
    periodic_response(&j, &grid, false).unwrap();
}
