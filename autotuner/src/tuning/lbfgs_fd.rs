//! L-BFGS on central differences: a candidate of [`crate::method_study`], not one of `tune`'s
//! methods (the study shows why: docs/performance.md, "Which optimiser").
//!
//! The search runs in box coordinates s (each clamped to [0, 1] before the gains are taken, so
//! the cost is flat outside the box), from the `starts` points of the same seeded Latin
//! hypercube as the multi-start Nelder-Mead, in parallel. The gradient is the central difference
//! with a step `step` in s on each axis (2 d evaluations); the line search is argmin's
//! More-Thuente. A start whose line search fails (a rough cost can make a difference quotient
//! point uphill) keeps the best point it had reached, or its start point if none.

use crate::error::{Error, Result};
use crate::objective::Evaluator;
use crate::tune::{latin_hypercube, TuneOptions};
use argmin::core::{CostFunction, Executor, Gradient};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use landing::control::Gains;
use nalgebra::DVector;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rayon::prelude::*;
use std::sync::Mutex;

/// The cost over box coordinates, with its central-difference gradient; it remembers the best
/// point it has evaluated.
struct Problem<'a> {
    ev: &'a Evaluator,
    opts: &'a TuneOptions,
    step: f64,
    best: &'a Mutex<Option<(f64, Vec<f64>)>>,
}

impl Problem<'_> {
    fn at(&self, p: &DVector<f64>) -> f64 {
        let s: Vec<f64> = p.iter().map(|x| x.clamp(0.0, 1.0)).collect();
        let c = self.ev.cost(&self.opts.gains_at(&s));
        let mut best = self.best.lock().unwrap_or_else(|e| e.into_inner());
        if best.as_ref().is_none_or(|(b, _)| c < *b) {
            *best = Some((c, s));
        }
        c
    }
}

impl CostFunction for Problem<'_> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.at(p))
    }
}

impl Gradient for Problem<'_> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, p: &Self::Param) -> std::result::Result<DVector<f64>, argmin::core::Error> {
        let mut g = DVector::zeros(p.len());
        for i in 0..p.len() {
            let (mut up, mut down) = (p.clone(), p.clone());
            up[i] += self.step;
            down[i] -= self.step;
            g[i] = (self.at(&up) - self.at(&down)) / (2.0 * self.step);
        }
        Ok(g)
    }
}

/// What the search found: the best gains of every start, and their cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    /// The best gains.
    pub gains: Gains,
    /// Their cost.
    pub cost: f64,
}

/// One L-BFGS run from `s0` (at most `opts.max_iters` iterations): the best point evaluated.
fn run(ev: &Evaluator, opts: &TuneOptions, s0: &[f64], step: f64) -> (f64, Vec<f64>) {
    let best = Mutex::new(None);
    let problem = Problem {
        ev,
        opts,
        step,
        best: &best,
    };
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), 5);
    let x0 = DVector::from_column_slice(s0);
    // A failed line search ends the run; the best point evaluated so far stands.
    let _ended = Executor::new(problem, solver)
        .configure(|st| st.param(x0).max_iters(opts.max_iters))
        .run();
    let best = best.into_inner().unwrap_or_else(|e| e.into_inner());
    best.unwrap_or_else(|| (f64::INFINITY, s0.to_vec()))
}

/// L-BFGS from each of `opts.starts` Latin-hypercube points (seed `opts.seed`), in parallel;
/// the best by (cost, start index).
pub fn search(ev: &Evaluator, opts: &TuneOptions, step: f64) -> Result<Found> {
    opts.validate()?;
    if !(step > 0.0 && step < 0.5) {
        return Err(Error::invalid("step", step, "must be in (0, 0.5)"));
    }
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let starts = latin_hypercube(opts.starts, opts.dims(), &mut rng);
    let ends: Vec<(f64, Vec<f64>)> = starts.par_iter().map(|s0| run(ev, opts, s0, step)).collect();
    let (cost, s) = ends
        .into_iter()
        .enumerate()
        .min_by(|(i, a), (j, b)| a.0.total_cmp(&b.0).then(i.cmp(j)))
        .map(|(_, e)| e)
        .ok_or_else(|| Error::Solver("L-BFGS: no start".into()))?;
    Ok(Found {
        gains: opts.gains_at(&s),
        cost,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;
    use landing::ProfileKind;

    #[test]
    fn it_ends_no_worse_than_where_it_started_and_refuses_a_bad_step() {
        let ev = Evaluator::native(Scenario::ideal(ProfileKind::MinimumEnergy)).expect("scenario");
        let opts = TuneOptions {
            starts: 1,
            max_iters: 5,
            ..TuneOptions::default()
        };
        let s0 = latin_hypercube(1, 2, &mut StdRng::seed_from_u64(opts.seed)).remove(0);
        let at_start = ev.cost(&opts.gains_at(&s0));
        let found = search(&ev, &opts, 0.01).expect("search");
        assert!(found.cost <= at_start, "{} > {at_start}", found.cost);
        assert_eq!(found.cost, ev.cost(&found.gains), "the cost is the gains' own");
        // The start, its gradient (4 evaluations) and at least one line-search point.
        assert!(ev.evaluations() >= 2 + 6, "{}", ev.evaluations());
        for bad in [0.0, -0.1, 0.5, f64::NAN] {
            let e = search(&ev, &opts, bad).unwrap_err().to_string();
            assert!(e.contains("step") && e.contains("(0, 0.5)"), "{e}");
        }
    }
}
