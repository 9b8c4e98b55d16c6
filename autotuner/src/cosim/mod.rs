//! Co-simulation: the FMU bundle, the master loop that closes reference -> controller -> plant ->
//! sensing, its two backends (`landing` natively, the FMUs through the `fmi` crate), and the
//! benchmarks of that loop.

pub mod bench;
pub mod bundle;
pub mod fmu;
pub mod sim;
pub mod starts;
