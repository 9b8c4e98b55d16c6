//! The checked-in model descriptions in `modelDescription/` are what the code generates.
//! Regenerate them with `FMI_SLAVE_UPDATE_XML=1 cargo test -p fmu-controller --test model_description`.

use fmu_controller::AltitudeController;
use std::path::Path;

#[test]
fn variable_table_is_consistent() {
    fmi_slave::check_table::<AltitudeController>().unwrap();
}

#[test]
fn checked_in_model_descriptions_are_current() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../modelDescription");
    fmi_slave::check_model_descriptions::<AltitudeController>(&dir).unwrap();
}
