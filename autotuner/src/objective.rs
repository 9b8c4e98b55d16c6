//! Scenario + metric -> one finite cost per set of gains.
//!
//! ```text
//! cost(run) = metric + UNDERSHOOT_WEIGHT * max(undershoot - tolerance, 0)
//!           + effort_weight * effort + chatter_weight * (chatter / (m g))^2
//! cost      = mean of cost(run) over the scenario's noise seeds
//! ```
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
//! the command, `thrust_cmd - feedforward` [N] (the feedforward's planned steps are not noise);
//! normalised by the hover thrust it is a fraction, and [`CHATTER_WEIGHT`] prices it.
//!
//! The metric is the scenario's ISE, IAE or ITAE of z_ref - z. Section 4 asks for no overshoot
//! below the landing altitude; an undershoot below `h_end` deeper than the scenario's tolerance
//! (0.01 m) is penalised linearly, so the cost stays continuous in the violation and the
//! optimiser can still see which way is better. `UNDERSHOOT_WEIGHT` = 1e3 per metre makes 1 mm of
//! excess cost 1 (m^2 s for ISE), far more than the whole ISE of a good tracker (~1e-3), so the
//! penalty dominates whenever it is active. A failed run (an error from a backend, a non-finite
//! command or metric) costs [`FAILED_COST`]: large and finite, never a panic or a NaN.

use crate::controller::Gains;
use crate::error::Result;
use crate::fmu::FmuSet;
use crate::scenario::Scenario;
use crate::sim::{simulate_seed, Backend, BackendInfo, Metrics, NativeBackend, Run};
use landing::Profile;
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

/// The cost of a run's metrics under `scenario` (finite; [`FAILED_COST`] if anything is not).
pub fn cost_of(metrics: &Metrics, scenario: &Scenario) -> f64 {
    let excess = (metrics.undershoot - scenario.undershoot_tolerance).max(0.0);
    let jitter = metrics.chatter / scenario.vehicle.hover_thrust();
    let c = metrics.value(scenario.metric)
        + UNDERSHOOT_WEIGHT * excess
        + scenario.effort_weight * metrics.effort
        + scenario.chatter_weight * jitter * jitter;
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

/// A validated scenario bound to a backend: gains in, cost out. `Sync`: evaluate from many
/// threads at once.
#[derive(Debug)]
pub struct Evaluator {
    scenario: Scenario,
    backend: BackendSpec,
    profile: Arc<dyn Profile>,
    evaluations: AtomicU64,
}

impl Evaluator {
    /// Validates `scenario` (every field, and that its profile can be built).
    pub fn new(scenario: Scenario, backend: BackendSpec) -> Result<Self> {
        scenario.validate()?;
        let profile = Arc::from(scenario.build_profile()?);
        Ok(Evaluator {
            scenario,
            backend,
            profile,
            evaluations: AtomicU64::new(0),
        })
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

    /// One closed-loop run with the first noise seed.
    pub fn run(&self, gains: &Gains, record: bool) -> Result<Run> {
        self.run_seed(gains, self.scenario.sensor.seed, record)
    }

    /// One closed-loop run with noise seed `seed`.
    pub fn run_seed(&self, gains: &Gains, seed: u64, record: bool) -> Result<Run> {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let s = &self.scenario;
        match &self.backend {
            BackendSpec::Native => {
                let mut b = NativeBackend::with_profile(s, Arc::clone(&self.profile));
                simulate_seed(&mut b, s, gains, seed, record)
            }
            BackendSpec::Fmu(set) => crate::fmu::with_thread_backend(set, |b| simulate_seed(b, s, gains, seed, record)),
        }
    }

    /// The runs over every noise seed, scored: the mean cost, the aggregated metrics; the
    /// first failure makes the whole evaluation fail.
    pub fn evaluate(&self, gains: &Gains) -> Evaluation {
        let mut costs = 0.0;
        let mut all = Vec::new();
        for seed in self.scenario.seeds() {
            match self.run_seed(gains, seed, false) {
                Ok(run) => {
                    costs += cost_of(&run.metrics, &self.scenario);
                    all.push(run.metrics);
                }
                Err(e) => {
                    return Evaluation {
                        gains: *gains,
                        cost: FAILED_COST,
                        metrics: None,
                        error: Some(format!("noise seed {seed}: {e}")),
                    }
                }
            }
        }
        Evaluation {
            gains: *gains,
            cost: (costs / all.len() as f64).min(FAILED_COST),
            metrics: Metrics::aggregate(&all),
            error: None,
        }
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
            effort: 0.25,
            chatter: 0.0,
            horizon: 1.0,
            steps: 1,
        }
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
