//! # autotuner
//!
//! Tunes the altitude controller of a multirotor to track optimal landing profiles: it loads the
//! QuadrotorPlant, LandingReference and AltitudeSensing FMUs, closes the loop, searches the
//! gains, and writes gain tables for firmware. It also recomputes the paper's Table 1 and beta
//! table from the `landing` crate.
//!
//! The folders follow the data flow: [`cosim`] (FMUs and the master loop) -> [`tuning`]
//! (scenario -> objective -> optimiser) -> [`export`] (tables, firmware files, plots); [`tables`]
//! holds the paper's numbers computed from `landing` directly. The modules are re-exported at the
//! top so that `autotuner::sim`, `autotuner::tune`, ... name them without their stage.

pub mod cli;
pub mod cosim;
pub mod error;
pub mod export;
pub mod tables;
pub mod tuning;

pub use cosim::{bench, bundle, fmu, sim, starts};
pub use export::{plot, ssp};
pub use tables::{beta_table, energy, table1, traces};
pub use tuning::{
    grid_local, lbfgs_fd, method_study, objective, optimum, robust, scenario, scenario_set, schedule, stop, tune,
};
