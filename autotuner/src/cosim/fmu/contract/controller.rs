//! The AltitudeController's contract: the reference and the estimate it is fed, the thrust
//! command it outputs, its gains and modes, and the land detector (optional).

use super::{find, lookup_all, spec, Spec, Units, Var, BOOL, INT, REAL};
use crate::cosim::fmu::description::Description;
use crate::error::Result;

#[derive(Debug, Clone, Copy)]
pub(in crate::cosim::fmu) struct ControllerVars {
    /// z_ref, vz_ref, thrust_ff, z, vz and, when the controller has one, az_meas (one set
    /// call of the first `n_inputs`).
    pub(in crate::cosim::fmu) inputs: [u32; 6],
    pub(in crate::cosim::fmu) n_inputs: usize,
    pub(in crate::cosim::fmu) thrust_cmd: Var,
    /// When the land detector cut the motors (optional, with `az_meas`: without them the
    /// controller has no land detector and a landing is never declared).
    pub(in crate::cosim::fmu) landed_time: Option<Var>,
}

/// The land detector's accelerometer input and its declaration time (optional together).
const CONTROLLER_LAND_DETECTOR: [Spec; 2] = [
    spec("az_meas", "input", REAL, Some("m/s2")),
    spec("landed_time", "output", REAL, Some("s")),
];

const CONTROLLER_SPECS: [Spec; 16] = [
    spec("z_ref", "input", REAL, Some("m")),
    spec("vz_ref", "input", REAL, Some("m/s")),
    spec("thrust_ff", "input", REAL, Some("N")),
    spec("z", "input", REAL, Some("m")),
    spec("vz", "input", REAL, Some("m/s")),
    spec("thrust_cmd", "output", REAL, Some("N")),
    spec("Kp", "parameter", REAL, Some("N/m")),
    spec("Ki", "parameter", REAL, Some("N/(m.s)")),
    spec("Kd", "parameter", REAL, Some("N.s/m")),
    spec("thrust_max", "parameter", REAL, Some("N")),
    spec("sample_time", "parameter", REAL, Some("s")),
    spec("m", "parameter", REAL, Some("kg")),
    spec("g", "parameter", REAL, Some("m/s2")),
    spec("derivative", "parameter", INT, None),
    spec("feedforward", "parameter", INT, None),
    spec("anti_windup", "parameter", BOOL, None),
];

impl ControllerVars {
    pub(in crate::cosim::fmu) fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v = lookup_all(desc, fmu, &CONTROLLER_SPECS)?;
        let [az, landed] = CONTROLLER_LAND_DETECTOR.map(|s| find(desc, fmu, &s, Units::IfDeclared, &mut Vec::new()));
        let detector = az?.zip(landed?);
        Ok(ControllerVars {
            inputs: [
                v[0].vr,
                v[1].vr,
                v[2].vr,
                v[3].vr,
                v[4].vr,
                detector.map_or(0, |(a, _)| a.vr),
            ],
            n_inputs: if detector.is_some() { 6 } else { 5 },
            thrust_cmd: v[5],
            landed_time: detector.map(|(_, l)| l),
        })
    }
}
