//! The minimum-energy (false-zero) LQ solution through a state.

use crate::profiles::Kinematics;
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2, PI};

/// The false-zero (minimum-energy) curve through a state: z = h_e + R e^(-psi s) cos(psi s -
/// phi), touching down at rest at psi t* = 3 pi / 4 + phi (NOTES.md's solution is R = sqrt 2
/// D, phi = pi / 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FalseZeroPlan {
    pub(super) psi: f64,
    pub(super) h_e: f64,
    pub(super) r: f64,
    pub(super) phi: f64,
}

impl FalseZeroPlan {
    /// The curve with decay rate `psi` [1/s] through (z0 > 0, v0); None if it cannot touch down
    /// softly from there (too fast for this psi).
    pub fn new(psi: f64, z0: f64, v0: f64) -> Option<Self> {
        let shape = |h_e: f64| {
            let a = z0 - h_e;
            let b = a + v0 / psi;
            let phi = b.atan2(a);
            (a.hypot(b), phi)
        };
        // h_e - R e^(-(3 pi/4 + phi)) / sqrt 2: negative at h_e = 0; its root is the false zero.
        let miss = |h_e: f64| {
            let (r, phi) = shape(h_e);
            h_e - r * (-(0.75 * PI + phi)).exp() * FRAC_1_SQRT_2
        };
        // miss rises with h_e; near the end of a landing the false zero lies above the state
        // (the curve dips below its false target to touch down), so widen until it is passed.
        let (lo, mut hi) = (0.0, z0 + v0.abs() / psi);
        for _ in 0..64 {
            if miss(hi) > 0.0 {
                break;
            }
            hi *= 2.0;
        }
        let (f_lo, f_hi) = (miss(lo), miss(hi));
        if !(f_lo < 0.0 && f_hi > 0.0) {
            return None;
        }
        let h_e = illinois(miss, (lo, f_lo), (hi, f_hi));
        let (r, phi) = shape(h_e);
        (phi > -0.75 * PI && phi < FRAC_PI_2).then_some(FalseZeroPlan { psi, h_e, r, phi })
    }

    pub(super) fn duration(&self) -> f64 {
        (0.75 * PI + self.phi) / self.psi
    }

    /// The false zero h_e \[m\] above h_end.
    pub fn false_zero(&self) -> f64 {
        self.h_e
    }

    /// The largest acceleration over the plan [m/s^2]: az = 2 psi^2 R e^(-psi s) sin(psi s -
    /// phi) is stationary where psi s - phi = pi/4 (mod pi).
    pub fn peak_accel(&self) -> f64 {
        let end = self.duration();
        let mut peak = self.at(0.0).az.max(self.at(end).az);
        for n in -1..=1 {
            let s = (0.25 * PI + f64::from(n) * PI + self.phi) / self.psi;
            if s > 0.0 && s < end {
                peak = peak.max(self.at(s).az);
            }
        }
        peak
    }

    pub(super) fn at(&self, s: f64) -> Kinematics {
        let s = s.min(self.duration());
        let e = self.r * (-self.psi * s).exp();
        let (sin, cos) = (self.psi * s - self.phi).sin_cos();
        let p = self.psi;
        Kinematics {
            z: (self.h_e + e * cos).max(0.0),
            vz: -p * e * (cos + sin),
            az: 2.0 * p * p * e * sin,
        }
    }
}

/// The root of `f` in [a, b] with f(a) < 0 < f(b): regula falsi with the Illinois
/// modification (the retained end's value halved), which converges superlinearly, stopped
/// when the bracket cannot shrink or after 100 steps (then the bracket is bisected).
fn illinois(f: impl Fn(f64) -> f64, (mut a, mut fa): (f64, f64), (mut b, mut fb): (f64, f64)) -> f64 {
    let mut side = 0;
    for _ in 0..100 {
        let mut c = b - fb * (b - a) / (fb - fa);
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        if c <= a || c >= b {
            break;
        }
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if fc < 0.0 {
            (a, fa) = (c, fc);
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            (b, fb) = (c, fc);
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
        if b - a <= 4.0 * f64::EPSILON * b.abs().max(a.abs()) {
            break;
        }
    }
    if fb.abs() < fa.abs() {
        b
    } else {
        a
    }
}
