//! Misuse of the real QuadrotorPlant, LandingReference, AltitudeSensing and AltitudeController
//! FMUs through our importer side, the
//! `fmi` crate (the fmpy suite in tests/ does the same through fmpy and checks the log messages):
//! every bad call is an error status, and the instance recovers through reset. Needs
//! `AUTOTUNER_FMU_DIR` (target/fmu after bundling); without it the tests fail under CI (`CI=1` or
//! `REQUIRE_FMU_TESTS=1`) and otherwise print `SKIPPED` on the terminal and pass.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi3::import::Fmi3Import;
use fmi::traits::FmiInstance;
use std::path::PathBuf;

mod common;

// Value references, from modelDescription/.
const THRUST_CMD: u32 = 1;
const Z: u32 = 2;
const T_MAX: u32 = 30;
const MASS: u32 = 100;
const ETA: u32 = 109;
const PROFILE: u32 = 20;
const BETA: u32 = 24;
const V_TOUCHDOWN: u32 = 26;
const DURATION: u32 = 30;
const S_Z: u32 = 1;
const S_Z_EST: u32 = 6;
const S_SAMPLE_TIME: u32 = 20;
const S_SONAR_NOISE: u32 = 21;
const S_DELAY: u32 = 24;
const S_KF_R: u32 = 26;
const S_SEED: u32 = 28;
const C_Z: u32 = 4;
const C_THRUST_CMD: u32 = 6;
const C_KP: u32 = 20;
const C_FEEDFORWARD: u32 = 24;
const C_THRUST_MAX: u32 = 26;

/// The calls the cases need, for both FMI versions.
trait Host {
    fn set(&mut self, vr: u32, x: f64) -> bool;
    fn get(&mut self, vr: u32) -> Option<f64>;
    fn set_enum(&mut self, vr: u32, x: i32) -> bool;
    fn set_int(&mut self, vr: u32, x: i32) -> bool;
    fn init(&mut self) -> bool;
    fn step(&mut self, t: f64, h: f64) -> bool;
    fn reset(&mut self) -> bool;
}

impl Host for fmi::fmi2::instance::InstanceCS {
    fn set(&mut self, vr: u32, x: f64) -> bool {
        use fmi::fmi2::instance::Common as _;
        self.set_real(&[vr], &[x]).is_ok()
    }
    fn get(&mut self, vr: u32) -> Option<f64> {
        use fmi::fmi2::instance::Common as _;
        let mut v = [0.0];
        self.get_real(&[vr], &mut v).ok().map(|_| v[0])
    }
    fn set_enum(&mut self, vr: u32, x: i32) -> bool {
        use fmi::fmi2::instance::Common as _;
        self.set_integer(&[vr], &[x]).is_ok()
    }
    fn set_int(&mut self, vr: u32, x: i32) -> bool {
        self.set_enum(vr, x)
    }
    fn init(&mut self) -> bool {
        FmiInstance::enter_initialization_mode(self, None, 0.0, None).is_ok()
            && FmiInstance::exit_initialization_mode(self).is_ok()
    }
    fn step(&mut self, t: f64, h: f64) -> bool {
        use fmi::fmi2::instance::CoSimulation as _;
        self.do_step(t, h, true).is_ok()
    }
    fn reset(&mut self) -> bool {
        FmiInstance::reset(self).is_ok()
    }
}

impl Host for fmi::fmi3::instance::InstanceCS {
    fn set(&mut self, vr: u32, x: f64) -> bool {
        use fmi::fmi3::GetSet as _;
        self.set_float64(&[vr], &[x]).is_ok()
    }
    fn get(&mut self, vr: u32) -> Option<f64> {
        use fmi::fmi3::GetSet as _;
        let mut v = [0.0];
        self.get_float64(&[vr], &mut v).ok().map(|_| v[0])
    }
    fn set_enum(&mut self, vr: u32, x: i32) -> bool {
        use fmi::fmi3::GetSet as _;
        self.set_int64(&[vr], &[i64::from(x)]).is_ok()
    }
    fn set_int(&mut self, vr: u32, x: i32) -> bool {
        use fmi::fmi3::GetSet as _;
        self.set_int32(&[vr], &[x]).is_ok()
    }
    fn init(&mut self) -> bool {
        FmiInstance::enter_initialization_mode(self, None, 0.0, None).is_ok()
            && FmiInstance::exit_initialization_mode(self).is_ok()
    }
    fn step(&mut self, t: f64, h: f64) -> bool {
        use fmi::fmi3::CoSimulation as _;
        let (mut a, mut b, mut c, mut last) = (false, false, false, t);
        self.do_step(t, h, true, &mut a, &mut b, &mut c, &mut last).is_ok()
    }
    fn reset(&mut self) -> bool {
        FmiInstance::reset(self).is_ok()
    }
}

fn dir() -> Option<PathBuf> {
    match std::env::var_os("AUTOTUNER_FMU_DIR") {
        Some(d) => Some(PathBuf::from(d)),
        None => {
            common::skip("AUTOTUNER_FMU_DIR is not set");
            None
        }
    }
}

/// The plant cases; after each error the instance is reset and must run normally again.
fn plant_misuse(p: &mut dyn Host) {
    let ok_run = |p: &mut dyn Host| {
        assert!(p.reset(), "reset after an error");
        assert!(p.init(), "initialisation after reset");
        assert!(p.step(0.0, 0.005), "a normal step after reset");
        assert!(p.get(Z).is_some_and(|z| z < 2.0 + 1e-12));
    };
    assert!(!p.step(0.0, 0.005), "doStep before initialisation");
    ok_run(p);
    assert!(!p.set(T_MAX, 2.0), "setting a calculated parameter");
    ok_run(p);
    assert!(!p.set(ETA, 2.0), "eta = 2 is outside [0.001, 1]");
    ok_run(p);
    assert!(!p.set(MASS, 0.1), "setting a fixed parameter after initialisation");
    ok_run(p);
    for h in [0.0, -0.005, f64::NAN, f64::INFINITY] {
        assert!(!p.step(0.005, h), "doStep with h = {h}");
        ok_run(p);
    }
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(!p.set(THRUST_CMD, x), "thrust_cmd = {x}");
        ok_run(p);
    }
    assert!(p.get(4242).is_none(), "unknown value reference");
    ok_run(p);
    assert!(
        !p.step(1.0, 0.005),
        "doStep at a communication point that is not the last one's end"
    );
}

/// The reference cases.
fn reference_misuse(r: &mut dyn Host) {
    assert!(r.set_enum(PROFILE, 2));
    assert!(r.set(BETA, 1e-14));
    assert!(
        !r.init(),
        "minimum_energy with beta below its edge is refused at initialisation"
    );
    assert!(r.reset());
    assert!(!r.set_enum(PROFILE, 6), "profile 6 is outside 1..=5");
    assert!(r.reset());
    assert!(r.set_enum(PROFILE, 5));
    assert!(r.set(V_TOUCHDOWN, 50.0));
    assert!(
        !r.init(),
        "energy_optimal touching down faster than a free fall is refused at initialisation"
    );
    assert!(r.reset());
    assert!(r.set_enum(PROFILE, 1));
    assert!(r.set(V_TOUCHDOWN, 0.5));
    assert!(!r.init(), "v_touchdown on minimum_time is refused at initialisation");
    assert!(r.reset());
    assert!(r.set_enum(PROFILE, 2));
    assert!(r.init());
    let duration = r.get(DURATION).expect("duration");
    assert!((duration - 1.964078).abs() < 1e-6, "{duration}");
}

/// The sensing cases.
fn sensing_misuse(s: &mut dyn Host) {
    let ok_run = |s: &mut dyn Host| {
        assert!(s.reset(), "reset after an error");
        assert!(s.init(), "initialisation after reset");
        assert!(s.step(0.0, 0.005), "a normal step after reset");
        assert!(s.get(S_Z_EST).is_some_and(|z| (z - 2.0).abs() < 0.1));
    };
    ok_run(s);
    assert!(!s.step(0.005, 0.01), "a step of 10 ms with sample_time 5 ms");
    ok_run(s);
    assert!(s.reset());
    assert!(!s.set(S_SONAR_NOISE, -0.01), "negative sonar noise");
    ok_run(s);
    assert!(s.reset());
    assert!(!s.set(S_KF_R, 0.0), "R = 0");
    ok_run(s);
    assert!(s.reset());
    for d in [0, 1001] {
        assert!(!s.set_int(S_DELAY, d), "delay {d}");
        ok_run(s);
        assert!(s.reset());
    }
    assert!(!s.set_int(S_SEED, -1), "negative seed");
    ok_run(s);
    assert!(!s.set(S_Z, f64::NAN), "NaN altitude input");
    ok_run(s);
    assert!(!s.set(S_SAMPLE_TIME, 0.01), "a fixed parameter after initialisation");
    ok_run(s);
}

/// The controller cases.
fn controller_misuse(c: &mut dyn Host) {
    let hover = 0.068 * 9.81;
    let ok_run = |c: &mut dyn Host| {
        assert!(c.reset(), "reset after an error");
        assert!(c.init(), "initialisation after reset");
        assert!(c.get(C_THRUST_CMD).is_some_and(|u| (u - hover).abs() < 1e-12));
        assert!(c.step(0.0, 0.005), "a normal step after reset");
        assert!(c.get(C_THRUST_CMD).is_some_and(|u| (u - hover).abs() < 1e-9));
    };
    ok_run(c);
    assert!(!c.step(0.005, 0.01), "a step of 10 ms with sample_time 5 ms");
    ok_run(c);
    assert!(c.reset());
    assert!(!c.set(C_KP, -1.0), "negative Kp");
    ok_run(c);
    assert!(c.reset());
    for ff in [0, 3] {
        assert!(!c.set_enum(C_FEEDFORWARD, ff), "feedforward {ff}");
        ok_run(c);
        assert!(c.reset());
    }
    assert!(c.set(C_THRUST_MAX, 0.5));
    assert!(!c.init(), "thrust_max below m g is refused at initialisation");
    ok_run(c);
    assert!(!c.set(C_Z, f64::INFINITY), "infinite altitude input");
    ok_run(c);
    assert!(!c.set(C_KP, 2.0), "a fixed parameter after initialisation");
    ok_run(c);
}

#[test]
fn fmi2_misuse_is_an_error_and_recoverable() {
    let Some(d) = dir() else { return };
    let plant: Fmi2Import = fmi::import::from_path(d.join("2.0/QuadrotorPlant.fmu")).expect("import");
    let mut p = plant.instantiate_cs("plant", false, false).expect("instantiate");
    plant_misuse(&mut p);
    let reference: Fmi2Import = fmi::import::from_path(d.join("2.0/LandingReference.fmu")).expect("import");
    let mut r = reference
        .instantiate_cs("reference", false, false)
        .expect("instantiate");
    reference_misuse(&mut r);
    let sensing: Fmi2Import = fmi::import::from_path(d.join("2.0/AltitudeSensing.fmu")).expect("import");
    let mut s = sensing.instantiate_cs("sensing", false, false).expect("instantiate");
    sensing_misuse(&mut s);
    let controller: Fmi2Import = fmi::import::from_path(d.join("2.0/AltitudeController.fmu")).expect("import");
    let mut c = controller
        .instantiate_cs("controller", false, false)
        .expect("instantiate");
    controller_misuse(&mut c);
}

#[test]
fn fmi3_misuse_is_an_error_and_recoverable() {
    use fmi::fmi3::Fmi3Model as _;
    let Some(d) = dir() else { return };
    let plant: Fmi3Import = fmi::import::from_path(d.join("3.0/QuadrotorPlant.fmu")).expect("import");
    let mut p = plant
        .instantiate_cs("plant", false, false, false, false, &[])
        .expect("instantiate");
    plant_misuse(&mut p);
    let reference: Fmi3Import = fmi::import::from_path(d.join("3.0/LandingReference.fmu")).expect("import");
    let mut r = reference
        .instantiate_cs("reference", false, false, false, false, &[])
        .expect("instantiate");
    reference_misuse(&mut r);
    let sensing: Fmi3Import = fmi::import::from_path(d.join("3.0/AltitudeSensing.fmu")).expect("import");
    let mut s = sensing
        .instantiate_cs("sensing", false, false, false, false, &[])
        .expect("instantiate");
    sensing_misuse(&mut s);
    let controller: Fmi3Import = fmi::import::from_path(d.join("3.0/AltitudeController.fmu")).expect("import");
    let mut c = controller
        .instantiate_cs("controller", false, false, false, false, &[])
        .expect("instantiate");
    controller_misuse(&mut c);
}
