//! # autotuner
//!
//! Tunes the altitude controller of a multirotor to track optimal landing profiles: it loads the
//! QuadrotorPlant and LandingReference FMUs, closes the loop, searches the gains, and writes
//! gain tables for firmware. It also recomputes the paper's Table 1 and beta table from the
//! `landing` crate.

pub mod bench;
pub mod beta_table;
pub mod bundle;
pub mod energy;
pub mod error;
pub mod export;
pub mod fmu;
pub mod objective;
pub mod plot;
pub mod robust;
pub mod scenario;
pub mod scenario_set;
pub mod schedule;
pub mod sim;
pub mod table1;
pub mod traces;
pub mod tune;
