//! Tuning, top-down: the scenario (and scenario sets) -> the objective (runs, cost, aggregate)
//! -> the optimiser (argmin, multi-start, rayon) -> robust validation and the gain schedule.

pub mod grid_local;
pub mod lbfgs_fd;
pub mod method_study;
pub mod objective;
pub mod optimum;
pub mod robust;
pub mod scenario;
pub mod scenario_set;
pub mod schedule;
pub mod stop;
pub mod tune;
