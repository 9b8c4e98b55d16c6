//! Minimum-energy ("false zero") landing (Section 6), in the corrected form of NOTES.md.
//!
//! The printed eq 47 is garbled. The Pontryagin solution for the cost (z - h_e)^2 + beta u^2
//! (the Hamiltonian's x2^2, eq 42) with C = beta/alpha^2, psi = 1/(sqrt 2 C^(1/4)),
//! h_e = h/(1 + e^pi) and D = h - h_e is, for 0 <= t <= pi/psi,
//! `z = h_e + D e^(-psi t)(cos psi t + sin psi t)`, touching down softly at t = pi/psi.

use super::{check_accel_bounds, check_duration, Descent, Kinematics, Profile, ProfileKind};
use crate::error::{Error, Result};
use crate::vehicle::Vehicle;
use std::f64::consts::{FRAC_PI_2, PI};

/// The false-zero profile.
#[derive(Debug, Clone)]
pub struct MinimumEnergy {
    vehicle: Vehicle,
    descent: Descent,
    beta: f64,
    shape: FalseZero,
}

/// The false-zero curve for height h, without any check (also used by Algorithm A1).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FalseZero {
    psi: f64,
    h_e: f64,
    d: f64,
}

impl FalseZero {
    /// The curve for height `h` with weight `beta` on a vehicle with `alpha`.
    pub(crate) fn new(alpha: f64, h: f64, beta: f64) -> Self {
        let c = beta / (alpha * alpha);
        let h_e = h / (1.0 + PI.exp());
        FalseZero {
            psi: 1.0 / (2f64.sqrt() * c.powf(0.25)),
            h_e,
            d: h - h_e,
        }
    }

    /// Touchdown time pi/psi \[s\].
    pub(crate) fn touchdown(&self) -> f64 {
        PI / self.psi
    }

    /// z, vz, az at t in [0, pi/psi].
    pub(crate) fn at(&self, t: f64) -> Kinematics {
        let x = self.psi * t;
        let e = (-x).exp() * self.d;
        let (s, c) = x.sin_cos();
        Kinematics {
            z: self.h_e + e * (c + s),
            vz: -2.0 * self.psi * e * s,
            az: -2.0 * self.psi * self.psi * e * (c - s),
        }
    }

    /// The extremes of az over [0, pi/psi]: the minimum at t = 0, the maximum at psi t = pi/2.
    fn accel_range(&self) -> (f64, f64) {
        let k = 2.0 * self.psi * self.psi * self.d;
        (-k, k * (-FRAC_PI_2).exp())
    }
}

/// beta*(h): the smallest beta whose false-zero profile from height `h` needs no thrust below
/// the rotors' minimum; (alpha D / (g - T_min/m))^2, i.e. 7.36037e-14 h^2 for the Rolling
/// Spider (omega_min = 0). Algorithm A1 picks the first grid point at or above it.
pub fn beta_star(vehicle: &Vehicle, h: f64) -> f64 {
    let d = h * PI.exp() / (1.0 + PI.exp());
    let room = vehicle.g - vehicle.accel_min();
    (vehicle.alpha() * d / room).powi(2)
}

impl MinimumEnergy {
    /// The false-zero profile; `beta` defaults to [`beta_star`] of the descent's height.
    pub fn new(vehicle: &Vehicle, descent: Descent, beta: Option<f64>) -> Result<Self> {
        let vehicle = vehicle.validated()?;
        let descent = descent.validated()?;
        let h = descent.height();
        let edge = beta_star(&vehicle, h);
        let beta = match beta {
            None => edge,
            Some(b) if !(b.is_finite() && b >= edge * (1.0 - 1e-12)) => {
                return Err(Error::range(
                    "beta",
                    b,
                    format!(
                        "must be finite and >= beta*(h = {h} m) = {edge:e}, the feasibility edge: a smaller beta needs negative thrust"
                    ),
                ))
            }
            Some(b) => b,
        };
        let shape = FalseZero::new(vehicle.alpha(), h, beta);
        check_duration("minimum_energy", shape.touchdown())?;
        let (lo, hi) = shape.accel_range();
        // The edge itself may sit a rounding error below the minimum thrust.
        check_accel_bounds(&vehicle, "minimum_energy", lo.max(vehicle.accel_min() - vehicle.g), hi)?;
        Ok(MinimumEnergy {
            vehicle,
            descent,
            beta,
            shape,
        })
    }
}

impl Profile for MinimumEnergy {
    fn kind(&self) -> ProfileKind {
        ProfileKind::MinimumEnergy
    }
    fn descent(&self) -> &Descent {
        &self.descent
    }
    fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }
    fn duration(&self) -> f64 {
        self.shape.touchdown()
    }
    fn beta(&self) -> Option<f64> {
        Some(self.beta)
    }
    fn relative(&self, s: f64) -> Kinematics {
        self.shape.at(s)
    }
}
