//! The FMU backend against the native one. Needs the built FMUs: set `AUTOTUNER_FMU_DIR` to the
//! directory holding `2.0/` and `3.0/` with `QuadrotorPlant.fmu`, `LandingReference.fmu`,
//! `AltitudeSensing.fmu`, `AltitudeController.fmu`
//! (`target/fmu` after bundling). Without it these tests fail under CI (`CI=1`, or
//! `REQUIRE_FMU_TESTS=1` as `scripts/run test` sets) and otherwise print `SKIPPED` on the terminal
//! and pass.

mod common;

use autotuner::fmu::{FmuBackend, FmuPaths, FmuSet};
use autotuner::objective::{BackendSpec, Evaluator};
use autotuner::scenario::Scenario;
use autotuner::sim::{simulate_seed, NativeBackend};
use landing::control::Gains;
use landing::ProfileKind;
use std::path::PathBuf;

fn fmu_dirs() -> Option<Vec<(String, PathBuf)>> {
    let Some(dir) = std::env::var_os("AUTOTUNER_FMU_DIR") else {
        common::skip("AUTOTUNER_FMU_DIR is not set");
        return None;
    };
    let dir = PathBuf::from(dir);
    Some(["2.0", "3.0"].iter().map(|v| (v.to_string(), dir.join(v))).collect())
}

const PAPER: [(ProfileKind, f64, f64); 3] = [
    (ProfileKind::MinimumTime, 3.695, 0.645),
    (ProfileKind::MinimumEnergy, 6.467, 0.376),
    (ProfileKind::VelocityPenalized, 4.424, 0.259),
];

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn fmu_runs_equal_native_runs_bit_for_bit() {
    let Some(dirs) = fmu_dirs() else { return };
    for (version, dir) in dirs {
        let set = FmuSet::from_dir(&dir).unwrap_or_else(|e| panic!("FMI {version}: {e}"));
        assert!(set.info().iter().all(|i| i.fmi_version.starts_with(&version[..1])));
        assert_eq!(set.info().len(), 4);
        let mut fmu = FmuBackend::new(&set).expect("instantiate");
        // Several runs on the same instances, realistic and ideal loops interleaved, several
        // noise seeds: reset must restore everything.
        let realistic = PAPER.iter().map(|p| (p, true));
        let ideal = PAPER.iter().map(|p| (p, false));
        for (i, ((kind, kp, kd), real)) in realistic.clone().chain(ideal).chain(realistic).enumerate() {
            let mut s = if real {
                Scenario::paper(*kind)
            } else {
                Scenario::ideal(*kind)
            };
            if *kind == ProfileKind::MinimumTime {
                s.h_end = 0.0; // exercise touchdown too
            }
            let seed = 10 + i as u64;
            let gains = Gains::pd(*kp, *kd);
            let native = simulate_seed(&mut NativeBackend::new(), &s, &gains, seed, true).expect("native");
            let via_fmu = simulate_seed(&mut fmu, &s, &gains, seed, true).expect("fmu");
            let (a, b) = (native.trace.expect("trace"), via_fmu.trace.expect("trace"));
            let label = format!("FMI {version} {kind} ({})", s.sensing.as_str());
            for (name, x, y) in [
                ("t", &a.t, &b.t),
                ("z", &a.z, &b.z),
                ("vz", &a.vz, &b.vz),
                ("z_ref", &a.z_ref, &b.z_ref),
                ("z_meas", &a.z_meas, &b.z_meas),
                ("vz_meas", &a.vz_meas, &b.vz_meas),
                ("z_sonar", &a.z_sonar, &b.z_sonar),
                ("thrust_cmd", &a.thrust_cmd, &b.thrust_cmd),
                ("thrust", &a.thrust, &b.thrust),
                ("energy", &a.energy, &b.energy),
            ] {
                assert_eq!(bits(x), bits(y), "{label}: {name} differs");
            }
            assert_eq!(native.metrics, via_fmu.metrics, "{label}");
            if real {
                assert!(a.z_meas != a.z, "{label}: the controller must see the estimate");
            }
            eprintln!("{label}: bit-identical, ISE {}", via_fmu.metrics.ise);
        }
        assert_eq!(set.instantiations(), 1);
    }
}

#[test]
fn fmu_evaluator_instantiates_once_per_thread() {
    let Some(dirs) = fmu_dirs() else { return };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
    for (version, dir) in dirs {
        let set = FmuSet::from_dir(&dir).expect("load");
        let s = Scenario::paper(ProfileKind::MinimumEnergy);
        let fmu = Evaluator::new(s.clone(), BackendSpec::Fmu(set.clone())).expect("evaluator");
        let native = Evaluator::native(s).expect("evaluator");
        let gains: Vec<Gains> = (0..16).map(|i| Gains::pd(2.0 + 0.5 * f64::from(i), 0.3)).collect();
        let costs: Vec<f64> = pool.install(|| {
            use rayon::prelude::*;
            gains.par_iter().map(|g| fmu.cost(g)).collect()
        });
        for (g, c) in gains.iter().zip(&costs) {
            let n = native.cost(g);
            assert!((c - n).abs() <= 1e-12 * n, "FMI {version}: {g:?}: fmu {c} native {n}");
        }
        assert!(
            set.instantiations() <= 3,
            "FMI {version}: {} instance pairs",
            set.instantiations()
        );
    }
}

#[test]
fn wrong_fmu_in_a_slot_names_the_variable() {
    let Some(dirs) = fmu_dirs() else { return };
    let (_, dir) = &dirs[0];
    // The reference archive where the plant should be: its variables do not match.
    let right = FmuPaths::in_dir(dir);
    let e = FmuSet::load(&FmuPaths {
        plant: dir.join("LandingReference.fmu"),
        ..right.clone()
    })
    .expect_err("must be refused")
    .to_string();
    // It has a thrust_cmd input (the guidance reads the command), but no z output.
    assert!(e.contains("variable 'z'") && e.contains("missing"), "{e}");
    // The plant where the sensing chain should be.
    let e = FmuSet::load(&FmuPaths {
        sensing: dir.join("QuadrotorPlant.fmu"),
        ..right.clone()
    })
    .expect_err("must be refused")
    .to_string();
    assert!(e.contains("variable 'z'") && e.contains("causality"), "{e}");
    // The plant where the controller should be: its thrust_cmd is an input, not an output.
    let e = FmuSet::load(&FmuPaths {
        controller: dir.join("QuadrotorPlant.fmu"),
        ..right
    })
    .expect_err("must be refused")
    .to_string();
    assert!(e.contains("variable 'z_ref'"), "{e}");
}
