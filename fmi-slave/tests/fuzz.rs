//! The C-API fuzzer (`fmi_slave::fuzz`) against the example model, FMI 2.0 and 3.0
//! (`cargo test -p fmi-slave --features fuzz --test fuzz`; `FMI_SLAVE_FUZZ_CALLS` for long runs).

#[path = "../examples/falling_mass/model.rs"]
#[allow(dead_code)]
mod model;

fmi_slave::export_fmu!(model::FallingMass);

fmi_slave::fuzz_tests!(crate);
