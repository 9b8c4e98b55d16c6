//! The vehicle parameters (`m`, `g`, `Ct`, `Cq`, `rho`, `r`, `omega_max`, `omega_min`,
//! `n_rotors`, `eta`, `tau_motor`): required of the LandingReference, optional for a plant.

use super::{spec, variable_error, Spec, Var, INT, REAL};
use crate::error::Result;
use std::fmt;

/// The vehicle parameters, in the order of [`vehicle_values`]: all required of the
/// LandingReference, optional for a plant.
const VEHICLE_SPECS: [Spec; 11] = [
    spec("m", "parameter", REAL, Some("kg")),
    spec("g", "parameter", REAL, Some("m/s2")),
    spec("Ct", "parameter", REAL, None),
    spec("Cq", "parameter", REAL, None),
    spec("rho", "parameter", REAL, Some("kg/m3")),
    spec("r", "parameter", REAL, Some("m")),
    spec("omega_max", "parameter", REAL, Some("rad/s")),
    spec("omega_min", "parameter", REAL, Some("rad/s")),
    spec("n_rotors", "parameter", INT, None),
    spec("eta", "parameter", REAL, None),
    spec("tau_motor", "parameter", REAL, Some("s")),
];

/// A vehicle parameter's value (`n_rotors` is an Integer, the others Real).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Value {
    Real(f64),
    Int(u32),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Int(n) => write!(f, "{n}"),
        }
    }
}

/// The parameters of `v` in the order of [`VEHICLE_SPECS`].
fn vehicle_values(v: &landing::Vehicle) -> [Value; 11] {
    use Value::Real as R;
    [
        R(v.mass),
        R(v.g),
        R(v.ct),
        R(v.cq),
        R(v.rho),
        R(v.r),
        R(v.omega_max),
        R(v.omega_min),
        Value::Int(v.n_rotors),
        R(v.eta),
        R(v.tau_motor),
    ]
}

/// An FMU's vehicle parameters in the order of [`VEHICLE_SPECS`] (None: it has no such
/// parameter).
#[derive(Debug, Clone, Copy)]
pub(in crate::cosim::fmu) struct VehicleVars([Option<Var>; 11]);

impl VehicleVars {
    /// Each parameter as `get` finds it.
    pub(super) fn map(mut get: impl FnMut(&Spec) -> Result<Option<Var>>) -> Result<Self> {
        let mut vars = [None; 11];
        for (var, s) in vars.iter_mut().zip(&VEHICLE_SPECS) {
            *var = get(s)?;
        }
        Ok(VehicleVars(vars))
    }

    /// The names of the parameters the FMU lacks.
    pub(super) fn absent(&self) -> Vec<&'static str> {
        VEHICLE_SPECS
            .iter()
            .zip(&self.0)
            .filter(|(_, v)| v.is_none())
            .map(|(s, _)| s.name)
            .collect()
    }

    /// Refuses `v` if it needs a value for a parameter the FMU `fmu` lacks: such a parameter is
    /// taken to hold the nominal Rolling Spider's value, so a run that wants another (a
    /// scenario's heavier plant, sagging battery or motor lag) cannot be flown on this FMU.
    pub(in crate::cosim::fmu) fn check(&self, fmu: &str, v: &landing::Vehicle) -> Result<()> {
        let nominal = vehicle_values(&landing::Vehicle::rolling_spider());
        let wanted = VEHICLE_SPECS.iter().zip(&self.0).zip(vehicle_values(v)).zip(nominal);
        for (((s, var), want), assumed) in wanted {
            if var.is_none() && want != assumed {
                let unit = s.unit.map_or(String::new(), |u| format!(" {u}"));
                return Err(variable_error(
                    fmu,
                    s.name,
                    format!(
                        "the run needs the plant's {} = {want}{unit}, but the plant has no such \
                         parameter (without it, it is taken to be the Rolling Spider's \
                         {assumed}{unit}); give the plant the parameter or keep the scenario at the \
                         nominal value",
                        s.name
                    ),
                ));
            }
        }
        Ok(())
    }
}
