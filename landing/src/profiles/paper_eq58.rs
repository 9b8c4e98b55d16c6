//! Section 7's eq 58 as printed: z = h e^(-psi t) (cos gamma t + (psi/gamma) sin gamma t) with
//! gamma = beta/alpha and psi = 1/sqrt(gamma).
//!
//! It does not solve the Euler-Poisson equation of its own cost (see [`super::VelocityPenalized`]),
//! but it is the curve behind Table 1's velocity-penalized row, so it is kept under its own name.
//! It reaches the ground only at its first zero, gamma t = pi - atan(gamma/psi) (14.8 s from
//! 2 m), with a nonzero speed; for h = 5 m that is at 4.10 s. The default beta is Algorithm A1's
//! pick without the grid's rounding: the smaller root of h (1/gamma + gamma^2) = g, the edge
//! below which the start needs negative thrust.

use super::{check_accel_bounds, check_duration, Descent, Kinematics, Profile, ProfileKind};
use crate::error::{Error, Result};
use crate::vehicle::Vehicle;
use std::f64::consts::PI;

/// The eq 58 profile.
#[derive(Debug, Clone)]
pub struct VelocityPenalizedPaper {
    vehicle: Vehicle,
    descent: Descent,
    beta: f64,
    shape: Eq58,
}

/// The eq 58 curve for height h, without any check (also used by Algorithm A1).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Eq58 {
    h: f64,
    gamma: f64,
    psi: f64,
}

impl Eq58 {
    pub(crate) fn new(alpha: f64, h: f64, beta: f64) -> Self {
        let gamma = beta / alpha;
        Eq58 {
            h,
            gamma,
            psi: 1.0 / gamma.sqrt(),
        }
    }

    /// z, vz, az at t (eq 58, eq 57 and its derivative), over all t >= 0.
    pub(crate) fn at(&self, t: f64) -> Kinematics {
        let (g, p) = (self.gamma, self.psi);
        let e = self.h * (-p * t).exp();
        let (s, c) = (g * t).sin_cos();
        let w = p * p / g + g;
        Kinematics {
            z: e * (c + p / g * s),
            vz: -e * w * s,
            az: -e * w * (g * c - p * s),
        }
    }

    /// The first zero of z \[s\].
    pub(crate) fn first_zero(&self) -> f64 {
        (PI - (self.gamma / self.psi).atan()) / self.gamma
    }

    /// Extremes of az over [0, first zero]: az = -K e^(-psi t) cos(gamma t + delta) with
    /// delta = atan(psi/gamma) has its stationary points at gamma t = n pi - 2 delta.
    fn accel_range(&self) -> (f64, f64) {
        let end = self.first_zero();
        let delta = (self.psi / self.gamma).atan();
        let mut lo = self.at(0.0).az.min(self.at(end).az);
        let mut hi = self.at(0.0).az.max(self.at(end).az);
        for n in 1..=2 {
            let t = (f64::from(n) * PI - 2.0 * delta) / self.gamma;
            if t > 0.0 && t < end {
                let az = self.at(t).az;
                lo = lo.min(az);
                hi = hi.max(az);
            }
        }
        (lo, hi)
    }
}

/// The smaller root gamma of h (1/gamma + gamma^2) = room (room = g - T_min/m), as beta =
/// gamma alpha: the feasibility edge of eq 58. Below it the start needs negative thrust.
pub fn beta_edge(vehicle: &Vehicle, h: f64) -> Result<f64> {
    let room = vehicle.g - vehicle.accel_min();
    let f = |gamma: f64| h * (1.0 / gamma + gamma * gamma) - room;
    // 1/gamma + gamma^2 is smallest at gamma = 2^(-1/3), where it is 3 / 2^(2/3).
    let g_min = 2f64.powf(-1.0 / 3.0);
    if !(h.is_finite() && h > 0.0) {
        return Err(Error::range("h", h, "must be finite and > 0 m"));
    }
    if f(g_min) > 0.0 {
        return Err(Error::Infeasible(format!(
            "eq 58 cannot land from h = {h} m without negative thrust: needs h <= {:.6} m",
            room / (3.0 / 2f64.powf(2.0 / 3.0))
        )));
    }
    // f decreases on (0, g_min]; bisect to the last representable step.
    let (mut lo, mut hi) = (0.0f64, g_min);
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(hi * vehicle.alpha())
}

impl VelocityPenalizedPaper {
    /// The eq 58 profile; `beta` defaults to [`beta_edge`].
    pub fn new(vehicle: &Vehicle, descent: Descent, beta: Option<f64>) -> Result<Self> {
        let vehicle = vehicle.validated()?;
        let descent = descent.validated()?;
        let h = descent.height();
        let edge = beta_edge(&vehicle, h)?;
        let beta = beta.unwrap_or(edge);
        if !(beta.is_finite() && beta >= edge * (1.0 - 1e-12)) {
            return Err(Error::range(
                "beta",
                beta,
                format!("must be finite and >= {edge:e}, the feasibility edge of eq 58 at h = {h} m: a smaller beta needs negative thrust"),
            ));
        }
        let shape = Eq58::new(vehicle.alpha(), h, beta);
        check_duration("velocity_penalized_paper", shape.first_zero())?;
        let (lo, hi) = shape.accel_range();
        let floor = vehicle.accel_min() - vehicle.g;
        if lo < floor - 1e-9 * vehicle.g {
            return Err(Error::range(
                "beta",
                beta,
                format!("is beyond the upper feasibility edge of eq 58 at h = {h} m: the start would need thrust below the rotors' minimum"),
            ));
        }
        // At the edge itself the start may sit a rounding error below the minimum thrust.
        check_accel_bounds(&vehicle, "velocity_penalized_paper", lo.max(floor), hi)?;
        Ok(VelocityPenalizedPaper {
            vehicle,
            descent,
            beta,
            shape,
        })
    }
}

impl Profile for VelocityPenalizedPaper {
    fn kind(&self) -> ProfileKind {
        ProfileKind::VelocityPenalizedPaper
    }
    fn descent(&self) -> &Descent {
        &self.descent
    }
    fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }
    fn duration(&self) -> f64 {
        self.shape.first_zero()
    }
    fn beta(&self) -> Option<f64> {
        Some(self.beta)
    }
    fn relative(&self, s: f64) -> Kinematics {
        self.shape.at(s)
    }
}
