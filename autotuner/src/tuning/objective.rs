//! Scenario + metric -> one finite cost per set of gains.
//!
//! ```text
//! cost(run) = metric + UNDERSHOOT_WEIGHT * max(undershoot - tolerance, 0)
//!           + effort_weight * effort + chatter_weight * (chatter / (m g))^2
//!           [+ landing(run), a landing to the ground only, below]
//! cost      = (mean + w * worst) / (1 + w)   over the evaluation's runs
//! ```
//!
//! An evaluation's runs are the scenario's noise seeds ([`Evaluator::new`]) or a scenario set's
//! draws, each with its own seed ([`Evaluator::over`]); `worst` is their largest cost or the
//! CVaR (the mean of the worst share), `w` its weight ([`Aggregate`]; w = 0: the mean). The runs
//! are evaluated in parallel (rayon; each thread with its own FMU instances) and summed in their
//! order, so the cost does not depend on the thread count.
//!
//! (`effort_weight` is 0 unless the scenario sets it; see [`Scenario::effort_weight`].)
//!
//! **Noise seeds.** In the realistic loop every evaluation runs once per noise seed of the
//! scenario ([`Scenario::seeds`]) and averages the costs: the same seeds for every candidate
//! (common random numbers), so the cost surface is a deterministic function of the gains and
//! Nelder-Mead compares candidates on the same noise.
//!
//! **Chatter.** What sensor noise costs a real drone is a thrust command that jitters from one
//! period to the next: the motors chase it (heat, wear, audible whine), and it eats the thrust
//! margin kept for attitude control. Its energy cost is negligible (rotor power is smooth in
//! thrust: a 10 % RMS jitter adds about 0.4 % power), so energy would not bound the gains;
//! the jitter itself does. `chatter` is the RMS period-to-period change of the feedback part of
//! the command, `thrust_cmd - feedforward` \[N\] (the feedforward's planned steps are not noise);
//! normalised by the hover thrust it is a fraction, and [`CHATTER_WEIGHT`] prices it.
//!
//! The metric is the scenario's ISE, IAE or ITAE of z_ref - z. Section 4 asks for no overshoot
//! below the landing altitude; an undershoot below `h_end` deeper than the scenario's tolerance
//! (0.01 m) is penalised linearly, so the cost stays continuous in the violation and the
//! optimiser can still see which way is better. `UNDERSHOOT_WEIGHT` = 1e3 per metre makes 1 mm of
//! excess cost 1 (m^2 s for ISE), far more than the whole ISE of a good tracker (~1e-3), so the
//! penalty dominates whenever it is active. A failed run (an error from a backend, a non-finite
//! command or metric) costs [`FAILED_COST`]: large and finite, never a panic or a NaN.
//!
//! **A landing to the ground** (`h_end = 0`) is also priced on how it ends, so that the tuner
//! cannot buy tracking with gains that never let the motors be cut (weak gains keep the
//! command near hover on the ground: measured, 40 of 40 held-out runs uncut with the
//! ISE-only optimum):
//!
//! ```text
//! landing(run) = TOUCHDOWN_WEIGHT * max(touchdown speed - TOUCHDOWN_LIMIT, 0)
//!              + CUT_WEIGHT * max(time on the ground with the motors on - CUT_LIMIT, 0)
//!              + UNDERSHOOT_WEIGHT * (altitude of the motor cut)
//!              + UNDERSHOOT_WEIGHT * max(rebound - 1 cm, 0)
//! ```
//!
//! (the rebound is the highest the vehicle rises after its first touchdown: touching down
//! with more thrust than its weight, it lifts off again).
//!
//! The time on the ground runs from the first touchdown to the cut, or to the end of the run
//! when there is none; a run that never touches down pays for all of it after `t_start`. Each
//! term is continuous in its violation and, when active, outweighs a good tracker's whole ISE.

use crate::error::Result;
use crate::fmu::FmuSet;
use crate::scenario::Scenario;
use crate::sim::{simulate_seed, Backend, BackendInfo, Metrics, NativeBackend, Run};
use crate::stop::Stop;
use landing::control::Gains;
use landing::Profile;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Cost per metre of undershoot beyond the tolerance [cost units / m].
pub const UNDERSHOOT_WEIGHT: f64 = 1e3;

/// The cost of a failed run.
pub const FAILED_COST: f64 = 1e6;

/// The realistic loop's price of thrust chatter [m^2 s per (chatter / (m g))^2]: a command
/// that jitters by 1 % of the hover thrust RMS from one period to the next costs 5e-4 m^2 s,
/// as much as tracking with a 1 cm RMS error over a 5 s run (the scenario's length). At 1 %
/// a Rolling Spider's motor command (0..500, hover about 255) jumps by about 2.5 counts every
/// 5 ms; the exchange rate says such jitter is as unwelcome as a centimetre of tracking error.
pub const CHATTER_WEIGHT: f64 = 5.0;

/// The hardest touchdown a landing may make without penalty [m/s]: 0.3 m/s (below PX4's and
/// ArduPilot's default landing speeds, 0.7 and 0.5 m/s).
pub const TOUCHDOWN_LIMIT: f64 = 0.3;

/// Cost per m/s of touchdown speed beyond [`TOUCHDOWN_LIMIT`]: 0.1 m/s too fast costs 1.
pub const TOUCHDOWN_WEIGHT: f64 = 10.0;

/// The time on the ground with the motors on a landing may take without penalty \[s\]: 0.5 s.
pub const CUT_LIMIT: f64 = 0.5;

/// Cost per second on the ground with the motors on beyond [`CUT_LIMIT`]: 0.1 s costs 1.
pub const CUT_WEIGHT: f64 = 10.0;

/// The landing terms of a run's cost (0 for a scenario that is not a landing).
pub fn landing_cost(metrics: &Metrics, scenario: &Scenario) -> f64 {
    if !scenario.is_landing() {
        return 0.0;
    }
    let m = metrics;
    let touchdown = m.touchdown_time.map(|t| scenario.t_start + t);
    let on_ground = match (touchdown, m.cut_delay, m.cut_time) {
        (Some(_), Some(d), _) => d,
        (Some(td), None, None) => m.horizon - td,
        // Cut before any touchdown: priced by its altitude below.
        (Some(_), None, Some(_)) => 0.0,
        (None, _, _) => m.horizon - scenario.t_start,
    };
    TOUCHDOWN_WEIGHT * (m.touchdown_speed.unwrap_or(0.0) - TOUCHDOWN_LIMIT).max(0.0)
        + CUT_WEIGHT * (on_ground - CUT_LIMIT).max(0.0)
        + UNDERSHOOT_WEIGHT * m.cut_height.unwrap_or(0.0)
        + UNDERSHOOT_WEIGHT * (m.rebound.unwrap_or(0.0) - crate::sim::SETTLING_BAND).max(0.0)
}

/// The cost of a run's metrics under `scenario` (finite; [`FAILED_COST`] if anything is not).
pub fn cost_of(metrics: &Metrics, scenario: &Scenario) -> f64 {
    let excess = (metrics.undershoot - scenario.undershoot_tolerance).max(0.0);
    let jitter = metrics.chatter / scenario.vehicle.hover_thrust();
    let c = metrics.value(scenario.metric)
        + UNDERSHOOT_WEIGHT * excess
        + scenario.effort_weight * metrics.effort
        + scenario.chatter_weight * jitter * jitter
        + landing_cost(metrics, scenario);
    if c.is_finite() {
        c.min(FAILED_COST)
    } else {
        FAILED_COST
    }
}

/// Where the closed loop runs.
#[derive(Debug, Clone)]
pub enum BackendSpec {
    /// `landing` directly.
    Native,
    /// The QuadrotorPlant, LandingReference and AltitudeSensing FMUs (one set of instances per
    /// worker thread).
    Fmu(FmuSet),
}

/// One closed-loop run of an evaluation: a scenario and the seed of its noise.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// The scenario (its plant and sensing chain may differ from the nominal one).
    pub scenario: Scenario,
    /// The noise seed.
    pub seed: u64,
}

/// The worst-case measure of an evaluation's run costs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WorstCase {
    /// The largest cost.
    Max,
    /// Conditional value at risk: the mean of the worst `alpha` share of the costs (at least
    /// one), alpha in (0, 1].
    Cvar(f64),
}

/// How an evaluation's run costs become one: `(mean + weight * worst) / (1 + weight)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aggregate {
    /// The worst-case measure.
    pub worst: WorstCase,
    /// Its weight (0: the mean alone).
    pub weight: f64,
}

impl Aggregate {
    /// The mean alone (the nominal evaluation over noise seeds).
    pub const MEAN: Aggregate = Aggregate {
        worst: WorstCase::Max,
        weight: 0.0,
    };

    /// Checks alpha and the weight.
    pub fn validate(&self) -> Result<()> {
        if let WorstCase::Cvar(a) = self.worst {
            if !(a.is_finite() && a > 0.0 && a <= 1.0) {
                return Err(crate::error::Error::invalid("cvar_alpha", a, "must be in (0, 1]"));
            }
        }
        crate::error::check_range("worst_weight", self.weight, 0.0, 1e6, "")?;
        Ok(())
    }

    /// The worst-case measure of `costs` (in run order; not empty).
    pub fn worst_of(&self, costs: &[f64]) -> f64 {
        match self.worst {
            WorstCase::Max => costs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            WorstCase::Cvar(alpha) => {
                let mut sorted = costs.to_vec();
                sorted.sort_by(|a, b| b.total_cmp(a));
                let k = ((alpha * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
                sorted[..k].iter().sum::<f64>() / k as f64
            }
        }
    }

    /// The cost of an evaluation whose runs cost `costs` (in run order; not empty).
    pub fn combine(&self, costs: &[f64]) -> f64 {
        let mean = costs.iter().sum::<f64>() / costs.len() as f64;
        if self.weight == 0.0 {
            return mean;
        }
        (mean + self.weight * self.worst_of(costs)) / (1.0 + self.weight)
    }
}

/// One scored set of gains.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// The gains.
    pub gains: Gains,
    /// The cost.
    pub cost: f64,
    /// The metrics, if the runs succeeded (over several noise seeds: see
    /// [`Metrics::aggregate`]).
    pub metrics: Option<Metrics>,
    /// Why the run failed, if it did.
    pub error: Option<String>,
}

/// A validated scenario (and its runs) bound to a backend: gains in, cost out. `Sync`:
/// evaluate from many threads at once.
#[derive(Debug)]
pub struct Evaluator {
    scenario: Scenario,
    runs: Vec<RunSpec>,
    aggregate: Aggregate,
    backend: BackendSpec,
    profile: Arc<dyn Profile>,
    evaluations: AtomicU64,
    /// Once requested, every run is refused ([`Evaluator::stoppable`]).
    stop: Option<Stop>,
    /// Runs refused for the stop.
    stopped: AtomicU64,
}

impl Evaluator {
    /// Validates `scenario` (every field, and that its profile can be built); its runs are its
    /// noise seeds, their costs averaged.
    pub fn new(scenario: Scenario, backend: BackendSpec) -> Result<Self> {
        let runs = scenario
            .seeds()
            .map(|seed| RunSpec {
                scenario: scenario.clone(),
                seed,
            })
            .collect();
        Self::over(scenario, runs, Aggregate::MEAN, backend)
    }

    /// An evaluator over explicit runs (a scenario set's draws), combined by `aggregate`.
    /// `nominal` is the scenario for the records and the reference: every run must fly its
    /// profile (the same nominal vehicle, profile and descent); they may differ in the plant
    /// and the sensing chain. On FMUs, every run's plant must be one the plant FMU can be set
    /// to ([`FmuSet::check_scenario`]).
    pub fn over(nominal: Scenario, runs: Vec<RunSpec>, aggregate: Aggregate, backend: BackendSpec) -> Result<Self> {
        nominal.validate()?;
        aggregate.validate()?;
        if runs.is_empty() {
            return Err(crate::error::Error::invalid(
                "runs",
                0,
                "an evaluation needs at least one run",
            ));
        }
        for r in &runs {
            r.scenario.validate()?;
            if let BackendSpec::Fmu(set) = &backend {
                set.check_scenario(&r.scenario)?;
            }
            if !crate::sim::same_reference(&r.scenario, &nominal) {
                return Err(crate::error::Error::invalid(
                    "runs",
                    r.seed,
                    "every run must fly the nominal scenario's reference",
                ));
            }
        }
        let profile = Arc::from(nominal.build_profile()?);
        Ok(Evaluator {
            scenario: nominal,
            runs,
            aggregate,
            backend,
            profile,
            evaluations: AtomicU64::new(0),
            stop: None,
            stopped: AtomicU64::new(0),
        })
    }

    /// This evaluator, refusing every run ([`Error::Stopped`](crate::error::Error::Stopped),
    /// scored as failed) once `stop` is requested.
    pub fn stoppable(mut self, stop: Stop) -> Self {
        self.stop = Some(stop);
        self
    }

    /// Whether a run was refused for the stop: what this evaluator scored since is not a result.
    pub fn was_stopped(&self) -> bool {
        self.stopped.load(Ordering::Relaxed) > 0
    }

    /// The runs of one evaluation.
    pub fn runs(&self) -> &[RunSpec] {
        &self.runs
    }

    /// On the native backend.
    pub fn native(scenario: Scenario) -> Result<Self> {
        Self::new(scenario, BackendSpec::Native)
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The backend.
    pub fn backend(&self) -> &BackendSpec {
        &self.backend
    }

    /// What runs the loop, for the records.
    pub fn backend_info(&self) -> BackendInfo {
        match &self.backend {
            BackendSpec::Native => NativeBackend::new().info(),
            BackendSpec::Fmu(set) => set.backend_info(),
        }
    }

    /// Closed-loop runs so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// One closed-loop run of the nominal scenario with its first noise seed.
    pub fn run(&self, gains: &Gains, record: bool) -> Result<Run> {
        self.run_spec(
            gains,
            &RunSpec {
                scenario: self.scenario.clone(),
                seed: self.scenario.sensor.seed,
            },
            record,
        )
    }

    /// One closed-loop run of `spec`.
    pub fn run_spec(&self, gains: &Gains, spec: &RunSpec, record: bool) -> Result<Run> {
        if self.stop.as_ref().is_some_and(Stop::requested) {
            self.stopped.fetch_add(1, Ordering::Relaxed);
            return Err(crate::error::Error::Stopped);
        }
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let (s, seed) = (&spec.scenario, spec.seed);
        match &self.backend {
            BackendSpec::Native => {
                let mut b = NativeBackend::with_profile(s, Arc::clone(&self.profile));
                simulate_seed(&mut b, s, gains, seed, record)
            }
            BackendSpec::Fmu(set) => crate::fmu::with_thread_backend(set, |b| simulate_seed(b, s, gains, seed, record)),
        }
    }

    /// Every run, in parallel: the cost and metrics of each, in run order; the first failure
    /// (in run order) is the error, naming the run's seed.
    pub fn run_costs(&self, gains: &Gains) -> std::result::Result<Vec<(f64, Metrics)>, String> {
        let results: Vec<Result<Run>> = self
            .runs
            .par_iter()
            .map(|spec| self.run_spec(gains, spec, false))
            .collect();
        self.runs
            .iter()
            .zip(results)
            .map(|(spec, r)| match r {
                Ok(run) => Ok((cost_of(&run.metrics, &spec.scenario), run.metrics)),
                Err(e) => Err(format!("noise seed {}: {e}", spec.seed)),
            })
            .collect()
    }

    /// Every run scored: the combined cost and the aggregated metrics; a failed run makes the
    /// whole evaluation fail.
    pub fn evaluate(&self, gains: &Gains) -> Evaluation {
        match self.run_costs(gains) {
            Ok(runs) => {
                let costs: Vec<f64> = runs.iter().map(|(c, _)| *c).collect();
                let metrics: Vec<Metrics> = runs.into_iter().map(|(_, m)| m).collect();
                Evaluation {
                    gains: *gains,
                    cost: self.aggregate.combine(&costs).min(FAILED_COST),
                    metrics: Metrics::aggregate(&metrics),
                    error: None,
                }
            }
            Err(e) => Evaluation {
                gains: *gains,
                cost: FAILED_COST,
                metrics: None,
                error: Some(e),
            },
        }
    }

    /// How the runs' costs are combined.
    pub fn aggregate(&self) -> &Aggregate {
        &self.aggregate
    }

    /// The cost alone.
    pub fn cost(&self, gains: &Gains) -> f64 {
        self.evaluate(gains).cost
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Metric;
    use landing::ProfileKind;

    fn metrics(ise: f64, undershoot: f64) -> Metrics {
        Metrics {
            ise,
            iae: 2.0 * ise,
            itae: 3.0 * ise,
            peak_error: 0.0,
            undershoot,
            settling_time: None,
            landing_time: None,
            touchdown_speed: None,
            energy: 0.0,
            descent_energy: None,
            effort: 0.25,
            chatter: 0.0,
            saturation_time: 0.0,
            horizon: 1.0,
            steps: 1,
            ..Metrics::default()
        }
    }

    #[test]
    fn a_landing_pays_for_a_hard_touchdown_motors_left_on_and_a_cut_in_the_air() {
        let hover = Scenario::ideal(ProfileKind::MinimumTime);
        let landing = Scenario {
            h_end: 0.0,
            ..hover.clone()
        };
        let flown = |speed: f64, td: f64, cut: Option<f64>, height: f64| Metrics {
            horizon: 6.0,
            touchdown_speed: Some(speed),
            touchdown_time: Some(td),
            cut_time: cut,
            cut_delay: cut.map(|c| c - td),
            cut_height: cut.map(|_| height),
            ..metrics(0.5, 0.0)
        };
        // Soft, cut in time, on the ground: the tracking alone, as in the hover scenario.
        let good = flown(0.2, 2.0, Some(2.3), 0.0);
        assert_eq!(cost_of(&good, &landing), 0.5);
        assert_eq!(landing_cost(&flown(0.9, 2.0, None, 0.0), &hover), 0.0);
        // Each violation by its excess, continuously from its limit.
        let c = |m: &Metrics| cost_of(m, &landing) - 0.5;
        assert!((c(&flown(0.4, 2.0, Some(2.3), 0.0)) - TOUCHDOWN_WEIGHT * 0.1).abs() < 1e-12);
        assert_eq!(c(&flown(TOUCHDOWN_LIMIT, 2.0, Some(2.0 + CUT_LIMIT), 0.0)), 0.0);
        assert!((c(&flown(0.2, 2.0, Some(2.8), 0.0)) - CUT_WEIGHT * 0.3).abs() < 1e-12);
        // Never cut: the motors ran from touchdown (t_start + 2 s) to the end of the run.
        let uncut = 6.0 - (landing.t_start + 2.0);
        assert!((c(&flown(0.2, 2.0, None, 0.0)) - CUT_WEIGHT * (uncut - CUT_LIMIT)).abs() < 1e-12);
        // A rebound of 2 cm after the touchdown: 1 cm above the band.
        let hop = Metrics {
            rebound: Some(0.02),
            ..good
        };
        assert!((c(&hop) - UNDERSHOOT_WEIGHT * 0.01).abs() < 1e-9);
        // A cut 3 cm up, as an undershoot of 3 cm.
        let air = Metrics {
            touchdown_speed: None,
            touchdown_time: None,
            cut_time: Some(2.0),
            cut_delay: None,
            cut_height: Some(0.03),
            ..metrics(0.5, 0.0)
        };
        assert!(c(&air) >= UNDERSHOOT_WEIGHT * 0.03);
    }

    #[test]
    fn penalty_is_continuous_and_starts_at_the_tolerance() {
        let s = Scenario::ideal(ProfileKind::MinimumTime);
        assert_eq!(cost_of(&metrics(0.5, 0.0), &s), 0.5);
        assert_eq!(cost_of(&metrics(0.5, 0.01), &s), 0.5);
        let just = cost_of(&metrics(0.5, 0.01 + 1e-9), &s);
        assert!(just > 0.5 && just - 0.5 < 1e-5);
        assert!((cost_of(&metrics(0.5, 0.02), &s) - (0.5 + UNDERSHOOT_WEIGHT * 0.01)).abs() < 1e-9);
        let s = Scenario {
            metric: Metric::Itae,
            ..s
        };
        assert_eq!(cost_of(&metrics(0.5, 0.0), &s), 1.5);
        let s = Scenario {
            effort_weight: 2.0,
            ..s
        };
        assert_eq!(cost_of(&metrics(0.5, 0.0), &s), 2.0);
    }

    #[test]
    fn failures_are_a_large_finite_cost() {
        let s = Scenario::ideal(ProfileKind::MinimumTime);
        assert_eq!(cost_of(&metrics(f64::NAN, 0.0), &s), FAILED_COST);
        assert_eq!(cost_of(&metrics(f64::INFINITY, 0.0), &s), FAILED_COST);
        let ev = Evaluator::native(s).expect("valid");
        let bad = ev.evaluate(&Gains {
            kp: f64::NAN,
            ki: 0.0,
            kd: 0.0,
        });
        assert_eq!(bad.cost, FAILED_COST);
        assert!(bad.error.as_deref().is_some_and(|e| e.contains("kp")), "{bad:?}");
        let ev = Evaluator::native(Scenario::ideal(ProfileKind::MinimumEnergy)).expect("valid");
        let good = ev.evaluate(&Gains::pd(6.467, 0.376));
        assert!(good.cost < 0.1 && good.error.is_none(), "{good:?}");
        assert_eq!(ev.evaluations(), 1);
    }

    #[test]
    fn invalid_scenarios_are_refused_up_front() {
        let s = Scenario {
            dt: -1.0,
            ..Scenario::ideal(ProfileKind::MinimumTime)
        };
        let e = Evaluator::native(s).unwrap_err().to_string();
        assert!(e.contains("dt"), "{e}");
    }
}
