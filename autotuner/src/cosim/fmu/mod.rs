//! The FMU backend: the QuadrotorPlant, LandingReference, AltitudeSensing and
//! AltitudeController co-simulation FMUs (FMI 2.0 or 3.0) through the `fmi` crate.
//!
//! - Each archive is imported once ([`FmuSet::load`]: `fmi::import::from_path` extracts it to a
//!   temporary directory, which lives as long as the set). The FMI version is read from the
//!   archive first (`fmi::import::peek_descr_path`).
//! - The variables the loop uses are looked up by name in `modelDescription.xml` and checked for
//!   type, causality and unit (declared on the variable or on its declared type); a missing or
//!   mismatched one is an [`Error::Variable`](crate::error::Error::Variable) naming it. The
//!   plant may be any FMU that meets the plant contract (the doc comment on `PLANT_THRUST_CMD`
//!   in `contract/plant.rs`: required and optional variables, and what the tuner does without an
//!   optional one); the other three must be ours.
//! - Instances are not `Send`, so each worker thread instantiates one plant, one reference, one
//!   sensing chain and one controller the first time it evaluates with a set
//!   ([`with_thread_backend`]) and keeps them in a thread-local pool; every later run on that thread re-uses them through `reset`, then sets
//!   the parameters and enters/exits initialisation. [`FmuSet::instantiations`] counts them.
//!
//! The modules, in the order a run needs them:
//! - `description`: the parts of `modelDescription.xml` the loop reads ([`parse_description`]);
//! - `contract`: each FMU's variable contract, one file per FMU (`plant`, `reference`,
//!   `sensing`, `controller`) and the vehicle parameters they share (`vehicle`), looked up and
//!   checked against a description;
//! - `loader`: the archives imported and checked as one [`FmuSet`] ([`FmuPaths`], [`Part`],
//!   [`LoadError`]);
//! - `instance`: one FMU instance of either FMI version, its get/set/step calls;
//! - `backend`: [`FmuBackend`], one instance of each FMU driven as a [`crate::sim::Backend`];
//! - `pool`: the per-thread backends ([`with_thread_backend`]);
//! - `isolated`: a plant in worker processes ([`isolated::Isolation`], [`FmuSet::load_isolated`]).

mod backend;
mod contract;
mod description;
mod instance;
pub mod isolated;
mod loader;
mod pool;

pub use backend::FmuBackend;
pub use contract::reference::{guidance_enum, profile_enum};
pub use description::{parse_description, Description, VarDesc, VarKind};
pub use loader::{FmuPaths, FmuSet, LoadError, Part, CONTROLLER_FILE, PLANT_FILE, REFERENCE_FILE, SENSING_FILE};
pub use pool::with_thread_backend;
