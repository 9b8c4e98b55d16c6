//! Eq 58's damped oscillation through a state (the paper's velocity-penalized curve as printed).

use crate::profiles::Kinematics;
use std::f64::consts::FRAC_PI_2;

/// Eq 58's damped oscillation z = e^(-psi s) (A cos gamma s + B sin gamma s) through a state,
/// until its first zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oscillation {
    pub(super) psi: f64,
    pub(super) gamma: f64,
    pub(super) a: f64,
    pub(super) b: f64,
    pub(super) t_f: f64,
}

impl Oscillation {
    /// Through (z0 > 0, v0) with the rates of eq 58.
    pub fn new(psi: f64, gamma: f64, z0: f64, v0: f64) -> Self {
        let b = (v0 + psi * z0) / gamma;
        // z = R cos(gamma s - phi): its first zero after s = 0 (z0 > 0, so |phi| < pi/2).
        let phi = b.atan2(z0);
        Oscillation {
            psi,
            gamma,
            a: z0,
            b,
            t_f: (FRAC_PI_2 + phi) / gamma,
        }
    }

    pub(super) fn at(&self, s: f64) -> Kinematics {
        let s = s.min(self.t_f);
        let (p, g, a, b) = (self.psi, self.gamma, self.a, self.b);
        let e = (-p * s).exp();
        let (sin, cos) = (g * s).sin_cos();
        let (p1, q1) = (-p * a + g * b, -p * b - g * a);
        let (p2, q2) = (-p * p1 + g * q1, -p * q1 - g * p1);
        Kinematics {
            z: (e * (a * cos + b * sin)).max(0.0),
            vz: e * (p1 * cos + q1 * sin),
            az: e * (p2 * cos + q2 * sin),
        }
    }
}
