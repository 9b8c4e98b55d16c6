//! Robust gains against nominal gains, scored on held-out scenarios.
//!
//! `tune --robust` tunes each profile twice: on the nominal scenario (its noise seeds) and on a
//! scenario set ([`crate::scenario_set`]). Both gain sets are then flown on a fresh draw of the
//! set that neither tuning saw (other hypercube points, other noise seeds) and on the nominal
//! scenario: the mean, the worst case and the CVaR of the run costs, the worst undershoot and
//! the longest time on the thrust limits.

use crate::error::{Error, Result};
use crate::objective::{Aggregate, Evaluator, RunSpec, WorstCase};
use crate::sim::Metrics;
use landing::control::Gains;
use landing::ProfileKind;
use serde::Serialize;
use std::fmt::Write as _;

/// One gain set on the held-out scenarios: the run costs, and what matters for a landing.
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
    /// Worst undershoot below h_end \[m\].
    pub undershoot: f64,
    /// Longest time on the thrust limits \[s\].
    pub saturation_time: f64,
    /// Cost on the nominal scenario (its noise seeds).
    pub nominal_cost: f64,
    /// Mean ISE on the nominal scenario [m^2 s].
    pub nominal_ise: f64,
    /// The landings.
    #[serde(flatten)]
    pub landing: LandingScore,
}

/// What the held-out runs say about the landing itself.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LandingScore {
    /// Runs flown.
    pub draws: usize,
    /// Runs that went below h_end by more than the undershoot tolerance, or touched the ground.
    pub crashes: usize,
    /// Runs that never came within 1 cm of h_end.
    pub not_landed: usize,
    /// The deepest undershoot below h_end \[m\].
    pub worst_undershoot_m: f64,
    /// Mean time from the start of the descent to 1 cm above h_end \[s\] (over the runs that
    /// landed without a crash, as the three means below).
    pub mean_landing_time_s: Option<f64>,
    /// Mean rotor energy of the descent, from its start to 1 cm above h_end \[J\].
    pub mean_energy_j: Option<f64>,
    /// Mean of each run's descent energy over the least its true vehicle needs (the
    /// energy-optimal landing with its usable thrust, [`crate::optimum::optimum_energy`]).
    pub energy_vs_optimum: Option<f64>,
    /// Mean of each run's landing time over its true vehicle's minimum time
    /// ([`crate::optimum::minimum_time`]).
    pub time_vs_minimum: Option<f64>,
    /// To the ground (landing scenarios, `h_end = 0`; None otherwise).
    pub touchdown: Option<TouchdownScore>,
}

/// What the held-out runs of a landing to the ground say about its end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TouchdownScore {
    /// The hardest touchdown over the runs [m/s] (None: a run never touched down).
    pub worst_touchdown_speed_m_s: Option<f64>,
    /// The mean of each run's hardest touchdown [m/s].
    pub mean_touchdown_speed_m_s: Option<f64>,
    /// Runs whose motors were cut above [`crate::sim::FALSE_LANDING`] (2 cm).
    pub false_landings: usize,
    /// Runs whose motors were never cut.
    pub not_cut: usize,
    /// Runs that left the ground again (above 1 cm) after touching down.
    pub lift_offs: usize,
    /// The longest time from touchdown to motor cut \[s\].
    pub worst_cut_delay_s: Option<f64>,
    /// Mean rotor energy from the start of the descent to the motor cut \[J\].
    pub mean_energy_to_cut_j: Option<f64>,
    /// Mean time from the start of the descent to the motor cut \[s\].
    pub mean_time_to_cut_s: Option<f64>,
    /// The estimator's altitude error at touchdown: mean of |error| and worst \[m\].
    pub mean_touchdown_error_m: Option<f64>,
    /// The worst |error| \[m\].
    pub worst_touchdown_error_m: Option<f64>,
}

/// The header of [`TouchdownScore::columns`].
pub const TOUCHDOWN_HEADER: &str =
    "td worst/mean [m/s]  false  not cut  lift-offs  cut after td [s]  E to cut [J]  est. error mean/worst [cm]";

impl TouchdownScore {
    /// The score as the columns of [`TOUCHDOWN_HEADER`].
    pub fn columns(&self) -> String {
        let opt = |x: Option<f64>, scale: f64, digits: usize| {
            x.map_or_else(|| "-".to_string(), |v| format!("{:.digits$}", v * scale))
        };
        format!(
            "{:>19}  {:>5}  {:>7}  {:>9}  {:>16}  {:>12}  {:>26}",
            format!(
                "{}/{}",
                opt(self.worst_touchdown_speed_m_s, 1.0, 3),
                opt(self.mean_touchdown_speed_m_s, 1.0, 3)
            ),
            self.false_landings,
            self.not_cut,
            self.lift_offs,
            opt(self.worst_cut_delay_s, 1.0, 3),
            opt(self.mean_energy_to_cut_j, 1.0, 3),
            format!(
                "{}/{}",
                opt(self.mean_touchdown_error_m, 100.0, 1),
                opt(self.worst_touchdown_error_m, 100.0, 1)
            ),
        )
    }

    /// The touchdowns of `runs`.
    pub fn of(runs: &[&Metrics]) -> Self {
        let mean = |xs: Vec<f64>| (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64);
        let all = |f: fn(&Metrics) -> Option<f64>| runs.iter().map(|m| f(m)).collect::<Option<Vec<f64>>>();
        let some = |f: fn(&Metrics) -> Option<f64>| runs.iter().filter_map(|m| f(m)).collect::<Vec<f64>>();
        let max = |xs: Vec<f64>| xs.into_iter().reduce(f64::max);
        TouchdownScore {
            worst_touchdown_speed_m_s: all(|m| m.touchdown_speed).and_then(max),
            mean_touchdown_speed_m_s: mean(some(|m| m.touchdown_speed)),
            false_landings: runs
                .iter()
                .filter(|m| m.cut_height.is_some_and(|z| z > crate::sim::FALSE_LANDING))
                .count(),
            not_cut: runs.iter().filter(|m| m.cut_time.is_none()).count(),
            lift_offs: runs.iter().filter(|m| m.lifted_off).count(),
            worst_cut_delay_s: max(some(|m| m.cut_delay)),
            mean_energy_to_cut_j: mean(some(|m| m.energy_to_cut)),
            mean_time_to_cut_s: mean(some(|m| m.cut_time)),
            mean_touchdown_error_m: mean(some(|m| m.touchdown_error.map(f64::abs))),
            worst_touchdown_error_m: max(some(|m| m.touchdown_error.map(f64::abs))),
        }
    }
}

impl LandingScore {
    /// The landings of `runs` (each spec with its metrics).
    pub fn of(runs: &[(&RunSpec, &Metrics)]) -> Result<Self> {
        let mean = |xs: &[f64]| (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64);
        let (mut times, mut energies, mut e_ratio, mut t_ratio) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut crashes, mut not_landed, mut worst) = (0, 0, 0.0f64);
        let landing = runs.iter().any(|(spec, _)| spec.scenario.is_landing());
        for (spec, m) in runs {
            let s = &spec.scenario;
            worst = worst.max(m.undershoot);
            if m.undershoot > s.undershoot_tolerance || (s.h_end > 0.0 && m.touchdown_speed.is_some()) {
                // A crash is not a landing: its time and energy are not averaged.
                crashes += 1;
                continue;
            }
            match (m.landing_time, m.descent_energy) {
                (Some(t), Some(e)) => {
                    times.push(t);
                    energies.push(e);
                    e_ratio.push(e / crate::optimum::optimum_energy(s)?);
                    t_ratio.push(t / crate::optimum::minimum_time(s)?);
                }
                _ => not_landed += 1,
            }
        }
        Ok(LandingScore {
            draws: runs.len(),
            crashes,
            not_landed,
            worst_undershoot_m: worst,
            mean_landing_time_s: mean(&times),
            mean_energy_j: mean(&energies),
            energy_vs_optimum: mean(&e_ratio),
            time_vs_minimum: mean(&t_ratio),
            touchdown: landing.then(|| TouchdownScore::of(&runs.iter().map(|(_, m)| *m).collect::<Vec<_>>())),
        })
    }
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
    let worst_of = |f: fn(&Metrics) -> f64| runs.iter().map(|(_, m)| f(m)).fold(0.0, f64::max);
    let nominal_eval = nominal.evaluate(gains);
    let nominal_metrics = nominal_eval
        .metrics
        .ok_or_else(|| Error::Solver(nominal_eval.error.unwrap_or_else(|| "nominal run failed".into())))?;
    let flown: Vec<(&RunSpec, &Metrics)> = held_out.runs().iter().zip(runs.iter().map(|(_, m)| m)).collect();
    Ok(HeldOutScore {
        landing: LandingScore::of(&flown)?,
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
        "Held-out validation: {held_out_runs} runs per profile (fresh draws of plant, sensors and noise, and the \
         ranges' corners)"
    );
    let label = |profile: ProfileKind, set: &str| format!("{profile} ({set} gains)");
    // The label column as wide as its widest label.
    let w = rows
        .iter()
        .map(|r| label(r.profile, "nominal").len())
        .max()
        .unwrap_or(0);
    let _ = writeln!(
        s,
        "{:<w$} {:>7} {:>7} {:>10} {:>10} {:>9} {:>7} {:>9} {:>8} {:>7} {:>7} {:>11}",
        "", "Kp", "Kd", "mean", "CVaR", "under[mm]", "crashes", "land[s]", "E[J]", "E/E*", "t/t*", "nominal"
    );
    let opt = |x: Option<f64>, digits: usize| x.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"));
    for r in rows {
        for (set, x) in [("nominal", &r.nominal), ("robust", &r.robust)] {
            let l = &x.landing;
            let _ = writeln!(
                s,
                "{:<w$} {:>7.3} {:>7.3} {:>10.3e} {:>10.3e} {:>9.1} {:>7} {:>9} {:>8} {:>7} {:>7} {:>11.3e}",
                label(r.profile, set),
                x.gains.kp,
                x.gains.kd,
                x.mean,
                x.cvar,
                l.worst_undershoot_m * 1e3,
                format!("{}/{}", l.crashes, l.draws),
                opt(l.mean_landing_time_s, 3),
                opt(l.mean_energy_j, 3),
                opt(l.energy_vs_optimum, 3),
                opt(l.time_vs_minimum, 3),
                x.nominal_cost,
            );
        }
    }
    let grounded = rows
        .iter()
        .flat_map(|r| [("nominal", r.profile, &r.nominal), ("robust", r.profile, &r.robust)]);
    let mut header = true;
    for (set, profile, x) in grounded {
        if let Some(t) = &x.landing.touchdown {
            if header {
                let _ = writeln!(s, "To the ground:\n{:<w$} {TOUCHDOWN_HEADER}", "");
                header = false;
            }
            let _ = writeln!(s, "{:<w$} {}", label(profile, set), t.columns());
        }
    }
    s
}

/// The reserves [`reserve_tradeoff`] sweeps by default: 0.5 to 1 in steps of 0.05.
pub const RESERVES: [f64; 11] = [0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0];

/// One point of the price of robustness: the landings flown with one thrust reserve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReservePoint {
    /// The guidance's thrust reserve.
    pub thrust_reserve: f64,
    /// The landings.
    #[serde(flatten)]
    pub landing: LandingScore,
}

/// The price of robustness for one profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReserveCurve {
    /// The profile.
    #[serde(serialize_with = "ser_kind")]
    pub profile: ProfileKind,
    /// The gains flown.
    pub gains: Gains,
    /// The undershoot tolerated (a crash beyond it) \[m\].
    pub undershoot_tolerance_m: f64,
    /// One point per reserve.
    pub points: Vec<ReservePoint>,
}

/// `gains` flown on `runs` (the validation runs of `nominal`) with the replanning guidance at
/// each of `reserves`: energy against worst undershoot.
pub fn reserve_tradeoff(
    nominal: &crate::scenario::Scenario,
    runs: &[RunSpec],
    gains: &Gains,
    backend: &crate::objective::BackendSpec,
    reserves: &[f64],
) -> Result<ReserveCurve> {
    let mut points = Vec::with_capacity(reserves.len());
    for &r in reserves {
        let with = |s: &crate::scenario::Scenario| crate::scenario::Scenario {
            guidance: crate::scenario::GuidanceMode::Replan,
            thrust_reserve: Some(r),
            ..s.clone()
        };
        let specs: Vec<RunSpec> = runs
            .iter()
            .map(|spec| RunSpec {
                scenario: with(&spec.scenario),
                seed: spec.seed,
            })
            .collect();
        let ev = Evaluator::over(with(nominal), specs, Aggregate::MEAN, backend.clone())?;
        let flown = ev.run_costs(gains).map_err(Error::Solver)?;
        let pairs: Vec<(&RunSpec, &Metrics)> = ev.runs().iter().zip(flown.iter().map(|(_, m)| m)).collect();
        points.push(ReservePoint {
            thrust_reserve: r,
            landing: LandingScore::of(&pairs)?,
        });
    }
    Ok(ReserveCurve {
        profile: nominal.profile,
        gains: *gains,
        undershoot_tolerance_m: nominal.undershoot_tolerance,
        points,
    })
}

/// A [`ReserveCurve`] as text: one line per reserve.
pub fn format_curve(c: &ReserveCurve) -> String {
    let mut s = String::new();
    let opt = |x: Option<f64>, digits: usize| x.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"));
    let _ = writeln!(
        s,
        "{} with Kp {}, Kd {}: {} validation runs (crash: more than {} mm below h_end)",
        c.profile,
        c.gains.kp,
        c.gains.kd,
        c.points.first().map_or(0, |p| p.landing.draws),
        c.undershoot_tolerance_m * 1e3
    );
    let _ = writeln!(
        s,
        "{:>8} {:>8} {:>10} {:>11} {:>9} {:>9} {:>7} {:>7}",
        "reserve", "crashes", "not landed", "under [mm]", "land [s]", "E [J]", "E/E*", "t/t*"
    );
    for p in &c.points {
        let l = &p.landing;
        let _ = writeln!(
            s,
            "{:>8.2} {:>8} {:>10} {:>11.1} {:>9} {:>9} {:>7} {:>7}",
            p.thrust_reserve,
            l.crashes,
            l.not_landed,
            l.worst_undershoot_m * 1e3,
            opt(l.mean_landing_time_s, 3),
            opt(l.mean_energy_j, 3),
            opt(l.energy_vs_optimum, 3),
            opt(l.time_vs_minimum, 3)
        );
    }
    if c.points.iter().any(|p| p.landing.touchdown.is_some()) {
        let _ = writeln!(s, "To the ground:\n{:>8} {TOUCHDOWN_HEADER}", "reserve");
        for p in &c.points {
            if let Some(t) = &p.landing.touchdown {
                let _ = writeln!(s, "{:>8.2} {}", p.thrust_reserve, t.columns());
            }
        }
    }
    s
}
