//! The AltitudeSensing chain's contract: the true state it samples, the readings and the
//! estimate it outputs, and its parameters.

use super::{lookup_all, spec, Spec, BOOL, INT, REAL};
use crate::cosim::fmu::description::Description;
use crate::error::Result;

#[derive(Debug, Clone, Copy)]
pub(in crate::cosim::fmu) struct SensingVars {
    /// z, vz, az (one set call, before initialisation: the state the filter starts from).
    pub(in crate::cosim::fmu) inputs: [u32; 3],
    /// z, az: the inputs each step samples (one set call per period; `vz` is read only at
    /// initialisation, so the loop does not set it again).
    pub(in crate::cosim::fmu) sampled: [u32; 2],
    /// z_sonar, az_imu, z_est, vz_est (one get call, for a trace).
    pub(in crate::cosim::fmu) outputs: [u32; 4],
    /// z_est, vz_est, az_imu (one get call per period).
    pub(in crate::cosim::fmu) estimate: [u32; 3],
}

const SENSING_SPECS: [Spec; 17] = [
    spec("z", "input", REAL, Some("m")),
    spec("vz", "input", REAL, Some("m/s")),
    spec("az", "input", REAL, Some("m/s2")),
    spec("z_sonar", "output", REAL, Some("m")),
    spec("az_imu", "output", REAL, Some("m/s2")),
    spec("z_est", "output", REAL, Some("m")),
    spec("vz_est", "output", REAL, Some("m/s")),
    spec("sample_time", "parameter", REAL, Some("s")),
    spec("sonar_noise", "parameter", REAL, Some("m")),
    spec("sonar_min", "parameter", REAL, Some("m")),
    spec("accel_noise", "parameter", REAL, Some("m/s2")),
    spec("kf_q", "parameter", REAL, None),
    spec("kf_r", "parameter", REAL, None),
    spec("outlier_max", "parameter", REAL, Some("m")),
    spec("delay", "parameter", INT, None),
    spec("seed", "parameter", INT, None),
    spec("noise", "parameter", BOOL, None),
];

impl SensingVars {
    pub(in crate::cosim::fmu) fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v = lookup_all(desc, fmu, &SENSING_SPECS)?;
        Ok(SensingVars {
            inputs: [v[0].vr, v[1].vr, v[2].vr],
            sampled: [v[0].vr, v[2].vr],
            outputs: [v[3].vr, v[4].vr, v[5].vr, v[6].vr],
            estimate: [v[5].vr, v[6].vr, v[4].vr],
        })
    }
}
