//! The minimum-time law from a state (eqs 34-37 from a moving start) and the constant braking
//! every profile falls back on past its braking curve.

use crate::profiles::Kinematics;

/// Fall at `a1`, then brake at `a2` to rest at z = 0 (the minimum-time law from a state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BangBang {
    pub(super) z0: f64,
    pub(super) v0: f64,
    pub(super) a1: f64,
    pub(super) a2: f64,
    pub(super) t_s: f64,
    pub(super) t_f: f64,
}

impl BangBang {
    /// The bang-bang plan from (z0 > 0, v0) with falling and braking accelerations a1, a2 > 0;
    /// None when the state is already past the braking curve.
    pub fn new(z0: f64, v0: f64, a1: f64, a2: f64) -> Option<Self> {
        // Falling at a1 keeps z + v^2/(2 a1) constant; the switch is where the braking curve
        // z = v^2/(2 a2) meets it.
        let v_s = ((z0 + v0 * v0 / (2.0 * a1)) * 2.0 * a1 * a2 / (a1 + a2)).sqrt();
        let down = -v0;
        if !(v_s.is_finite() && v_s >= down) {
            return None;
        }
        let t_s = (v_s - down) / a1;
        Some(BangBang {
            z0,
            v0,
            a1,
            a2,
            t_s,
            t_f: t_s + v_s / a2,
        })
    }

    pub(super) fn at(&self, s: f64) -> Kinematics {
        if s < self.t_s {
            Kinematics {
                z: self.z0 + self.v0 * s - 0.5 * self.a1 * s * s,
                vz: self.v0 - self.a1 * s,
                az: -self.a1,
            }
        } else {
            // Written from the end, as the minimum-time profile: exact at touchdown.
            let r = (self.t_f - s).max(0.0);
            Kinematics {
                z: 0.5 * self.a2 * r * r,
                vz: -self.a2 * r,
                az: self.a2,
            }
        }
    }

    /// Whether the plan is braking at `s`.
    pub(super) fn braking_at(&self, s: f64) -> bool {
        s >= self.t_s
    }
}

/// Constant deceleration `a` from (z0, v0 < 0) until at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Braking {
    pub(super) z0: f64,
    pub(super) v0: f64,
    pub(super) a: f64,
}

impl Braking {
    /// The deceleration that stops exactly at z = 0, v0^2 / (2 z0), from (z0 > 0, v0 < 0).
    pub fn to_rest(z0: f64, v0: f64) -> Self {
        Braking {
            z0,
            v0,
            a: v0 * v0 / (2.0 * z0),
        }
    }

    /// The deceleration [m/s^2].
    pub fn deceleration(&self) -> f64 {
        self.a
    }

    pub(super) fn duration(&self) -> f64 {
        -self.v0 / self.a
    }

    pub(super) fn at(&self, s: f64) -> Kinematics {
        let s = s.min(self.duration());
        Kinematics {
            z: (self.z0 + self.v0 * s + 0.5 * self.a * s * s).max(0.0),
            vz: self.v0 + self.a * s,
            az: self.a,
        }
    }
}
