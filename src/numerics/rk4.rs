//! The classical fourth-order Runge–Kutta step, the one fixed-step integrator of respmap: the
//! continuous laws on the step road and the simulated random road run on it, and the tests
//! use it as an independent cross-check of the exact engine.

/// Where in a step a stage evaluates the right-hand side: the midpoint (stages 2 and 3) or
/// the end (stage 4). Stage 1 is the caller's: `k1` holds x' at the step's start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Mid,
    End,
}

/// The stage buffers of an RK4 integration of an n-dimensional state.
#[derive(Clone, Debug)]
pub struct Rk4 {
    /// x' at the start of the next step. The caller fills it (once before the first step,
    /// and after each step from the new state, where it usually reads its outputs too).
    pub k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    pub fn new(n: usize) -> Rk4 {
        let z = vec![0.0; n];
        Rk4 {
            k1: z.clone(),
            k2: z.clone(),
            k3: z.clone(),
            k4: z.clone(),
            tmp: z,
        }
    }

    /// Advances `x` by one step of `dt`, given `k1 = x'(x)`. `rhs(stage, x, out)` writes x' at
    /// a stage's state into `out`.
    pub fn step(&mut self, x: &mut [f64], dt: f64, mut rhs: impl FnMut(Stage, &[f64], &mut [f64])) {
        let n = x.len();
        let Rk4 {
            k1,
            k2,
            k3,
            k4,
            tmp,
        } = self;
        for i in 0..n {
            tmp[i] = x[i] + 0.5 * dt * k1[i];
        }
        rhs(Stage::Mid, tmp, k2);
        for i in 0..n {
            tmp[i] = x[i] + 0.5 * dt * k2[i];
        }
        rhs(Stage::Mid, tmp, k3);
        for i in 0..n {
            tmp[i] = x[i] + dt * k3[i];
        }
        rhs(Stage::End, tmp, k4);
        for i in 0..n {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x' = −x from 1 over one second: fourth order, so halving the step cuts the error
    /// about 16 times; and the error at dt = 0.01 is below 1e-10.
    #[test]
    fn rk4_is_fourth_order_on_exponential_decay() {
        let run = |steps: usize| {
            let dt = 1.0 / steps as f64;
            let mut x = vec![1.0];
            let mut rk = Rk4::new(1);
            rk.k1[0] = -x[0];
            for _ in 0..steps {
                rk.step(&mut x, dt, |_, s, out| out[0] = -s[0]);
                rk.k1[0] = -x[0];
            }
            (x[0] - (-1f64).exp()).abs()
        };
        let (e1, e2) = (run(50), run(100));
        assert!(e2 < 1e-10, "{e2}");
        let ratio = e1 / e2;
        assert!((14.0..18.0).contains(&ratio), "{ratio}");
    }
}
