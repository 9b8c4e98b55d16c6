//! The vehicle parameters that QuadrotorPlant and LandingReference both expose, written once:
//! their variables (value references 100..=110, Rolling Spider defaults, units, ranges), get/set
//! against a [`landing::Vehicle`], and their bytes in a saved FMU state.
//!
//! The ranges are what the FMI layer checks on every set; whether the set of values makes a
//! vehicle that can hover and descend is checked by [`Vehicle::validate`] at
//! exitInitializationMode.

#![forbid(unsafe_code)]

use fmi_slave::{Causality, StateError, StateReader, StateWriter, Value, VarType, Variability, Variable};
use landing::Vehicle;

/// Value references of the vehicle parameters.
pub mod vr {
    /// Mass \[kg\].
    pub const M: u32 = 100;
    /// Gravity [m/s2].
    pub const G: u32 = 101;
    /// Thrust coefficient.
    pub const CT: u32 = 102;
    /// Torque coefficient.
    pub const CQ: u32 = 103;
    /// Air density [kg/m3].
    pub const RHO: u32 = 104;
    /// Propeller radius \[m\].
    pub const R: u32 = 105;
    /// Largest rotor speed [rad/s].
    pub const OMEGA_MAX: u32 = 106;
    /// Smallest rotor speed [rad/s].
    pub const OMEGA_MIN: u32 = 107;
    /// Number of rotors.
    pub const N_ROTORS: u32 = 108;
    /// Drive efficiency.
    pub const ETA: u32 = 109;
    /// Motor time constant \[s\].
    pub const TAU_MOTOR: u32 = 110;
}

/// The vehicle parameters' variables.
pub const VARIABLES: [Variable; 11] = [
    Variable::parameter("m", vr::M, "kg", 1e-6, 1e4, "Mass (Section 5)"),
    Variable::parameter("g", vr::G, "m/s2", 0.01, 100.0, "Gravitational acceleration"),
    Variable::parameter("Ct", vr::CT, "1", 1e-9, 1.0, "Thrust coefficient C_t (eq 9)"),
    Variable::parameter(
        "Cq",
        vr::CQ,
        "1",
        0.0,
        1.0,
        "Torque coefficient C_q (rotor power n C_q rho A r^3 omega^3)",
    ),
    Variable::parameter("rho", vr::RHO, "kg/m3", 0.01, 10.0, "Air density (constant, eq 16)"),
    Variable::parameter("r", vr::R, "m", 1e-4, 10.0, "Propeller radius"),
    Variable::parameter("omega_max", vr::OMEGA_MAX, "rad/s", 1.0, 1e6, "Largest rotor speed"),
    Variable::parameter(
        "omega_min",
        vr::OMEGA_MIN,
        "rad/s",
        0.0,
        1e6,
        "Smallest rotor speed (0: rotors can stop)",
    ),
    Variable::new(
        "n_rotors",
        vr::N_ROTORS,
        VarType::Int32,
        Causality::Parameter,
        Variability::Fixed,
    )
    .min(1.0)
    .max(16.0)
    .description("Number of rotors"),
    Variable::parameter(
        "eta",
        vr::ETA,
        "1",
        1e-3,
        1.0,
        "Drive efficiency: electrical power = shaft power / eta",
    ),
    Variable::parameter(
        "tau_motor",
        vr::TAU_MOTOR,
        "s",
        0.0,
        10.0,
        "Motor time constant (0: static motor map)",
    ),
];

/// A model's own variables followed by the vehicle's: `C` must be `A + 11` (checked when the
/// constant is evaluated, so a wrong count does not compile).
pub const fn with_vehicle<const A: usize, const C: usize>(own: [Variable; A]) -> [Variable; C] {
    assert!(
        A > 0 && A + VARIABLES.len() == C,
        "the table's length must be the model's variables + 11"
    );
    let mut out = [own[0]; C];
    let mut i = 0;
    while i < A {
        out[i] = own[i];
        i += 1;
    }
    let mut j = 0;
    while j < VARIABLES.len() {
        out[A + j] = VARIABLES[j];
        j += 1;
    }
    out
}

/// The value of vehicle parameter `vr`, or `None` if `vr` is not one.
pub fn get(v: &Vehicle, vr: u32) -> Option<Value> {
    let x = match vr {
        vr::M => v.mass,
        vr::G => v.g,
        vr::CT => v.ct,
        vr::CQ => v.cq,
        vr::RHO => v.rho,
        vr::R => v.r,
        vr::OMEGA_MAX => v.omega_max,
        vr::OMEGA_MIN => v.omega_min,
        vr::N_ROTORS => return Some(Value::Int32(v.n_rotors as i32)),
        vr::ETA => v.eta,
        vr::TAU_MOTOR => v.tau_motor,
        _ => return None,
    };
    Some(Value::Float64(x))
}

/// Sets vehicle parameter `vr`; `false` if `vr` is not one (the layer has checked type and
/// range already).
pub fn set(v: &mut Vehicle, vr: u32, value: Value) -> bool {
    let field = match vr {
        vr::M => &mut v.mass,
        vr::G => &mut v.g,
        vr::CT => &mut v.ct,
        vr::CQ => &mut v.cq,
        vr::RHO => &mut v.rho,
        vr::R => &mut v.r,
        vr::OMEGA_MAX => &mut v.omega_max,
        vr::OMEGA_MIN => &mut v.omega_min,
        vr::ETA => &mut v.eta,
        vr::TAU_MOTOR => &mut v.tau_motor,
        vr::N_ROTORS => {
            if let Value::Int32(n) = value {
                v.n_rotors = n.max(1) as u32;
            }
            return true;
        }
        _ => return false,
    };
    if let Value::Float64(x) = value {
        *field = x;
    }
    true
}

/// Writes the vehicle into a saved state.
pub fn save(v: &Vehicle, w: &mut StateWriter) {
    for x in [
        v.mass,
        v.g,
        v.ct,
        v.cq,
        v.rho,
        v.r,
        v.omega_max,
        v.omega_min,
        v.eta,
        v.tau_motor,
    ] {
        w.f64(x);
    }
    w.u32(v.n_rotors);
}

/// Reads a vehicle written by [`save`]; it must validate.
pub fn load(r: &mut StateReader<'_>) -> Result<Vehicle, StateError> {
    let v = Vehicle {
        mass: r.f64()?,
        g: r.f64()?,
        ct: r.f64()?,
        cq: r.f64()?,
        rho: r.f64()?,
        r: r.f64()?,
        omega_max: r.f64()?,
        omega_min: r.f64()?,
        eta: r.f64()?,
        tau_motor: r.f64()?,
        n_rotors: r.u32()?,
    };
    v.validate().map_err(|e| StateError(e.to_string()))?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_variable_round_trips_through_get_and_set() {
        let mut v = Vehicle::rolling_spider();
        for var in VARIABLES {
            let value = get(&v, var.vr).expect("a vehicle variable");
            let changed = match value {
                Value::Float64(x) => Value::Float64(x * 0.5 + 1e-3),
                Value::Int32(n) => Value::Int32(n + 2),
                other => panic!("unexpected {other:?}"),
            };
            assert!(set(&mut v, var.vr, changed));
            assert_eq!(get(&v, var.vr), Some(changed), "{}", var.name);
        }
        assert_eq!(get(&v, 99), None);
        assert!(!set(&mut v, 111, Value::Float64(1.0)));
    }

    #[test]
    fn defaults_lie_within_the_declared_ranges() {
        let v = Vehicle::rolling_spider();
        for var in VARIABLES {
            let x = match get(&v, var.vr).unwrap() {
                Value::Float64(x) => x,
                Value::Int32(n) => f64::from(n),
                _ => unreachable!(),
            };
            let (lo, hi) = var.bounds();
            assert!(
                lo.is_none_or(|l| x >= l) && hi.is_none_or(|h| x <= h),
                "{} = {x}",
                var.name
            );
        }
    }

    #[test]
    fn state_bytes_round_trip() {
        let v = Vehicle {
            tau_motor: 0.02,
            ..Vehicle::rolling_spider()
        };
        let mut w = StateWriter::new();
        save(&v, &mut w);
        let bytes = w.into_bytes();
        let mut r = StateReader::new(&bytes);
        assert_eq!(load(&mut r).unwrap(), v);
    }
}
