//! Choosing beta: Algorithm A1 (Appendix A) as printed, Algorithm A2 (interpolation), and the
//! closed forms of the feasibility edges that A1's pick converges to.
//!
//! A1 evaluates every beta of a grid for every altitude of a grid, samples the trajectory at
//! Ts over Tsim = 5 s, discards the candidates whose sampled thrust goes negative, and keeps the
//! beta of least cost. Since the cost grows with beta over the feasible range, the pick is the
//! first grid point at or above the feasibility edge: [`beta_star`] for the false-zero curve,
//! [`beta_edge_paper`] for eq 58.

use crate::error::{Error, Result};
use crate::profiles::{Eq58, FalseZero};
use crate::vehicle::Vehicle;
use rayon::prelude::*;

pub use crate::profiles::beta_edge as beta_edge_paper;
pub use crate::profiles::beta_star;

/// Which trajectory family A1 searches (the paper's `cTrajectory` enum).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Minimum-energy (false zero), cost eq 38 with the Hamiltonian's x2^2: z^2 + beta u^2;
    /// betas linspace(0, 3e-12, 4000).
    FalseZero,
    /// Velocity penalty with eq 58 as printed, cost eq 48: vz^2 + beta u^2;
    /// betas linspace(0, 2e-6, 4000).
    SpeedPenalty,
}

impl Family {
    /// The name used on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Family::FalseZero => "false-zero",
            Family::SpeedPenalty => "speed-penalty",
        }
    }

    /// The printed upper end of the beta grid.
    pub fn beta_max(self) -> f64 {
        match self {
            Family::FalseZero => 3e-12,
            Family::SpeedPenalty => 2e-6,
        }
    }

    /// The closed-form edge for height `h`.
    pub fn edge(self, vehicle: &Vehicle, h: f64) -> Result<f64> {
        match self {
            Family::FalseZero => Ok(beta_star(vehicle, h)),
            Family::SpeedPenalty => beta_edge_paper(vehicle, h),
        }
    }
}

/// The grids and sampling of Algorithm A1.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Candidate betas (printed: linspace(0, beta_max, 4000)).
    pub betas: Vec<f64>,
    /// Altitudes \[m\] (printed: 0.5:0.05:5).
    pub heights: Vec<f64>,
    /// Sampling period Ts \[s\].
    pub ts: f64,
    /// Horizon Tsim \[s\] (printed: 5).
    pub tsim: f64,
}

/// MATLAB's linspace(a, b, n).
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![b],
        _ => (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect(),
    }
}

impl Grid {
    /// The printed grid for `family`, sampled at `ts` \[s\].
    pub fn printed(family: Family, ts: f64) -> Result<Self> {
        Self::new(linspace(0.0, family.beta_max(), 4000), printed_heights(), ts, 5.0)
    }

    /// A validated grid.
    pub fn new(betas: Vec<f64>, heights: Vec<f64>, ts: f64, tsim: f64) -> Result<Self> {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::range("ts", ts, "must be finite and > 0 s"));
        }
        if !(tsim.is_finite() && tsim >= ts) {
            return Err(Error::range("tsim", tsim, format!("must be finite and >= ts = {ts} s")));
        }
        if let Some(&b) = betas.iter().find(|b| !(b.is_finite() && **b >= 0.0)) {
            return Err(Error::range("beta", b, "grid values must be finite and >= 0"));
        }
        if let Some(&h) = heights.iter().find(|h| !(h.is_finite() && **h > 0.0)) {
            return Err(Error::range("h", h, "grid altitudes must be finite and > 0 m"));
        }
        if betas.is_empty() || heights.is_empty() {
            return Err(Error::Infeasible(
                "the beta and altitude grids must not be empty".into(),
            ));
        }
        Ok(Grid {
            betas,
            heights,
            ts,
            tsim,
        })
    }
}

/// The printed altitudes 0.5:0.05:5 (91 of them), each rounded to the nearest 0.05 m multiple.
pub fn printed_heights() -> Vec<f64> {
    (10..=100).map(|i| f64::from(i) * 0.05).collect()
}

/// A1's result for one altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pick {
    /// Altitude h \[m\].
    pub h: f64,
    /// The beta of least cost, `None` when every candidate needed negative thrust.
    pub beta: Option<f64>,
    /// Its index in the beta grid.
    pub index: Option<usize>,
    /// Its cost.
    pub cost: f64,
}

/// The BetaSet of Algorithm A1: one pick per altitude, altitudes ascending.
#[derive(Debug, Clone, PartialEq)]
pub struct BetaTable {
    /// The family searched.
    pub family: Family,
    /// One pick per grid altitude.
    pub picks: Vec<Pick>,
}

/// Algorithm A1 as printed, one altitude per rayon task.
pub fn algorithm_a1(vehicle: &Vehicle, family: Family, grid: &Grid) -> Result<BetaTable> {
    vehicle.validate()?;
    let alpha = vehicle.alpha();
    let picks = grid
        .heights
        .par_iter()
        .map(|&h| {
            let best = grid
                .betas
                .iter()
                .enumerate()
                .filter_map(|(i, &b)| cost(vehicle, alpha, family, grid, h, b).map(|c| (i, c)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            Pick {
                h,
                beta: best.map(|(i, _)| grid.betas[i]),
                index: best.map(|(i, _)| i),
                cost: best.map_or(f64::NAN, |(_, c)| c),
            }
        })
        .collect();
    Ok(BetaTable { family, picks })
}

/// The sampled cost of one candidate, `None` if a sampled thrust is negative (or not finite,
/// as for beta = 0, where the curves degenerate).
fn cost(vehicle: &Vehicle, alpha: f64, family: Family, grid: &Grid, h: f64, beta: f64) -> Option<f64> {
    let n = (grid.tsim / grid.ts).round() as usize;
    let g = vehicle.g;
    let mut sum = 0.0;
    match family {
        Family::FalseZero => {
            let c = FalseZero::new(alpha, h, beta);
            let end = c.touchdown();
            for k in 0..=n {
                let t = k as f64 * grid.ts;
                // After touchdown the curve rests on the (false) ground: z = 0, hover thrust.
                let (z, az) = if t <= end { (c.at(t).z, c.at(t).az) } else { (0.0, 0.0) };
                let u = (az + g) / alpha;
                if !(u >= 0.0 && z.is_finite()) {
                    return None;
                }
                sum += z * z + beta * u * u;
            }
        }
        Family::SpeedPenalty => {
            let c = Eq58::new(alpha, h, beta);
            for k in 0..=n {
                let s = c.at(k as f64 * grid.ts);
                let u = (s.az + g) / alpha;
                if !(u >= 0.0 && s.vz.is_finite()) {
                    return None;
                }
                sum += s.vz * s.vz + beta * u * u;
            }
        }
    }
    Some(sum * grid.ts)
}

impl BetaTable {
    /// The closed-form table on the same altitudes: A1 without the grid's rounding.
    pub fn closed_form(vehicle: &Vehicle, family: Family, heights: &[f64]) -> Result<Self> {
        let picks = heights
            .iter()
            .map(|&h| {
                family.edge(vehicle, h).map(|b| Pick {
                    h,
                    beta: Some(b),
                    index: None,
                    cost: f64::NAN,
                })
            })
            .collect::<Result<_>>()?;
        Ok(BetaTable { family, picks })
    }

    /// Algorithm A2: beta for altitude `h`, exact at a grid altitude, else linearly
    /// interpolated between the two neighbouring grid altitudes.
    pub fn interpolate(&self, h: f64) -> Result<f64> {
        let known: Vec<(f64, f64)> = self.picks.iter().filter_map(|p| p.beta.map(|b| (p.h, b))).collect();
        let (first, last) = match (known.first(), known.last()) {
            (Some(f), Some(l)) => (f.0, l.0),
            _ => return Err(Error::Infeasible("the beta table has no feasible altitude".into())),
        };
        if !(h.is_finite() && h >= first && h <= last) {
            return Err(Error::range(
                "h",
                h,
                format!("must be within the table's altitudes [{first}, {last}] m"),
            ));
        }
        let i = known.partition_point(|&(hi, _)| hi < h);
        let (h1, b1) = known[i];
        if h1 == h || i == 0 {
            return Ok(b1);
        }
        let (h0, b0) = known[i - 1];
        let w = (h - h0) / (h1 - h0);
        Ok(b0 * (1.0 - w) + b1 * w)
    }
}
