//! Velocity-penalized landing (Section 7), in the corrected form of NOTES.md.
//!
//! The printed derivation is wrong twice: gamma must be beta/alpha^2 [s^2], and the roots of
//! gamma r^4 - r^2 = 0 are 0, 0, +-k with k = 1/sqrt(gamma), real, so eqs 54-58 do not solve
//! the Euler-Poisson equation (50). With a finite landing time t_f, a = k t_f / 2,
//! D = t_f - (2/k) tanh a and V = h/D, the solution of cost eq 48 is
//! `vz = -V (1 - cosh(k (t - t_f/2)) / cosh a)`, with cost `J(t_f) = h^2/D + gamma g^2 t_f`.
//! The free-t_f optimum has u(0) = 0 and u(t_f) = 2 g/alpha, 2.1 % above u_max for the Rolling
//! Spider, so the feasible profile is the shortest t_f whose peak thrust fits.

use super::{check_accel_bounds, check_duration, Descent, Kinematics, Profile, ProfileKind};
use crate::error::{Error, Result};
use crate::vehicle::Vehicle;

/// The default beta of the velocity-penalized profile (NOTES.md's reference value).
pub const DEFAULT_BETA: f64 = 1e-13;

/// The velocity-penalized profile for a given or optimal landing time.
#[derive(Debug, Clone)]
pub struct VelocityPenalized {
    vehicle: Vehicle,
    descent: Descent,
    beta: f64,
    /// k = 1/sqrt(gamma) [1/s].
    k: f64,
    t_f: f64,
    /// a = k t_f / 2.
    a: f64,
    /// V = h / D [m/s].
    v: f64,
}

/// `a / tanh(a) - 1`, with its series near 0 (where the direct form cancels).
fn a_coth_a_minus_1(a: f64) -> f64 {
    if a < 1e-2 {
        let a2 = a * a;
        a2 / 3.0 - a2 * a2 / 45.0 + 2.0 * a2 * a2 * a2 / 945.0
    } else {
        a / a.tanh() - 1.0
    }
}

/// `a - tanh(a)`, with its series near 0.
fn a_minus_tanh_a(a: f64) -> f64 {
    if a < 1e-2 {
        let a2 = a * a;
        a * a2 * (1.0 / 3.0 - 2.0 * a2 / 15.0 + 17.0 * a2 * a2 / 315.0)
    } else {
        a - a.tanh()
    }
}

/// `x - sinh(x)`, with its series near 0.
fn x_minus_sinh_x(x: f64) -> f64 {
    if x.abs() < 1e-2 {
        let x2 = x * x;
        -x * x2 * (1.0 / 6.0 + x2 / 120.0 + x2 * x2 / 5040.0)
    } else {
        x - x.sinh()
    }
}

/// The a > 0 with a/tanh(a) - 1 = r (increasing in a; a <= r + 1 since tanh <= 1).
fn solve_a(r: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, r + 1.0);
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return mid;
        }
        if a_coth_a_minus_1(mid) < r {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

impl VelocityPenalized {
    /// The profile with weight `beta` (default [`DEFAULT_BETA`]) and landing time `t_land`
    /// (default: the optimal t_f, lengthened until the thrust stays within the rotors' range).
    pub fn new(vehicle: &Vehicle, descent: Descent, beta: Option<f64>, t_land: Option<f64>) -> Result<Self> {
        let vehicle = vehicle.validated()?;
        let descent = descent.validated()?;
        let beta = beta.unwrap_or(DEFAULT_BETA);
        if !(beta.is_finite() && beta > 0.0) {
            return Err(Error::range("beta", beta, "must be finite and > 0"));
        }
        let h = descent.height();
        let alpha = vehicle.alpha();
        let gamma = beta / (alpha * alpha);
        let k = 1.0 / gamma.sqrt();
        // Peak |az| = V k tanh a, at both ends; what the rotors allow:
        let room = (vehicle.g - vehicle.accel_min()).min(vehicle.accel_max() - vehicle.g);
        let a = match t_land {
            Some(t) => {
                if !(t.is_finite() && t > 0.0) {
                    return Err(Error::range("t_land", t, "must be finite and > 0 s"));
                }
                k * t / 2.0
            }
            // V k tanh a = h k^2 tanh a / (2 (a - tanh a)) = A  <=>  a/tanh a - 1 = h k^2 / (2 A);
            // the free optimum has A = g, the feasible one A = room <= g.
            None => solve_a(h * k * k / (2.0 * room.min(vehicle.g))),
        };
        check_duration("velocity_penalized", 2.0 * a / k)?;
        let d = 2.0 / k * a_minus_tanh_a(a);
        let profile = VelocityPenalized {
            vehicle,
            descent,
            beta,
            k,
            t_f: 2.0 * a / k,
            a,
            v: h / d,
        };
        let peak = profile.v * k * a.tanh();
        check_accel_bounds(&vehicle, "velocity_penalized", -peak, peak).map_err(|e| match (e, t_land) {
            (Error::Infeasible(why), Some(t)) => Error::Infeasible(format!("{why}; t_land = {t} s is too short")),
            (e, _) => e,
        })?;
        Ok(profile)
    }

    /// The landing time t_f \[s\] that minimises J alone, ignoring the thrust limit.
    pub fn free_optimum_time(vehicle: &Vehicle, h: f64, beta: f64) -> f64 {
        let alpha = vehicle.alpha();
        let k = alpha / beta.sqrt();
        2.0 * solve_a(h * k * k / (2.0 * vehicle.g)) / k
    }

    /// The cost of this profile, [`VelocityPenalized::cost_at`] its t_f.
    pub fn cost(&self) -> f64 {
        Self::cost_at(&self.vehicle, self.descent.height(), self.beta, self.t_f)
    }

    /// J(t_f) = h^2/D + gamma g^2 t_f, the integral of vz^2 + beta u^2 over a landing from `h`
    /// in `t_f` seconds (whether or not the rotors can fly it).
    pub fn cost_at(vehicle: &Vehicle, h: f64, beta: f64, t_f: f64) -> f64 {
        let gamma = beta / vehicle.alpha().powi(2);
        let k = 1.0 / gamma.sqrt();
        let d = 2.0 / k * a_minus_tanh_a(k * t_f / 2.0);
        h * h / d + gamma * vehicle.g.powi(2) * t_f
    }
}

impl Profile for VelocityPenalized {
    fn kind(&self) -> ProfileKind {
        ProfileKind::VelocityPenalized
    }
    fn descent(&self) -> &Descent {
        &self.descent
    }
    fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }
    fn duration(&self) -> f64 {
        self.t_f
    }
    fn beta(&self) -> Option<f64> {
        Some(self.beta)
    }
    /// With w = k (t - t_f/2) in [-a, a]. For a < 1 the altitude is written as
    /// h - (V/k) [(w - sinh w) + (a - sinh a) + (sinh w + sinh a)(1 - 1/cosh a)] and the velocity
    /// with cosh a - cosh w = 2 sinh((a+w)/2) sinh((a-w)/2), which keep full precision as
    /// a -> 0 (large beta); otherwise cosh w / cosh a and sinh w / cosh a are formed from
    /// exp(+-w - a) so that nothing overflows.
    fn relative(&self, s: f64) -> Kinematics {
        let (k, a, v) = (self.k, self.a, self.v);
        let h = self.descent.height();
        let w = (k * (s - 0.5 * self.t_f)).clamp(-a, a);
        if a < 1.0 {
            let ca = a.cosh();
            let half = 2.0 * (0.5 * a).sinh().powi(2) / ca;
            let bracket = x_minus_sinh_x(w) + x_minus_sinh_x(a) + (w.sinh() + a.sinh()) * half;
            return Kinematics {
                z: h - v / k * bracket,
                vz: -v * 2.0 * (0.5 * (a + w)).sinh() * (0.5 * (a - w)).sinh() / ca,
                az: v * k * w.sinh() / ca,
            };
        }
        let norm = 1.0 + (-2.0 * a).exp();
        let (ep, em) = ((w - a).exp(), (-w - a).exp());
        let sinh_ratio = (ep - em) / norm;
        Kinematics {
            z: h - v * (s - (sinh_ratio + a.tanh()) / k),
            vz: -v * (1.0 - (ep + em) / norm),
            az: v * k * sinh_ratio,
        }
    }
}
