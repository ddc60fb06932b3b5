//! Small dense numerics for the hot paths, knowing nothing of suspensions: the modal form
//! of an affine LTI system ([`modal`]), a small real eigensolver ([`eigen`]), LU and
//! Gauss-Jordan kernels ([`dense`]), cell-wise Taylor series for defective systems
//! ([`taylor`]), safeguarded root refinement ([`roots`]) and the one classical RK4 stepper
//! ([`rk4`]) that the cross-checks and the simulated roads use. Each specialised kernel is
//! tested against faer.

pub mod dense;
pub mod eigen;
pub mod modal;
pub mod rk4;
pub mod roots;
pub mod taylor;

pub use dense::{dot, row_major};
pub use modal::{Modal, ModalError};

#[cfg(test)]
mod tests;
