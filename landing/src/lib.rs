//! # landing
//!
//! The physics of the project, written once: the vertical dynamics of a multirotor (the Parrot
//! Rolling Spider by default), the optimal landing profiles of the paper "On Obtaining
//! Energy-Optimal Trajectories for Landing of UAVs" (Sections 5-7, corrected as in
//! `shared/NOTES.md`), the paper's beta search (Appendix A), the numbers of its Table 1, and the altitude
//! sensing chain (sonar, accelerometer, delay, Kalman filter) of the Parrot support package.
//!
//! Pure, safe Rust with no FFI; every public constructor validates its input and returns an
//! [`Error`] rather than panicking.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod beta;
pub mod control;
mod error;
pub mod guidance;
pub mod land_detector;
pub mod metrics;
pub mod plant;
pub mod profiles;
pub mod sensing;
pub mod vehicle;

pub use error::{Error, Result};
pub use plant::{Plant, PlantOutput, PlantState};
pub use profiles::{build, Descent, Kinematics, Profile, ProfileKind, ProfileOptions, Sample};
pub use sensing::{Sensing, SensingOutput, SensorConfig};
pub use vehicle::Vehicle;
