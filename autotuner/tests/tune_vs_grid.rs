//! The optimiser against an exhaustive grid, and its determinism (native backend).

use autotuner::method_study::{Case, Reference};
use autotuner::objective::Evaluator;
use autotuner::scenario::Scenario;
use autotuner::tune::{grid_search, paper_gains, tune, Method, TuneOptions, DEFAULT_PROFILES};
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

/// The relative stop minimises ln(cost), which orders the points as the cost does: Nelder-Mead
/// takes the very same steps and only stops sooner. The stopped run is the first iterations of
/// the unstopped one, bit for bit.
#[test]
fn the_relative_stop_takes_the_same_steps_and_stops_sooner() {
    let ev = Evaluator::native(Scenario::paper(ProfileKind::MinimumEnergy)).expect("scenario");
    let stopped = TuneOptions {
        starts: 2,
        rel_tolerance: 1e-4,
        ..TuneOptions::default()
    };
    let a = tune(&ev, &stopped).expect("tune");
    for run in &a.runs {
        assert!(run.iterations < stopped.max_iters, "{run:?} did not stop early");
    }
    // Unstopped, as many iterations as the longer stopped run: each start then goes at least
    // as far; cut at each run's own count, the same point.
    for (i, run) in a.runs.iter().enumerate() {
        let b = tune(
            &ev,
            &TuneOptions {
                rel_tolerance: 0.0,
                max_iters: run.iterations,
                ..stopped
            },
        )
        .expect("tune");
        assert_eq!(b.runs[i].start, run.start);
        assert_eq!(b.runs[i].best, run.best, "start {i}");
        // exp(ln c) is c within a few ulps.
        assert!(
            (b.runs[i].cost - run.cost).abs() <= 4.0 * f64::EPSILON * run.cost,
            "start {i}"
        );
    }
}

#[test]
fn grid_local_is_the_same_on_any_thread_count() {
    let ev = Evaluator::native(Scenario::paper(ProfileKind::VelocityPenalized)).expect("scenario");
    let opts = TuneOptions {
        method: Method::GridLocal,
        design_points: 5,
        starts: 2,
        ..TuneOptions::default()
    };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
    let a = one.install(|| tune(&ev, &opts)).expect("tune");
    let b = two.install(|| tune(&ev, &opts)).expect("tune");
    assert_eq!(a.runs, b.runs);
    assert_eq!(a.gains, b.gains);
    assert_eq!(a.evaluations, b.evaluations);
    // The grid (25 evaluations of 4 noise seeds) and two local searches from separate points.
    assert_eq!(a.runs.len(), 2);
    assert_ne!(a.runs[0].start, a.runs[1].start);
    assert!(a.evaluations > 25 * 4);
}

/// How far above a fine grid's best the default search may end: 0.7 %. The measured worst is
/// 0.65 % (energy_optimal in the hover, where the 101 x 101 grid lands in a narrow pocket that
/// none of the studied methods finds: docs/performance.md, "Which optimiser"); in the seven
/// other cases it ends below the grid's best.
const GAP_LIMIT: f64 = 0.007;

/// The checked-in fine grids (`autotuner/tests/reference/`, made by the command each records)
/// against the default search, on the nominal scenario of `tune` (the paper's hover at 0.5 m)
/// and of the main job (a landing to the ground): the default is compared with an exhaustive
/// grid it did not make.
#[test]
fn the_default_search_reaches_the_fine_grids_best() {
    let opts = TuneOptions::default();
    for (file, h_end) in [("optimum_hover.json", 0.5), ("optimum_landing.json", 0.0)] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/reference")
            .join(file);
        let text = std::fs::read_to_string(&path).expect("reference");
        let reference: Reference = serde_json::from_str(&text).expect("reference JSON");
        assert!(reference.grid >= 101, "{file}: a {} grid", reference.grid);
        for kind in DEFAULT_PROFILES {
            let case = Case {
                profile: kind,
                robust: false,
                evaluator: Evaluator::native(Scenario {
                    h_end,
                    ..Scenario::paper(kind)
                })
                .expect("scenario"),
            };
            let grid = reference.case(&case, &opts).expect("the reference's case");
            let found = tune(&case.evaluator, &opts).expect("tune");
            let gap = found.evaluation.cost / grid.best_cost - 1.0;
            eprintln!(
                "{file} {kind}: {:.6e} ({} runs) vs the grid's {:.6e}: {:+.3} %",
                found.evaluation.cost,
                found.evaluations,
                grid.best_cost,
                100.0 * gap
            );
            assert!(
                gap <= GAP_LIMIT,
                "{file} {kind}: {:+.3} % above the grid's best",
                100.0 * gap
            );
        }
    }
}
