//! # AltitudeSensing
//!
//! The FMI 2.0 / 3.0 co-simulation FMU of the altitude sensing chain in [`landing::sensing`]:
//! the variable table and the glue are in [`model`]; the FMI plumbing is `fmi-slave`'s.

pub mod model;

pub use model::AltitudeSensing;

fmi_slave::export_fmu!(model::AltitudeSensing);
