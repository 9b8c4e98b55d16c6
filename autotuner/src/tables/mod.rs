//! The paper's numbers straight from `landing`: Table 1, the beta table, the energy-optimal
//! front and altitude table, and open-loop traces.

pub mod beta_table;
pub mod energy;
pub mod table1;
pub mod traces;
