//! # AltitudeController
//!
//! The FMI 2.0 / 3.0 co-simulation FMU of the altitude PID in [`landing::control`] (eq 60):
//! the variable table and the glue are in [`model`]; the FMI plumbing is `fmi-slave`'s.

pub mod model;

pub use model::AltitudeController;

fmi_slave::export_fmu!(model::AltitudeController);
