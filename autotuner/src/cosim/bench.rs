//! Measurements for the CLI's `bench`: closed-loop evaluations per second on one thread (native
//! or FMU backend), and the wall time of a tuning run on 1..N rayon threads (with a check that
//! every thread count found the same gains).
//!
//! The one-thread figures are given in wall time and, where the OS tells it (Linux), in the
//! thread's own CPU time: on a shared machine the wall time also counts the time the thread
//! waited for a core, the CPU time only what it ran.

use crate::error::{Error, Result};
use crate::fmu::FmuBackend;
use crate::objective::Evaluator;
use crate::scenario::Scenario;
use crate::sim::Backend;
use crate::tune::{tune, TuneOptions};
use landing::control::Gains;
use serde::Serialize;
use std::fmt::Write as _;
use std::time::Instant;

/// The CPU time this thread has run \[s\], from `/proc/thread-self/schedstat` (Linux); None where
/// that is not available.
pub fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// The start of a timed section: wall clock and this thread's CPU time.
struct Stopwatch {
    wall: Instant,
    cpu: Option<f64>,
}

impl Stopwatch {
    fn start() -> Self {
        Stopwatch {
            wall: Instant::now(),
            cpu: thread_cpu_seconds(),
        }
    }

    /// Wall and CPU seconds since the start.
    fn read(&self) -> (f64, Option<f64>) {
        let wall = self.wall.elapsed().as_secs_f64();
        let cpu = self.cpu.zip(thread_cpu_seconds()).map(|(a, b)| b - a);
        (wall, cpu)
    }
}

/// Evaluations per second of one backend.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalBench {
    /// `native` or `fmu`.
    pub backend: String,
    /// Closed-loop runs timed.
    pub evaluations: u64,
    /// Controller periods per run.
    pub steps_per_run: usize,
    /// Wall time \[s\].
    pub seconds: f64,
    /// Runs per second (wall time).
    pub per_second: f64,
    /// This thread's CPU time over the runs \[s\] (None where the OS does not tell).
    pub cpu_seconds: Option<f64>,
    /// Runs per second of CPU time.
    pub per_cpu_second: Option<f64>,
}

/// Runs `gains` repeatedly on the calling thread for at least `min_seconds` (and at least 3
/// runs, at most `max_runs`). The first run (instantiation, profile set-up) is not timed.
pub fn bench_evaluations(ev: &Evaluator, gains: &Gains, min_seconds: f64, max_runs: u64) -> Result<EvalBench> {
    if !(min_seconds.is_finite() && min_seconds >= 0.0) {
        return Err(Error::invalid("min_seconds", min_seconds, "must be finite and >= 0 s"));
    }
    if max_runs < 3 {
        return Err(Error::invalid("max_runs", max_runs, "must be >= 3"));
    }
    let first = ev.run(gains, false)?;
    let clock = Stopwatch::start();
    let mut n = 0u64;
    while n < 3 || (clock.wall.elapsed().as_secs_f64() < min_seconds && n < max_runs) {
        ev.run(gains, false)?;
        n += 1;
    }
    let (secs, cpu) = clock.read();
    Ok(EvalBench {
        backend: ev.backend_info().kind,
        evaluations: n,
        steps_per_run: first.metrics.steps,
        seconds: secs,
        per_second: n as f64 / secs.max(1e-12),
        cpu_seconds: cpu,
        per_cpu_second: cpu.map(|c| n as f64 / c.max(1e-12)),
    })
}

/// One tuning run on a pool of `threads`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThreadBench {
    /// Rayon threads.
    pub threads: usize,
    /// Wall time \[s\].
    pub seconds: f64,
    /// Closed-loop runs.
    pub evaluations: u64,
    /// The gains found.
    pub gains: Gains,
    /// Their cost.
    pub cost: f64,
}

/// Tunes with `opts` once per entry of `threads` (each on its own rayon pool). Also returns
/// whether every run found bit-identical gains.
pub fn bench_tune_threads(ev: &Evaluator, opts: &TuneOptions, threads: &[usize]) -> Result<(Vec<ThreadBench>, bool)> {
    let mut out = Vec::with_capacity(threads.len());
    for &n in threads {
        if !(1..=1024).contains(&n) {
            return Err(Error::invalid("threads", n, "must be in [1, 1024]"));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Error::Solver(format!("thread pool of {n}: {e}")))?;
        let t0 = Instant::now();
        let r = pool.install(|| tune(ev, opts))?;
        out.push(ThreadBench {
            threads: n,
            seconds: t0.elapsed().as_secs_f64(),
            evaluations: r.evaluations,
            gains: r.gains,
            cost: r.evaluation.cost,
        });
    }
    let same = out.windows(2).all(|w| {
        w[0].gains.kp.to_bits() == w[1].gains.kp.to_bits()
            && w[0].gains.kd.to_bits() == w[1].gains.kd.to_bits()
            && w[0].gains.ki.to_bits() == w[1].gains.ki.to_bits()
    });
    Ok((out, same))
}

/// Nanoseconds per plant step (or per call, [`bench_empty_calls`]), in wall time and in this
/// thread's CPU time (None where the OS does not tell).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepBench {
    /// Wall time per step \[ns\].
    pub ns_per_step: f64,
    /// CPU time per step \[ns\].
    pub cpu_ns_per_step: Option<f64>,
}

/// The time per plant step on `backend` as the loop makes it every period: set the thrust
/// input, step, read z, vz and az (for the FMU backend: fmi2SetReal/fmi3SetFloat64 + doStep +
/// one get, through the C API; natively `landing::Plant::step`, which computes every output).
/// The plant hovers at the scenario's h_start (hover thrust) for `steps` periods.
pub fn bench_plant_steps(backend: &mut dyn Backend, scenario: &Scenario, steps: usize) -> Result<StepBench> {
    if steps == 0 {
        return Err(Error::invalid("steps", steps, "must be >= 1"));
    }
    backend.start(scenario, &Gains::pd(0.0, 0.0), scenario.sensor.seed)?;
    let u = scenario.vehicle.hover_thrust();
    let dt = scenario.dt;
    let clock = Stopwatch::start();
    let mut t = 0.0;
    for _ in 0..steps {
        std::hint::black_box(backend.step_plant(t, dt, std::hint::black_box(u))?);
        t += dt;
    }
    let (wall, cpu) = clock.read();
    let per_step = |s: f64| s * 1e9 / steps as f64;
    Ok(StepBench {
        ns_per_step: per_step(wall),
        cpu_ns_per_step: cpu.map(per_step),
    })
}

/// The time per C call that does no work ([`FmuBackend::empty_call`]) on an initialised
/// backend: the floor under every call of the loop (`calls` of them, in [`StepBench`]'s
/// per-step fields).
pub fn bench_empty_calls(backend: &mut FmuBackend, scenario: &Scenario, calls: usize) -> Result<StepBench> {
    if calls == 0 {
        return Err(Error::invalid("calls", calls, "must be >= 1"));
    }
    backend.start(scenario, &Gains::pd(0.0, 0.0), scenario.sensor.seed)?;
    let clock = Stopwatch::start();
    for _ in 0..calls {
        backend.empty_call()?;
    }
    let (wall, cpu) = clock.read();
    let per_call = |s: f64| s * 1e9 / calls as f64;
    Ok(StepBench {
        ns_per_step: per_call(wall),
        cpu_ns_per_step: cpu.map(per_call),
    })
}

/// A text report of the measurements.
pub fn format_report(evals: &[EvalBench], threads: &[ThreadBench], same: bool) -> String {
    let mut s = String::from("closed-loop evaluations (one thread)\n");
    let _ = writeln!(
        s,
        "{:>16} {:>8} {:>8} {:>10} {:>12} {:>12}",
        "backend", "runs", "steps", "seconds", "runs/s", "runs/cpu-s"
    );
    for e in evals {
        let _ = writeln!(
            s,
            "{:>16} {:>8} {:>8} {:>10.3} {:>12.1} {:>12}",
            e.backend,
            e.evaluations,
            e.steps_per_run,
            e.seconds,
            e.per_second,
            e.per_cpu_second.map_or("-".to_string(), |r| format!("{r:.1}"))
        );
    }
    if !threads.is_empty() {
        s.push_str("\ntuning wall time\n");
        let _ = writeln!(s, "{:>8} {:>10} {:>8} {:>10}", "threads", "seconds", "runs", "speed-up");
        let base = threads[0].seconds;
        for t in threads {
            let _ = writeln!(
                s,
                "{:>8} {:>10.3} {:>8} {:>10.2}",
                t.threads,
                t.seconds,
                t.evaluations,
                base / t.seconds.max(1e-12)
            );
        }
        let _ = writeln!(
            s,
            "same gains on every thread count: {}",
            if same { "yes" } else { "NO" }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;
    use landing::ProfileKind;

    #[test]
    fn benches_run_and_agree() {
        let ev = Evaluator::native(Scenario::paper(ProfileKind::MinimumEnergy)).expect("scenario");
        let b = bench_evaluations(&ev, &Gains::pd(6.467, 0.376), 0.0, 10).expect("bench");
        assert!(b.evaluations >= 3 && b.per_second > 0.0 && b.steps_per_run > 100);
        let opts = TuneOptions {
            starts: 2,
            max_iters: 10,
            ..TuneOptions::default()
        };
        let (rows, same) = bench_tune_threads(&ev, &opts, &[1, 2]).expect("threads");
        assert_eq!(rows.len(), 2);
        assert!(same);
        let text = format_report(&[b], &rows, same);
        assert!(text.contains("native") && text.contains("same gains on every thread count: yes"));
        assert!(bench_tune_threads(&ev, &opts, &[0]).is_err());
        assert!(bench_evaluations(&ev, &Gains::pd(1.0, 1.0), f64::NAN, 10).is_err());
    }
}
