//! `grid_local`: a coarse grid over the box, then Nelder-Mead from its best separate points.
//!
//! 1. **The grid.** Every point of the `design_points`^d grid in box coordinates s (corners and
//!    faces included: the optimum often lies on a face, where ISE keeps falling as a gain
//!    grows), evaluated in parallel and collected in order.
//! 2. **The starts.** The `starts` best grid points, by (cost, index), each at least two grid
//!    steps from those already taken on some axis, so that two searches do not climb the same
//!    hill from neighbouring points.
//! 3. **The local searches**, in parallel: Nelder-Mead in u (the sine map of [`crate::tune`])
//!    from each start, with an initial simplex of one grid step in s towards the box's interior,
//!    stopped as [`crate::tune`]'s Nelder-Mead is (`max_iters`, `rel_tolerance`).
//!
//! Nothing is random, so the seed does not enter; the result does not depend on the number of
//! threads (the grid is collected in order, the best run chosen by (cost, start index)).

use crate::error::{Error, Result};
use crate::objective::Evaluator;
use crate::tune::{
    grid_indices, grid_point, grid_search_ticking, nelder_mead_from, unsquash, StartOutcome, Tick, TuneOptions,
};
use nalgebra::DVector;
use rayon::prelude::*;

/// Points of the coarse grid: `design_points`^d.
pub fn grid_size(opts: &TuneOptions) -> usize {
    opts.design_points.pow(opts.dims() as u32)
}

/// Refuses more local searches than the grid has points, naming the smallest grid that has
/// enough.
pub(crate) fn check_budget(opts: &TuneOptions) -> Result<()> {
    let n = grid_size(opts);
    if opts.starts > n {
        let need = (2..=101)
            .find(|p: &usize| p.pow(opts.dims() as u32) >= opts.starts)
            .unwrap_or(101);
        return Err(Error::invalid(
            "starts",
            opts.starts,
            format!(
                "grid_local starts from grid points: at most {n} with --design-points {} (or --design-points {need} for {} starts)",
                opts.design_points, opts.starts
            ),
        ));
    }
    Ok(())
}

/// The indices of the starts: the best points by (cost, index), each more than one grid step
/// from every start already taken on some axis.
fn pick_starts(costs: &[f64], n: usize, d: usize, starts: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
    let mut taken: Vec<Vec<usize>> = Vec::with_capacity(starts);
    let mut picked = Vec::with_capacity(starts);
    for idx in order {
        if picked.len() == starts {
            break;
        }
        let ix = grid_indices(idx, n, d);
        let apart = taken
            .iter()
            .all(|t| t.iter().zip(&ix).any(|(&a, &b)| a.abs_diff(b) > 1));
        if apart {
            taken.push(ix);
            picked.push(idx);
        }
    }
    picked
}

/// The initial simplex at box point `s0`: s0 and one grid step `h` along each axis, towards the
/// interior, in u.
fn simplex_at(s0: &[f64], h: f64) -> Vec<DVector<f64>> {
    let u = |s: &[f64]| DVector::from_iterator(s.len(), s.iter().map(|&x| unsquash(x)));
    let mut simplex = vec![u(s0)];
    for i in 0..s0.len() {
        let mut s = s0.to_vec();
        s[i] += if s0[i] > 0.5 { -h } else { h };
        simplex.push(u(&s));
    }
    simplex
}

/// The search: the grid, then the local searches; their outcomes in start order.
pub(crate) fn search(ev: &Evaluator, opts: &TuneOptions, tick: Tick) -> Result<Vec<StartOutcome>> {
    let (n, d) = (opts.design_points, opts.dims());
    let grid = grid_search_ticking(ev, opts, n, tick)?;
    let costs: Vec<f64> = grid.points.iter().map(|e| e.cost).collect();
    let h = 1.0 / (n - 1) as f64;
    let starts = pick_starts(&costs, n, d, opts.starts);
    if starts.is_empty() {
        return Err(Error::Solver("grid_local: no start".into()));
    }
    let runs = starts
        .par_iter()
        .map(|&idx| {
            let s0 = grid_point(idx, n, d);
            let run = nelder_mead_from(ev, opts, &s0, simplex_at(&s0, h));
            tick();
            run
        })
        .collect();
    // Fewer separate points than starts: the progress bar still ends full.
    for _ in starts.len()..opts.starts {
        tick();
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tune::Method;

    #[test]
    fn starts_are_the_best_points_two_steps_apart() {
        // A 5 x 5 grid with its best points clustered at (1, 1), then (4, 4).
        let n = 5;
        let mut costs = vec![10.0; n * n];
        costs[n + 1] = 1.0;
        costs[n + 2] = 1.5; // next to (1, 1): skipped
        costs[2 * n + 2] = 1.6; // diagonal neighbour of (1, 1): skipped
        costs[4 * n + 4] = 2.0;
        costs[3 * n] = 3.0; // (3, 0): two steps from (1, 1) on the first axis
        assert_eq!(pick_starts(&costs, n, 2, 3), vec![n + 1, 4 * n + 4, 3 * n]);
        assert_eq!(pick_starts(&costs, n, 2, 1), vec![n + 1]);
        // Ties go to the lower index.
        assert_eq!(pick_starts(&[1.0; 4], 2, 2, 4), vec![0]);
    }

    #[test]
    fn grid_points_run_kp_major_with_the_corners_included() {
        let mut idx = 0;
        for a in 0..3 {
            for b in 0..3 {
                for c in 0..3 {
                    assert_eq!(grid_indices(idx, 3, 3), vec![a, b, c]);
                    assert_eq!(
                        grid_point(idx, 3, 3),
                        vec![a as f64 / 2.0, b as f64 / 2.0, c as f64 / 2.0]
                    );
                    idx += 1;
                }
            }
        }
    }

    #[test]
    fn more_starts_than_grid_points_are_refused_with_the_grid_that_would_do() {
        let opts = TuneOptions {
            method: Method::GridLocal,
            design_points: 3,
            starts: 10,
            ..TuneOptions::default()
        };
        let e = opts.validate().unwrap_err().to_string();
        assert!(
            e.contains("starts") && e.contains("at most 9") && e.contains("--design-points 4"),
            "{e}"
        );
        assert!(TuneOptions { starts: 9, ..opts }.validate().is_ok());
    }
}
