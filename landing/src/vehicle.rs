//! Vehicle parameters of the vertical model (Sections 2-3 and 5 of the paper) and what follows
//! from them: the aerodynamic constant K_a (eq 9), alpha (eq 17), the thrust limits, hover and
//! rotor power.

use crate::error::{check_above, Error, Result};

/// Parameters of a multirotor in vertical flight. [`Vehicle::rolling_spider`] (also
/// [`Default`]) gives the Parrot Rolling Spider of Section 5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Mass m \[kg\].
    pub mass: f64,
    /// Gravitational acceleration g [m/s^2].
    pub g: f64,
    /// Thrust coefficient C_t [-] (eq 9).
    pub ct: f64,
    /// Torque coefficient C_q [-] (Simulink model: C_q = C_t sqrt(C_t / 2)).
    pub cq: f64,
    /// Air density rho [kg/m^3] (constant, eq 16).
    pub rho: f64,
    /// Propeller radius r \[m\].
    pub r: f64,
    /// Largest rotor speed omega_max [rad/s].
    pub omega_max: f64,
    /// Smallest rotor speed omega_min [rad/s] (0: the rotors can stop, as in Section 5).
    pub omega_min: f64,
    /// Number of rotors n [-] (eq 10).
    pub n_rotors: u32,
    /// Drive efficiency eta in (0, 1]: electrical power = shaft power / eta (1: shaft power).
    pub eta: f64,
    /// Motor time constant tau \[s\] of the first-order lag of the rotor speed (0: static map).
    pub tau_motor: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        Self::rolling_spider()
    }
}

impl Vehicle {
    /// The Parrot Rolling Spider (Section 5; C_q, eta and tau from the Simulink model).
    pub fn rolling_spider() -> Self {
        let ct = 0.0107;
        Vehicle {
            mass: 0.068,
            g: 9.81,
            ct,
            cq: ct * (ct / 2.0).sqrt(),
            rho: 1.184,
            r: 0.033,
            omega_max: 2630.67,
            omega_min: 0.0,
            n_rotors: 4,
            eta: 1.0,
            tau_motor: 0.0,
        }
    }

    /// Checks every field; the error names the first bad field, its value and the allowed range.
    pub fn validate(&self) -> Result<()> {
        check_above("mass", self.mass, 0.0, false, "kg")?;
        check_above("g", self.g, 0.0, false, "m/s^2")?;
        check_above("ct", self.ct, 0.0, false, "")?;
        check_above("cq", self.cq, 0.0, true, "")?;
        check_above("rho", self.rho, 0.0, false, "kg/m^3")?;
        check_above("r", self.r, 0.0, false, "m")?;
        check_above("omega_max", self.omega_max, 0.0, false, "rad/s")?;
        if !(self.omega_min.is_finite() && self.omega_min >= 0.0 && self.omega_min < self.omega_max) {
            return Err(Error::range(
                "omega_min",
                self.omega_min,
                format!("must be finite, >= 0 and < omega_max = {} rad/s", self.omega_max),
            ));
        }
        if self.n_rotors == 0 {
            return Err(Error::range("n_rotors", 0.0, "must be >= 1"));
        }
        if !(self.eta.is_finite() && self.eta > 0.0 && self.eta <= 1.0) {
            return Err(Error::range("eta", self.eta, "must be in (0, 1]"));
        }
        check_above("tau_motor", self.tau_motor, 0.0, true, "s")?;
        let hover = self.hover_thrust();
        // A NaN thrust (constants whose product overflows: inf x 0) is refused too.
        if self.thrust_max().is_nan() || self.thrust_max() <= hover {
            return Err(Error::range(
                "omega_max",
                self.omega_max,
                format!(
                    "too low to hover: T_max = {:.6} N <= m g = {:.6} N; needs omega_max > {:.3} rad/s",
                    self.thrust_max(),
                    hover,
                    self.omega_at_thrust(hover)
                ),
            ));
        }
        if self.thrust_min().is_nan() || self.thrust_min() >= hover {
            return Err(Error::range(
                "omega_min",
                self.omega_min,
                format!(
                    "too high to descend: T_min >= m g; needs omega_min < {:.3} rad/s",
                    self.omega_at_thrust(hover)
                ),
            ));
        }
        Ok(())
    }

    /// `self` if [`Vehicle::validate`] accepts it.
    pub fn validated(self) -> Result<Self> {
        self.validate().map(|()| self)
    }

    /// Propeller disc area A = pi r^2 [m^2].
    pub fn rotor_area(&self) -> f64 {
        std::f64::consts::PI * self.r * self.r
    }

    /// Aerodynamic constant K_a = C_t rho A r^2 [N s^2/rad^2] (eq 9): one rotor's thrust is K_a omega^2.
    pub fn k_a(&self) -> f64 {
        self.ct * self.rho * self.rotor_area() * self.r * self.r
    }

    /// alpha = n K_a / m [m/s^2 per (rad/s)^2] (eq 17): acceleration per unit of u = omega^2 (eq 19).
    pub fn alpha(&self) -> f64 {
        f64::from(self.n_rotors) * self.k_a() / self.mass
    }

    /// u_max = omega_max^2 [(rad/s)^2] (eq 29).
    pub fn u_max(&self) -> f64 {
        self.omega_max * self.omega_max
    }

    /// Total thrust n K_a omega^2 \[N\] at rotor speed `omega` [rad/s] (eq 14).
    pub fn thrust_at_omega(&self, omega: f64) -> f64 {
        f64::from(self.n_rotors) * self.k_a() * omega * omega
    }

    /// Rotor speed [rad/s] that gives total thrust `thrust` \[N\] (inverse of eq 14; thrust >= 0).
    pub fn omega_at_thrust(&self, thrust: f64) -> f64 {
        (thrust.max(0.0) / (f64::from(self.n_rotors) * self.k_a())).sqrt()
    }

    /// Largest total thrust T_max = n K_a omega_max^2 \[N\] (the paper's alpha u_max, times m).
    pub fn thrust_max(&self) -> f64 {
        self.thrust_at_omega(self.omega_max)
    }

    /// Smallest total thrust n K_a omega_min^2 \[N\].
    pub fn thrust_min(&self) -> f64 {
        self.thrust_at_omega(self.omega_min)
    }

    /// Largest upward acceleration from thrust, T_max / m [m/s^2] (Section 5's T_max).
    pub fn accel_max(&self) -> f64 {
        self.thrust_max() / self.mass
    }

    /// Smallest acceleration from thrust, T_min / m [m/s^2].
    pub fn accel_min(&self) -> f64 {
        self.thrust_min() / self.mass
    }

    /// Hover thrust m g \[N\].
    pub fn hover_thrust(&self) -> f64 {
        self.mass * self.g
    }

    /// Hover rotor speed [rad/s].
    pub fn hover_omega(&self) -> f64 {
        self.omega_at_thrust(self.hover_thrust())
    }

    /// c in P = c omega^3 [W s^3/rad^3]: rotor power n C_q rho A r^3 omega^3 / eta.
    pub fn power_coefficient(&self) -> f64 {
        f64::from(self.n_rotors) * self.cq * self.rho * self.rotor_area() * self.r.powi(3) / self.eta
    }

    /// Electrical power \[W\] of all rotors at rotor speed `omega` [rad/s].
    pub fn power_at_omega(&self, omega: f64) -> f64 {
        self.power_coefficient() * omega.powi(3)
    }
}
