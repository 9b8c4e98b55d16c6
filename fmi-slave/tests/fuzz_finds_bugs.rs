//! The fuzzer fails on a broken FMU: the example model with a planted bug, one at a time, each
//! caught by a different check of `fmi_slave::fuzz` through the real C API.

#[path = "../examples/falling_mass/model.rs"]
#[allow(dead_code)]
mod model;

use std::panic::catch_unwind;
use std::sync::atomic::{AtomicU8, Ordering};

use fmi_slave::{FmiVersion, Model, ModelInfo, StateError, StateReader, StateWriter, Value, Variable};
use model::{FallingMass, VARIABLES, VR_H, VR_MASS, VR_THRUST};

/// The bug planted in [`Buggy`] now.
static BUG: AtomicU8 = AtomicU8::new(0);
const PANICS_AT_MAX_MASS: u8 = 1;
const INFINITE_HEIGHT_FOR_HUGE_THRUST: u8 = 2;
const FORGETS_THRUST: u8 = 3;

fn bug() -> u8 {
    BUG.load(Ordering::Relaxed)
}

/// FallingMass and the bug.
#[derive(Debug, Clone, Default)]
pub struct Buggy(FallingMass);

impl Model for Buggy {
    const INFO: ModelInfo = ModelInfo {
        model_name: "Buggy",
        model_identifier: "buggy",
        ..FallingMass::INFO
    };
    const VARIABLES: &'static [Variable] = VARIABLES;

    fn get(&self, vr: u32) -> Value {
        if bug() == INFINITE_HEIGHT_FOR_HUGE_THRUST && vr == VR_H && self.0.thrust > 1e200 {
            return Value::Float64(f64::INFINITY);
        }
        self.0.get(vr)
    }

    fn set(&mut self, vr: u32, value: Value) {
        if !(bug() == FORGETS_THRUST && vr == VR_THRUST) {
            self.0.set(vr, value);
        }
    }

    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        self.0.exit_initialization(start_time)
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        if bug() == PANICS_AT_MAX_MASS && self.0.mass == 100.0 {
            panic!("planted bug");
        }
        self.0.do_step(t, h)
    }

    fn save(&self, w: &mut StateWriter) {
        self.0.save(w);
    }

    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError> {
        FallingMass::load(r).map(Buggy)
    }
}

fmi_slave::export_fmu!(Buggy);

#[test]
fn the_fuzzer_finds_each_planted_bug() {
    assert_eq!(model::VARIABLES[usize::try_from(VR_MASS).unwrap()].max, Some(100.0));
    for (planted, found) in [
        (PANICS_AT_MAX_MASS, "panic: planted bug"),
        // read back, or (the layer checks a loaded state's values) in a state that does not load
        (INFINITE_HEIGHT_FOR_HUGE_THRUST, "inf"),
        (FORGETS_THRUST, "vr 6 reads back"),
    ] {
        BUG.store(planted, Ordering::Relaxed);
        for version in [FmiVersion::V2, FmiVersion::V3] {
            let failure =
                catch_unwind(|| fmi_slave::fuzz::run_seeds::<__fmi_slave_exports::Fmu>(version, 1..4, 20_000))
                    .expect_err("the fuzzer must find the bug");
            let message = failure.downcast_ref::<String>().map_or("", String::as_str);
            assert!(message.contains(found), "bug {planted}, FMI {version:?}: {message}");
        }
    }
}
