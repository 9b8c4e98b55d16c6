//! fmi-slave's C-API fuzzer against this FMU's exported functions, FMI 2.0 and 3.0
//! (`FMI_SLAVE_FUZZ_CALLS` calls per seed for long runs).
fmi_slave::fuzz_tests!(fmu_controller);
