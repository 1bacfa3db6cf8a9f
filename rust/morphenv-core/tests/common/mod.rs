//! Helpers shared by the physics integration tests: an independent direction-cosine matrix built
//! from elementary rotations, angle extraction, and small utilities.
//!
//! Nothing here calls into `morphenv_core::dynamics`, so a test comparing the plant against these
//! helpers compares two formulations, not one formulation with itself.

#![allow(dead_code)]

use nalgebra::{Matrix3, Vector3};

/// Elementary frame rotation about x by `a` (components in the new frame from the old one).
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// Elementary frame rotation about y by `a`.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)
}

/// Elementary frame rotation about z by `a`.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Launch-to-body DCM for the z-y-x sequence (1.1) of
/// `docs/model.md#1-conventions-frames-state-channels`: pitch `phi` about z, then yaw `psi` about
/// the new y, then roll `gamma` about x1. Rows are the body axes in launch components, so
/// `v_body = C v_launch`.
pub fn dcm(phi: f64, psi: f64, gamma: f64) -> Matrix3<f64> {
    rot_x(gamma) * rot_y(psi) * rot_z(phi)
}

/// `(phi, psi, gamma)` of a launch-to-body DCM (|psi| < 90 deg):
/// `C[0][2] = -sin psi`, `C[0][1] / C[0][0] = tan phi`, `C[1][2] / C[2][2] = tan gamma`.
pub fn angles(c: &Matrix3<f64>) -> (f64, f64, f64) {
    let psi = (-c[(0, 2)]).clamp(-1.0, 1.0).asin();
    let phi = c[(0, 1)].atan2(c[(0, 0)]);
    let gamma = c[(1, 2)].atan2(c[(2, 2)]);
    (phi, psi, gamma)
}

/// The skew-symmetric matrix of `w`: `skew(w) v = w x v`.
pub fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// `dC/dt = -[w]x C` for the launch-to-body DCM of a body with body-axis rate `w`.
pub fn dcm_rate(c: &Matrix3<f64>, w: &Vector3<f64>) -> Matrix3<f64> {
    -skew(w) * c
}

/// `|a - b| / max(|b|, floor)`.
pub fn rel_err(a: f64, b: f64, floor: f64) -> f64 {
    (a - b).abs() / b.abs().max(floor)
}
