//! What the guidance believes the vehicle can do now: its mass (from the hover thrust it has
//! learned), the thrust it plans with, and the thrust it has.

use crate::vehicle::Vehicle;

/// The vehicle as the guidance estimates it, for one replanning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capability {
    /// Mass \[kg\]: the learned hover thrust / g.
    pub mass: f64,
    /// Gravitational acceleration [m/s^2].
    pub g: f64,
    /// The least thrust the rotors give \[N\] (omega_min).
    pub thrust_min: f64,
    /// The thrust a plan may use \[N\]: `thrust_reserve` x [`Capability::thrust_full`], so that
    /// feedback keeps authority.
    pub thrust_plan: f64,
    /// The thrust the vehicle is estimated to have \[N\]: the learned ceiling, at most what the
    /// altitude loop may command. Only a landing that cannot be made otherwise uses more than
    /// [`Capability::thrust_plan`].
    pub thrust_full: f64,
}

impl Capability {
    /// Falling acceleration at the least thrust, g - T_min/m [m/s^2] (> 0).
    pub fn a_fall(&self) -> f64 {
        self.g - self.thrust_min / self.mass
    }

    /// Braking acceleration the plans use, T_plan/m - g [m/s^2] (> 0).
    pub fn a_plan(&self) -> f64 {
        self.thrust_plan / self.mass - self.g
    }

    /// Braking acceleration at the whole estimated thrust, T_full/m - g [m/s^2].
    pub fn a_full(&self) -> f64 {
        self.thrust_full / self.mass - self.g
    }

    /// The thrust \[N\] that gives vertical acceleration `az` [m/s^2]: m (az + g).
    pub fn thrust_for(&self, az: f64) -> f64 {
        self.mass * (az + self.g)
    }

    /// `nominal` with this mass and the rotor speed limit at which it gives exactly
    /// [`Capability::thrust_plan`]: the vehicle the profiles are planned for.
    pub fn plan_vehicle(&self, nominal: &Vehicle) -> Vehicle {
        Vehicle {
            mass: self.mass,
            omega_max: nominal.omega_at_thrust(self.thrust_plan),
            ..*nominal
        }
    }
}
