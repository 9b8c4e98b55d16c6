//! The LandingReference's contract: its parameters, the outputs the loop reads and the
//! guidance inputs it sets, and the values of its two enumerations.

use super::vehicle::VehicleVars;
use super::{lookup, lookup_all, spec, Spec, Var, INT, REAL};
use crate::cosim::fmu::description::Description;
use crate::error::Result;
use crate::scenario::GuidanceMode;
use landing::ProfileKind;

/// The reference's variables the loop reads and writes itself (its parameters are set by name
/// from [`crate::starts`]).
#[derive(Debug, Clone, Copy)]
pub(in crate::cosim::fmu) struct ReferenceVars {
    /// z_ref, vz_ref, thrust_ff (one get call per period).
    pub(in crate::cosim::fmu) reals: [u32; 3],
    pub(in crate::cosim::fmu) duration: Var,
    /// z_est, vz_est, az_meas, thrust_cmd (one set call per period, replan only).
    pub(in crate::cosim::fmu) inputs: [u32; 4],
}

const REFERENCE_SPECS: [Spec; 19] = [
    spec("profile", "parameter", INT, None),
    spec("h_start", "parameter", REAL, Some("m")),
    spec("h_end", "parameter", REAL, Some("m")),
    spec("t_start", "parameter", REAL, Some("s")),
    spec("beta", "parameter", REAL, None),
    spec("t_land", "parameter", REAL, Some("s")),
    spec("z_ref", "output", REAL, Some("m")),
    spec("vz_ref", "output", REAL, Some("m/s")),
    spec("thrust_ff", "output", REAL, Some("N")),
    spec("duration", "calculatedParameter", REAL, Some("s")),
    spec("guidance", "parameter", INT, None),
    spec("delay", "parameter", INT, None),
    spec("thrust_reserve", "parameter", REAL, None),
    spec("thrust_max", "parameter", REAL, Some("N")),
    spec("accel_noise", "parameter", REAL, Some("m/s2")),
    spec("z_est", "input", REAL, Some("m")),
    spec("vz_est", "input", REAL, Some("m/s")),
    spec("az_meas", "input", REAL, Some("m/s2")),
    spec("thrust_cmd", "input", REAL, Some("N")),
];

impl ReferenceVars {
    pub(in crate::cosim::fmu) fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v = lookup_all(desc, fmu, &REFERENCE_SPECS)?;
        // The reference must have every vehicle parameter (the plant may lack some).
        VehicleVars::map(|s| lookup(desc, fmu, s).map(Some))?;
        Ok(ReferenceVars {
            reals: [v[6].vr, v[7].vr, v[8].vr],
            duration: v[9],
            inputs: [v[15].vr, v[16].vr, v[17].vr, v[18].vr],
        })
    }
}

/// The LandingReference's `guidance` enumeration value (1 open loop, 2 replan).
pub fn guidance_enum(g: GuidanceMode) -> i32 {
    match g {
        GuidanceMode::OpenLoop => 1,
        GuidanceMode::Replan => 2,
    }
}

/// The LandingReference's `profile` enumeration value (1..=5, the order of `ProfileKind::ALL`).
pub fn profile_enum(kind: ProfileKind) -> i32 {
    match kind {
        ProfileKind::MinimumTime => 1,
        ProfileKind::MinimumEnergy => 2,
        ProfileKind::VelocityPenalized => 3,
        ProfileKind::VelocityPenalizedPaper => 4,
        ProfileKind::EnergyOptimal => 5,
    }
}
