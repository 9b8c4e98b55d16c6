//! Robust gains against nominal gains, scored on held-out scenarios.
//!
//! `tune --robust` tunes each profile twice: on the nominal scenario (its noise seeds) and on a
//! scenario set ([`crate::scenario_set`]). Both gain sets are then flown on a fresh draw of the
//! set that neither tuning saw (other hypercube points, other noise seeds) and on the nominal
//! scenario: the mean, the worst case and the CVaR of the run costs, the worst undershoot and
//! the longest time on the thrust limits.

use crate::error::{Error, Result};
use crate::objective::{Aggregate, Evaluator, WorstCase};
use landing::control::Gains;
use landing::ProfileKind;
use serde::Serialize;
use std::fmt::Write as _;

/// One gain set on the held-out scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeldOutScore {
    /// The gains.
    pub gains: Gains,
    /// Mean run cost on the held-out set.
    pub mean: f64,
    /// Largest run cost.
    pub worst: f64,
    /// CVaR of the run costs (the tuning's alpha).
    pub cvar: f64,
    /// Worst undershoot below h_end [m].
    pub undershoot: f64,
    /// Longest time on the thrust limits [s].
    pub saturation_time: f64,
    /// Cost on the nominal scenario (its noise seeds).
    pub nominal_cost: f64,
    /// Mean ISE on the nominal scenario [m^2 s].
    pub nominal_ise: f64,
}

/// Robust against nominal gains for one profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// The profile.
    #[serde(serialize_with = "ser_kind")]
    pub profile: ProfileKind,
    /// Gains tuned on the nominal scenario.
    pub nominal: HeldOutScore,
    /// Gains tuned on the scenario set.
    pub robust: HeldOutScore,
}

fn ser_kind<S: serde::Serializer>(k: &ProfileKind, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(k.as_str())
}

/// `gains` flown on `held_out` (scored with its aggregate's CVaR, or alpha 0.25 if it has
/// none) and on `nominal`.
pub fn score(held_out: &Evaluator, nominal: &Evaluator, gains: &Gains) -> Result<HeldOutScore> {
    let runs = held_out.run_costs(gains).map_err(Error::Solver)?;
    let costs: Vec<f64> = runs.iter().map(|(c, _)| *c).collect();
    let alpha = match held_out.aggregate().worst {
        WorstCase::Cvar(a) => a,
        WorstCase::Max => 0.25,
    };
    let cvar = Aggregate {
        worst: WorstCase::Cvar(alpha),
        weight: 1.0,
    }
    .worst_of(&costs);
    let worst_of = |f: fn(&crate::sim::Metrics) -> f64| runs.iter().map(|(_, m)| f(m)).fold(0.0, f64::max);
    let nominal_eval = nominal.evaluate(gains);
    let nominal_metrics = nominal_eval
        .metrics
        .ok_or_else(|| Error::Solver(nominal_eval.error.unwrap_or_else(|| "nominal run failed".into())))?;
    Ok(HeldOutScore {
        gains: *gains,
        mean: costs.iter().sum::<f64>() / costs.len() as f64,
        worst: costs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        cvar,
        undershoot: worst_of(|m| m.undershoot),
        saturation_time: worst_of(|m| m.saturation_time),
        nominal_cost: nominal_eval.cost,
        nominal_ise: nominal_metrics.ise,
    })
}

/// The validation table as text.
pub fn format_table(rows: &[Comparison], held_out_runs: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Held-out validation: {held_out_runs} fresh scenarios (plant, sensors, noise) per profile"
    );
    let _ = writeln!(
        s,
        "{:<28} {:>7} {:>7} {:>10} {:>10} {:>10} {:>9} {:>7} {:>11} {:>10}",
        "", "Kp", "Kd", "mean", "worst", "CVaR", "under[mm]", "sat[s]", "nominal", "nom. ISE"
    );
    for r in rows {
        for (label, x) in [("nominal gains", &r.nominal), ("robust gains", &r.robust)] {
            let _ = writeln!(
                s,
                "{:<28} {:>7.3} {:>7.3} {:>10.3e} {:>10.3e} {:>10.3e} {:>9.1} {:>7.3} {:>11.3e} {:>10.3e}",
                format!("{} ({label})", r.profile),
                x.gains.kp,
                x.gains.kd,
                x.mean,
                x.worst,
                x.cvar,
                x.undershoot * 1e3,
                x.saturation_time,
                x.nominal_cost,
                x.nominal_ise
            );
        }
    }
    s
}
