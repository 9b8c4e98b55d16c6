//! Robust tuning against nominal tuning, on held-out scenarios (native loop): the robust gains
//! must have the better worst case; the same seed gives the same gains on any thread count.

use autotuner::objective::{Aggregate, BackendSpec, Evaluator, WorstCase};
use autotuner::robust::score;
use autotuner::scenario::Scenario;
use autotuner::scenario_set::ScenarioSet;
use autotuner::tune::{tune, TuneOptions};
use landing::ProfileKind;

fn opts() -> TuneOptions {
    TuneOptions {
        starts: 4,
        max_iters: 60,
        ..TuneOptions::default()
    }
}

const CVAR: Aggregate = Aggregate {
    worst: WorstCase::Cvar(0.25),
    weight: 1.0,
};

fn robust_evaluator(s: &Scenario, set: &ScenarioSet) -> Evaluator {
    Evaluator::over(s.clone(), set.runs(s).expect("runs"), CVAR, BackendSpec::Native).expect("evaluator")
}

#[test]
fn robust_gains_have_the_better_worst_case_on_held_out_scenarios() {
    let set = ScenarioSet::default_for_tuning();
    for kind in [ProfileKind::MinimumEnergy, ProfileKind::VelocityPenalized] {
        let s = Scenario::paper(kind);
        let nominal_ev = Evaluator::native(s.clone()).expect("nominal");
        let nominal = tune(&nominal_ev, &opts()).expect("nominal tune").gains;
        let robust = tune(&robust_evaluator(&s, &set), &opts()).expect("robust tune").gains;
        let held = robust_evaluator(&s, &set.held_out());
        assert_eq!(held.runs().len(), 32);
        let (n, r) = (
            score(&held, &nominal_ev, &nominal).expect("score"),
            score(&held, &nominal_ev, &robust).expect("score"),
        );
        eprintln!("{kind}: nominal {n:?}\n{kind}: robust {r:?}");
        assert!(
            r.worst < n.worst,
            "{kind}: robust worst {} vs nominal {}",
            r.worst,
            n.worst
        );
        assert!(r.cvar < n.cvar, "{kind}: robust CVaR {} vs nominal {}", r.cvar, n.cvar);
        assert!(r.mean < n.mean, "{kind}: robust mean {} vs nominal {}", r.mean, n.mean);
        // What robustness costs: the nominal gains are the better ones on the nominal scenario.
        assert!(n.nominal_cost <= r.nominal_cost * (1.0 + 1e-9), "{kind}");
    }
}

#[test]
fn robust_tuning_is_the_same_on_one_or_two_threads() {
    let s = Scenario::paper(ProfileKind::MinimumEnergy);
    let set = ScenarioSet {
        samples: 8,
        ..ScenarioSet::default_for_tuning()
    };
    let ev = robust_evaluator(&s, &set);
    let o = TuneOptions {
        starts: 2,
        max_iters: 30,
        ..TuneOptions::default()
    };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
    let a = one.install(|| tune(&ev, &o)).expect("tune");
    let b = two.install(|| tune(&ev, &o)).expect("tune");
    assert_eq!(a.gains, b.gains);
    assert_eq!(a.evaluation.cost.to_bits(), b.evaluation.cost.to_bits());
}

#[test]
fn runs_that_fly_another_reference_are_refused() {
    let s = Scenario::paper(ProfileKind::MinimumEnergy);
    let mut runs = ScenarioSet::default_for_tuning().runs(&s).expect("runs");
    runs[3].scenario.h_start = 3.0;
    let e = Evaluator::over(s, runs, CVAR, BackendSpec::Native)
        .unwrap_err()
        .to_string();
    assert!(e.contains("reference"), "{e}");
}
