//! The plant in worker processes (`FmuSet::load_isolated`, `autotuner plant-worker`) against
//! the same plant in this process: the same numbers bit for bit (the wire carries f64 bits),
//! the same tuned gains on one thread and on two, and the failures of a worker (a worker
//! program that cannot start, a call that exceeds the timeout) as errors that name them, with
//! the next run on a new worker. Crashing and hanging foreign plants are in
//! `tests/test_isolation.py` (pythonfmu). Needs the built FMUs (`AUTOTUNER_FMU_DIR`, as
//! `fmu_backend.rs`).

mod common;

use autotuner::error::Error;
use autotuner::fmu::isolated::Isolation;
use autotuner::fmu::{FmuBackend, FmuPaths, FmuSet, Part};
use autotuner::objective::{BackendSpec, Evaluator};
use autotuner::scenario::Scenario;
use autotuner::sim::simulate_seed;
use autotuner::tune::{tune, TuneOptions};
use landing::control::Gains;
use landing::ProfileKind;
use std::path::PathBuf;
use std::time::Duration;

/// The bundle folder of one FMI version.
fn bundle(version: &str) -> Option<PathBuf> {
    let Some(dir) = std::env::var_os("AUTOTUNER_FMU_DIR") else {
        common::skip("AUTOTUNER_FMU_DIR is not set");
        return None;
    };
    Some(PathBuf::from(dir).join(version))
}

/// Workers from the autotuner binary this test was built with.
fn isolation(timeout_s: f64) -> Isolation {
    Isolation::new(env!("CARGO_BIN_EXE_autotuner"), timeout_s).expect("isolation")
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn isolated_runs_equal_in_process_runs_bit_for_bit() {
    for version in ["2.0", "3.0"] {
        let Some(dir) = bundle(version) else { return };
        let paths = FmuPaths::in_dir(&dir);
        let here = FmuSet::load(&paths).expect("in-process set");
        let there = FmuSet::load_isolated(&paths, Some(isolation(10.0))).expect("isolated set");
        assert!(here.isolation().is_none() && there.isolation().is_some());
        let mut a = FmuBackend::new(&here).expect("in-process backend");
        let mut b = FmuBackend::new(&there).expect("isolated backend");
        // A landing to the ground (touchdown, motor cut), a heavier plant with a motor lag,
        // the ideal loop: several runs on the same worker, so its reset is exercised too.
        let mut landing = Scenario::paper(ProfileKind::MinimumEnergy);
        landing.h_end = 0.0;
        let mut heavy = Scenario::paper(ProfileKind::MinimumTime);
        let mut plant = heavy.vehicle;
        plant.mass *= 1.2;
        plant.tau_motor = 0.03;
        heavy.plant = Some(plant);
        let ideal = Scenario::ideal(ProfileKind::VelocityPenalized);
        for (i, s) in [landing, heavy, ideal].iter().enumerate() {
            let gains = Gains::pd(2.0 + i as f64, 0.5);
            let x = simulate_seed(&mut a, s, &gains, 7 + i as u64, true).expect("in-process run");
            let y = simulate_seed(&mut b, s, &gains, 7 + i as u64, true).expect("isolated run");
            let (p, q) = (x.trace.expect("trace"), y.trace.expect("trace"));
            let label = format!("FMI {version}, run {i}");
            for (name, u, v) in [
                ("t", &p.t, &q.t),
                ("z", &p.z, &q.z),
                ("vz", &p.vz, &q.vz),
                ("z_meas", &p.z_meas, &q.z_meas),
                ("thrust_cmd", &p.thrust_cmd, &q.thrust_cmd),
                ("thrust", &p.thrust, &q.thrust),
                ("energy", &p.energy, &q.energy),
            ] {
                assert_eq!(bits(u), bits(v), "{label}: {name} differs");
            }
            assert_eq!(x.metrics, y.metrics, "{label}");
        }
        assert_eq!(there.worker_failures(), 0);
    }
}

#[test]
fn isolated_tune_gives_the_in_process_gains_on_any_thread_count() {
    let Some(dir) = bundle("2.0") else { return };
    let paths = FmuPaths::in_dir(&dir);
    let mut s = Scenario::paper(ProfileKind::MinimumEnergy);
    s.noise_seeds = 2;
    let opts = TuneOptions {
        starts: 2,
        max_iters: 30,
        ..TuneOptions::default()
    };
    let here = Evaluator::new(s.clone(), BackendSpec::Fmu(FmuSet::load(&paths).expect("set"))).expect("evaluator");
    let reference = tune(&here, &opts).expect("in-process tune");
    for threads in [1, 2] {
        let set = FmuSet::load_isolated(&paths, Some(isolation(10.0))).expect("isolated set");
        let ev = Evaluator::new(s.clone(), BackendSpec::Fmu(set.clone())).expect("evaluator");
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let r = pool.install(|| tune(&ev, &opts)).expect("isolated tune");
        assert_eq!(r.gains, reference.gains, "{threads} thread(s)");
        assert_eq!(
            r.evaluation.cost.to_bits(),
            reference.evaluation.cost.to_bits(),
            "{threads} thread(s)"
        );
        assert_eq!(r.evaluations, reference.evaluations, "{threads} thread(s)");
        assert_eq!(set.worker_failures(), 0);
        // One worker per thread that evaluated (and the probe at load), not one per run.
        assert!(
            set.instantiations() <= threads as u64,
            "{} instance sets",
            set.instantiations()
        );
    }
}

#[test]
fn a_call_past_the_timeout_fails_its_run_and_the_next_run_gets_a_new_worker() {
    let Some(dir) = bundle("2.0") else { return };
    let paths = FmuPaths::in_dir(&dir);
    // The worker starts (its start has its own allowance), then no call answers within 1 us.
    let set = FmuSet::load_isolated(&paths, Some(isolation(1e-6))).expect("isolated set");
    let ev = Evaluator::new(
        Scenario::paper(ProfileKind::MinimumEnergy),
        BackendSpec::Fmu(set.clone()),
    )
    .expect("ev");
    let gains = Gains::pd(6.467, 0.376);
    for run in 1..=2u64 {
        let e = ev
            .run(&gains, false)
            .expect_err("a run past the timeout fails")
            .to_string();
        for part in [
            "QuadrotorPlant",
            "plant worker (pid",
            "did not answer within 0.000001 s (--fmu-timeout) and was killed",
            "run: profile minimum_energy from 2 m to 0.5 m",
            "noise seed 1",
            "gains Kp = 6.467, Kd = 0.376",
        ] {
            assert!(e.contains(part), "run {run}: '{part}' missing from: {e}");
        }
        assert_eq!(set.worker_failures(), run);
        assert_eq!(
            set.instantiations(),
            run,
            "each run after a failure starts a new worker"
        );
    }
}

#[test]
fn a_worker_program_that_cannot_start_is_refused_at_load_naming_it() {
    let Some(dir) = bundle("2.0") else { return };
    let paths = FmuPaths::in_dir(&dir);
    let load = |worker: &str| {
        let iso = Isolation::new(worker, 5.0).expect("isolation");
        let e = FmuSet::load_isolated(&paths, Some(iso)).expect_err("refused");
        assert_eq!(e.part, Part::Plant);
        e.to_string()
    };
    let e = load("/nonexistent/autotuner");
    assert!(
        e.contains("cannot start the plant worker /nonexistent/autotuner"),
        "{e}"
    );
    // A program that is not a plant worker: it exits without connecting.
    let e = load("/bin/true");
    assert!(
        e.contains("the plant worker /bin/true did not start: it exited before it connected (exit status 0)"),
        "{e}"
    );
    // A plant that the worker cannot instantiate (its archive lacks the binary) is refused
    // with the message an in-process load gives (up to the temporary folder it names).
    let tmp = tempfile::tempdir().expect("tempdir");
    let mut broken = paths.clone();
    broken.plant = tmp.path().join("NoBinary.fmu");
    without_binaries(&paths.plant, &broken.plant);
    let here = FmuSet::load(&broken).expect_err("in-process").to_string();
    let there = FmuSet::load_isolated(&broken, Some(isolation(5.0)))
        .expect_err("isolated")
        .to_string();
    let head = |m: &str| m.split("instantiate:").next().unwrap_or_default().to_string();
    assert!(
        here.contains("instantiate:") && there.contains("instantiate:"),
        "{here}\n{there}"
    );
    assert_eq!(head(&here), head(&there));
    assert!(there.contains("QuadrotorPlant.so"), "{there}");
}

/// A copy of the archive `from` without its `binaries/` folder.
fn without_binaries(from: &std::path::Path, to: &std::path::Path) {
    let mut zip = zip::ZipArchive::new(std::fs::File::open(from).expect("open")).expect("archive");
    let mut out = zip::ZipWriter::new(std::fs::File::create(to).expect("create"));
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).expect("entry");
        if !entry.name().starts_with("binaries/") {
            out.raw_copy_file(entry).expect("copy");
        }
    }
    out.finish().expect("finish");
}

#[test]
fn timeouts_outside_their_range_are_refused_naming_the_argument() {
    for t in [0.0, -1.0, f64::NAN, f64::INFINITY, 86_400.5] {
        match Isolation::new("autotuner", t) {
            Err(Error::Invalid { name, allowed, .. }) => {
                assert_eq!(name, "fmu_timeout");
                assert!(allowed.contains("(0, 86400] s"), "{allowed}");
            }
            other => panic!("timeout {t}: {other:?}"),
        }
    }
    let iso = Isolation::new("autotuner", 0.25).expect("in range");
    assert_eq!(iso.timeout, Duration::from_millis(250));
}
