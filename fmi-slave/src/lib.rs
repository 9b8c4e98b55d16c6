//! A thin FMI 2.0 + FMI 3.0 co-simulation export layer.
//!
//! A model implements the safe [`Model`] trait (a static variable table, start values via
//! `Default`, get/set by value reference, `exit_initialization`, `do_step`, `save`/`load`);
//! [`export_fmu!`] then exports the complete co-simulation C API of both FMI versions from the
//! same shared library, and [`model_description`] generates both `modelDescription.xml`
//! files from the table. Everything FMI — the state machine ([`state`]), argument and value
//! checks, logging, FMU state handling — lives here, in the style of the Modelica
//! Reference-FMUs: each model a small file with a variable table, one shared framework.
//!
//! There is no global state: each instance is an independent `Box`, usable from any thread
//! (one thread at a time, as the standard requires).
//!
//! Layout, in the order of the FMI state machine:
//! [`model`] (trait, table types), [`xml`] and [`token`] (model description),
//! [`state`] (allowed states per function), [`lookup`] (value references), [`instance`] (instance, logging, dispatcher),
//! [`common`], [`fmi2`], [`fmi3`] (entry point bodies), [`serialize`] (state bytes),
//! the macro in `export.rs`, and [`api`] (the exported functions as a table).

pub mod api;
pub mod common;
mod export;
pub mod fmi2;
pub mod fmi3;
#[cfg(feature = "fuzz")]
pub mod fuzz;
pub mod instance;
pub mod lookup;
pub mod model;
pub mod serialize;
pub mod state;
pub mod token;
pub mod xml;

/// The bindgen bindings of the official FMI headers (`fmi_sys::fmi2`, `fmi_sys::fmi3`).
pub use fmi_sys as sys;

pub use model::{
    check_table, Causality, DefaultExperiment, EnumItem, EnumerationType, Initial, Model, ModelInfo, Value, VarType,
    Variability, Variable,
};
pub use serialize::{StateError, StateReader, StateWriter};
pub use xml::{check_model_descriptions, instantiation_token, model_description, write_model_descriptions, FmiVersion};
