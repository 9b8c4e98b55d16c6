//! The FMU state (`save`/`load`, what get/set/serialize FMU state use) of a chain on the sonar's
//! floor, where the barometer, its drift and its offset estimate are live: the restored model
//! continues bit for bit, new outputs included.

use fmi_slave::{Model, StateReader, StateWriter, Value};
use fmu_sensing::model::vr;
use fmu_sensing::AltitudeSensing;

fn outputs(m: &AltitudeSensing) -> Vec<Value> {
    [
        vr::Z_SONAR,
        vr::AZ_IMU,
        vr::Z_EST,
        vr::VZ_EST,
        vr::Z_BARO,
        vr::BARO_BIAS,
        vr::SONAR_USED,
        vr::BARO_USED,
    ]
    .map(|r| m.get(r))
    .to_vec()
}

#[test]
fn a_saved_state_on_the_floor_continues_bit_identically() {
    let mut m = AltitudeSensing::default();
    m.set(vr::DELAY, Value::Int32(2));
    m.set(vr::SEED, Value::Int32(12));
    m.set(vr::BARO_BIAS_TIME, Value::Float64(0.8));
    m.set(vr::Z, Value::Float64(0.9));
    m.set(vr::VZ, Value::Float64(-0.4));
    m.exit_initialization(0.0).expect("valid");
    let z = |j: usize| (0.9 - 0.4 * (j + 1) as f64 * 0.005).max(0.0);
    for j in 0..400 {
        m.set(vr::Z, Value::Float64(z(j)));
        m.do_step(j as f64 * 0.005, 0.005).expect("step");
    }
    assert_eq!(m.get(vr::BARO_USED), Value::Boolean(true));
    assert_eq!(m.get(vr::SONAR_USED), Value::Boolean(false));
    assert!(matches!(m.get(vr::BARO_BIAS), Value::Float64(b) if b != 0.0));
    let mut w = StateWriter::new();
    m.save(&mut w);
    let bytes = w.into_bytes();
    let mut r = StateReader::new(&bytes);
    let mut copy = AltitudeSensing::load(&mut r).expect("loads");
    r.finish().expect("every byte read");
    assert_eq!(outputs(&copy), outputs(&m));
    for j in 400..800 {
        for x in [&mut m, &mut copy] {
            x.set(vr::Z, Value::Float64(z(j)));
            x.do_step(j as f64 * 0.005, 0.005).expect("step");
        }
        assert_eq!(outputs(&copy), outputs(&m), "step {j}");
    }
    // A truncated state is refused.
    assert!(AltitudeSensing::load(&mut StateReader::new(&bytes[..bytes.len() - 1])).is_err());
}
