//! The optimiser against an exhaustive grid, and its determinism (native backend).

use autotuner::objective::Evaluator;
use autotuner::scenario::Scenario;
use autotuner::tune::{grid_search, paper_gains, tune, Method, TuneOptions};
use landing::control::Gains;
use landing::ProfileKind;

#[test]
fn optimiser_beats_the_grid_on_every_profile() {
    let opts = TuneOptions::default();
    for kind in ProfileKind::CORRECTED {
        let ev = Evaluator::native(Scenario::paper(kind)).expect("scenario");
        let grid = grid_search(&ev, &opts, 15).expect("grid");
        assert_eq!(grid.points.len(), 225);
        let best = tune(&ev, &opts).expect("tune");
        let paper = ev.evaluate(&paper_gains(kind).expect("table 2"));
        eprintln!(
            "{kind}: tuned {:?} cost {:.6e} ({} evaluations, {:.2} s); grid best {:?} cost {:.6e}; paper cost {:.6e}",
            best.gains,
            best.evaluation.cost,
            best.evaluations,
            best.wall_time_s,
            grid.best.gains,
            grid.best.cost,
            paper.cost
        );
        assert!(
            best.evaluation.cost <= grid.best.cost,
            "{kind}: optimiser {} > grid {}",
            best.evaluation.cost,
            grid.best.cost
        );
        assert!(best.evaluation.cost <= paper.cost, "{kind}: worse than Table 2's gains");
        let b = &opts.bounds;
        assert!(best.gains.kp >= b.kp.lo && best.gains.kp <= b.kp.hi);
        assert!(best.gains.kd >= b.kd.lo && best.gains.kd <= b.kd.hi);
        assert_eq!(best.gains.ki, 0.01);
    }
}

#[test]
fn same_seed_same_gains_whatever_the_threads_another_seed_another_search() {
    let ev = Evaluator::native(Scenario::paper(ProfileKind::VelocityPenalized)).expect("scenario");
    for method in [Method::NelderMead, Method::ParticleSwarm] {
        let opts = TuneOptions {
            method,
            starts: 4,
            max_iters: 40,
            particles: 12,
            seed: 42,
            ..TuneOptions::default()
        };
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
        let a = one.install(|| tune(&ev, &opts)).expect("tune");
        let b = two.install(|| tune(&ev, &opts)).expect("tune");
        let c = two.install(|| tune(&ev, &opts)).expect("tune");
        assert_eq!(a.gains, b.gains, "{method:?}: 1 vs 2 threads");
        assert_eq!(b.gains, c.gains, "{method:?}: repeat");
        assert_eq!(a.evaluation.cost.to_bits(), b.evaluation.cost.to_bits());
        // The same seed is the same search: every run's start, end, cost and iterations.
        assert_eq!(a.runs, b.runs, "{method:?}: the runs, 1 vs 2 threads");
        assert_eq!(a.evaluations, b.evaluations, "{method:?}: evaluations");
        // Another seed is another search: every start differs (Nelder-Mead: the Latin
        // hypercube's points; the swarm: its best, where the polish run starts).
        let other = two
            .install(|| tune(&ev, &TuneOptions { seed: 43, ..opts }))
            .expect("tune");
        assert_eq!(other.options.seed, 43);
        assert_eq!(other.runs.len(), a.runs.len());
        for (x, y) in a.runs.iter().zip(&other.runs) {
            assert!(
                x.start.kp != y.start.kp && x.start.kd != y.start.kd,
                "{method:?}: seeds 42 and 43 start at {:?} and {:?}",
                x.start,
                y.start
            );
        }
        eprintln!(
            "{method:?}: seed 42 {:?} cost {:.6e} ({} evaluations); seed 43 {:?} cost {:.6e} ({} evaluations)",
            a.gains, a.evaluation.cost, a.evaluations, other.gains, other.evaluation.cost, other.evaluations
        );
    }
}

/// A plant 30 % heavier than the nominal vehicle the controller and the reference are planned
/// for (a payload): the feedforward falls short by 0.3 m g, so without an integral the loop
/// tracks the descent with a standing error of about 0.3 m g / Kp, which only Ki removes.
fn payload_scenario() -> Scenario {
    let s = Scenario::paper(ProfileKind::MinimumEnergy);
    Scenario {
        plant: Some(landing::Vehicle {
            mass: 1.3 * s.vehicle.mass,
            ..s.vehicle
        }),
        ..s
    }
}

#[test]
fn ki_can_be_tuned() {
    let ev = Evaluator::native(payload_scenario()).expect("scenario");
    let fixed_opts = TuneOptions {
        starts: 3,
        max_iters: 60,
        ..TuneOptions::default()
    };
    let fixed = tune(&ev, &fixed_opts).expect("tune");
    let r = tune(
        &ev,
        &TuneOptions {
            tune_ki: true,
            ..fixed_opts
        },
    )
    .expect("tune");
    // The tuned gains with the fixed Ki: what the tuned Ki itself is worth.
    let pd_only = ev.evaluate(&Gains {
        ki: fixed_opts.ki,
        ..r.gains
    });
    eprintln!(
        "with Ki: {:?} {:.6e}; fixed Ki: {:?} {:.6e}; tuned Kp, Kd with Ki = {}: {:.6e}",
        r.gains, r.evaluation.cost, fixed.gains, fixed.evaluation.cost, fixed_opts.ki, pd_only.cost
    );
    assert_eq!(fixed.gains.ki, fixed_opts.ki);
    assert!(
        r.gains.ki > 10.0 * fixed_opts.ki,
        "Ki was not tuned: {} (fixed {})",
        r.gains.ki,
        fixed_opts.ki
    );
    assert!(
        r.evaluation.cost < 0.9 * fixed.evaluation.cost,
        "tuning Ki gained nothing: {:.6e} vs {:.6e} with Ki fixed",
        r.evaluation.cost,
        fixed.evaluation.cost
    );
    assert!(
        r.evaluation.cost < 0.9 * pd_only.cost,
        "the tuned Ki is not what helps: {:.6e}, {:.6e} with Ki = {}",
        r.evaluation.cost,
        pd_only.cost,
        fixed_opts.ki
    );
}
