//! A gain schedule over the start altitude, for an onboard lookup (as Algorithm A1/A2 tabulate
//! beta over altitude): each profile tuned at a grid of start altitudes, gains linearly
//! interpolated in between, and a check of the interpolation at the midpoints against gains
//! tuned there.
//!
//! The C99 header ([`to_c_header`]) carries the tables and `autotuner_schedule_lookup`, which
//! clamps the altitude to the table and interpolates exactly as [`Schedule::lookup`] does (the
//! same operations in the same order, so the two agree to the last bit on IEEE doubles).

use crate::error::{Error, Result};
use crate::objective::Evaluator;
use crate::scenario::Scenario;
use crate::tune::{tune, TuneOptions};
use landing::control::Gains;
use landing::ProfileKind;
use serde::Serialize;
use std::fmt::Write as _;

/// One grid point: the start altitude and the gains tuned there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point {
    /// Start altitude \[m\].
    pub h_start: f64,
    /// The gains tuned there.
    pub gains: Gains,
    /// Their cost.
    pub cost: f64,
}

/// The interpolation checked at a midpoint between two grid points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MidpointCheck {
    /// Start altitude \[m\].
    pub h_start: f64,
    /// The interpolated gains.
    pub interpolated: Gains,
    /// Their cost there.
    pub interpolated_cost: f64,
    /// Gains tuned there.
    pub tuned: Gains,
    /// Their cost.
    pub tuned_cost: f64,
    /// interpolated_cost / tuned_cost - 1 (0: as good as tuning there; below 0: the optimiser
    /// found worse gains there than the interpolation).
    pub loss: f64,
}

/// One profile's schedule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Schedule {
    /// The profile.
    #[serde(serialize_with = "ser_kind")]
    pub profile: ProfileKind,
    /// The grid, by increasing altitude.
    pub points: Vec<Point>,
    /// The midpoint checks.
    pub checks: Vec<MidpointCheck>,
}

fn ser_kind<S: serde::Serializer>(k: &ProfileKind, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(k.as_str())
}

/// Linear interpolation of one gain between two points, written as the C lookup writes it.
fn lerp(a: f64, b: f64, w: f64) -> f64 {
    a + w * (b - a)
}

impl Schedule {
    /// The gains at start altitude `h` \[m\]: linear between grid points, the end points' gains
    /// outside the grid.
    ///
    /// # Panics
    /// If the schedule has no points ([`build`] always gives two or more).
    pub fn lookup(&self, h: f64) -> Gains {
        let p = &self.points;
        let last = p.len() - 1;
        // NaN and everything at or below the first altitude hold the first point (as the C
        // lookup's `!(h > t[0].h_start)`).
        if h.is_nan() || h <= p[0].h_start {
            return p[0].gains;
        }
        if h >= p[last].h_start {
            return p[last].gains;
        }
        let mut i = 0;
        while h >= p[i + 1].h_start {
            i += 1;
        }
        let (a, b) = (&p[i], &p[i + 1]);
        let w = (h - a.h_start) / (b.h_start - a.h_start);
        Gains {
            kp: lerp(a.gains.kp, b.gains.kp, w),
            ki: lerp(a.gains.ki, b.gains.ki, w),
            kd: lerp(a.gains.kd, b.gains.kd, w),
        }
    }

    /// The worst midpoint loss.
    pub fn worst_loss(&self) -> f64 {
        self.checks.iter().map(|c| c.loss).fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The start altitudes `lo, lo + step, ..., hi` \[m\] (hi included when on the grid).
pub fn altitudes(lo: f64, hi: f64, step: f64) -> Result<Vec<f64>> {
    if !(step.is_finite() && step > 0.0) {
        return Err(Error::invalid("alt_step", step, "must be finite and > 0 m"));
    }
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(Error::invalid(
            "altitudes",
            format!("{lo}..{hi} step {step}"),
            "need finite lo < hi",
        ));
    }
    let n = ((hi - lo) / step + 1e-9).floor() as usize + 1;
    if !(2..=200).contains(&n) {
        return Err(Error::invalid("altitudes", n, "the grid must have 2 to 200 points"));
    }
    Ok((0..n).map(|i| lo + step * i as f64).collect())
}

/// Tunes `kind` at every altitude of `grid` and at the midpoints, with evaluators made by
/// `make` (nominal or robust) from `base` with `h_start` replaced.
pub fn build(
    base: &Scenario,
    kind: ProfileKind,
    grid: &[f64],
    opts: &TuneOptions,
    make: &dyn Fn(Scenario) -> Result<Evaluator>,
) -> Result<Schedule> {
    let at = |h: f64| -> Result<Evaluator> {
        make(Scenario {
            profile: kind,
            h_start: h,
            ..base.clone()
        })
    };
    let mut points = Vec::with_capacity(grid.len());
    for &h in grid {
        let r = tune(&at(h)?, opts)?;
        points.push(Point {
            h_start: h,
            gains: r.gains,
            cost: r.evaluation.cost,
        });
    }
    let mut schedule = Schedule {
        profile: kind,
        points,
        checks: Vec::new(),
    };
    for w in grid.windows(2) {
        let h = 0.5 * (w[0] + w[1]);
        let ev = at(h)?;
        let interpolated = schedule.lookup(h);
        let interpolated_cost = ev.cost(&interpolated);
        let tuned = tune(&ev, opts)?;
        let tuned_cost = tuned.evaluation.cost;
        schedule.checks.push(MidpointCheck {
            h_start: h,
            interpolated,
            interpolated_cost,
            tuned: tuned.gains,
            tuned_cost,
            loss: interpolated_cost / tuned_cost - 1.0,
        });
    }
    Ok(schedule)
}

/// `schedule.csv`: one row per grid point.
pub fn to_csv(schedules: &[Schedule]) -> String {
    let mut s = String::from("profile,h_start_m,kp_n_per_m,ki_n_per_m_s,kd_n_s_per_m,cost\n");
    for sc in schedules {
        for p in &sc.points {
            let _ = writeln!(
                s,
                "{},{:?},{:?},{:?},{:?},{:?}",
                sc.profile, p.h_start, p.gains.kp, p.gains.ki, p.gains.kd, p.cost
            );
        }
    }
    s
}

/// `gains_schedule.h`: the tables and the interpolating lookup, C99.
pub fn to_c_header(schedules: &[Schedule], tool: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "/* Altitude-controller gain schedule over the start altitude (eq 60 gains, thrust in N).\n \
         * Generated by {tool}. Do not edit.\n \
         * autotuner_schedule_lookup(table, n, h) interpolates linearly in h and holds the end\n \
         * points' gains outside the table. */"
    );
    s.push_str("#ifndef AUTOTUNER_GAINS_SCHEDULE_H\n#define AUTOTUNER_GAINS_SCHEDULE_H\n\n");
    s.push_str("typedef struct {\n    double h_start; /* start altitude [m] */\n");
    s.push_str("    double kp;      /* [N/m] */\n    double ki;      /* [N/(m s)] */\n");
    s.push_str("    double kd;      /* [N s/m] */\n} autotuner_schedule_point_t;\n\n");
    for sc in schedules {
        let name = sc.profile.as_str().to_ascii_uppercase();
        let _ = writeln!(
            s,
            "#define AUTOTUNER_SCHEDULE_{name}_N {}\nstatic const autotuner_schedule_point_t AUTOTUNER_SCHEDULE_{name}[{}] = {{",
            sc.points.len(),
            sc.points.len()
        );
        for p in &sc.points {
            let _ = writeln!(
                s,
                "    {{ {:?}, {:?}, {:?}, {:?} }},",
                p.h_start, p.gains.kp, p.gains.ki, p.gains.kd
            );
        }
        s.push_str("};\n\n");
    }
    s.push_str(
        "static inline double autotuner_schedule_lerp(double a, double b, double w) { return a + w * (b - a); }\n\n\
         /* The gains at start altitude h [m] from a table of n >= 1 points by increasing h_start. */\n\
         static inline autotuner_schedule_point_t autotuner_schedule_lookup(const autotuner_schedule_point_t *t, int n, double h)\n\
         {\n\
         \x20   autotuner_schedule_point_t g;\n\
         \x20   int i = 0;\n\
         \x20   double w;\n\
         \x20   if (!(h > t[0].h_start)) return t[0];\n\
         \x20   if (h >= t[n - 1].h_start) return t[n - 1];\n\
         \x20   while (h >= t[i + 1].h_start) i++;\n\
         \x20   w = (h - t[i].h_start) / (t[i + 1].h_start - t[i].h_start);\n\
         \x20   g.h_start = h;\n\
         \x20   g.kp = autotuner_schedule_lerp(t[i].kp, t[i + 1].kp, w);\n\
         \x20   g.ki = autotuner_schedule_lerp(t[i].ki, t[i + 1].ki, w);\n\
         \x20   g.kd = autotuner_schedule_lerp(t[i].kd, t[i + 1].kd, w);\n\
         \x20   return g;\n\
         }\n\n#endif\n",
    );
    s
}

/// The text report: the grid and the midpoint checks.
pub fn format_report(schedules: &[Schedule]) -> String {
    let mut s = String::new();
    for sc in schedules {
        let _ = writeln!(s, "{}: gains over the start altitude", sc.profile);
        let _ = writeln!(s, "{:>9} {:>8} {:>8} {:>8} {:>11}", "h [m]", "Kp", "Kd", "Ki", "cost");
        for p in &sc.points {
            let _ = writeln!(
                s,
                "{:>9.3} {:>8.3} {:>8.3} {:>8.3} {:>11.4e}",
                p.h_start, p.gains.kp, p.gains.kd, p.gains.ki, p.cost
            );
        }
        let _ = writeln!(s, "  midpoints: interpolated vs tuned there");
        for c in &sc.checks {
            let _ = writeln!(
                s,
                "{:>9.3}  interpolated ({:.3}, {:.3}) {:.4e}   tuned ({:.3}, {:.3}) {:.4e}   loss {:+.1} %",
                c.h_start,
                c.interpolated.kp,
                c.interpolated.kd,
                c.interpolated_cost,
                c.tuned.kp,
                c.tuned.kd,
                c.tuned_cost,
                100.0 * c.loss
            );
        }
        let _ = writeln!(s, "  worst loss {:+.1} %\n", 100.0 * sc.worst_loss());
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule() -> Schedule {
        let p = |h: f64, kp: f64, kd: f64| Point {
            h_start: h,
            gains: Gains { kp, ki: 0.01, kd },
            cost: 1.0,
        };
        Schedule {
            profile: ProfileKind::MinimumEnergy,
            points: vec![p(1.0, 2.0, 0.5), p(2.0, 4.0, 0.3), p(3.0, 3.0, 0.4)],
            checks: Vec::new(),
        }
    }

    #[test]
    fn lookup_interpolates_and_holds_the_ends() {
        let s = schedule();
        assert_eq!(s.lookup(0.2).kp, 2.0);
        assert_eq!(s.lookup(1.0).kp, 2.0);
        assert!((s.lookup(1.5).kp - 3.0).abs() < 1e-15);
        assert!((s.lookup(2.25).kd - 0.325).abs() < 1e-15);
        assert_eq!(s.lookup(2.0).kp, 4.0);
        assert_eq!(s.lookup(9.0).kp, 3.0);
        assert_eq!(s.lookup(f64::NAN).kp, 2.0, "NaN holds the first point");
    }

    #[test]
    fn altitude_grid() {
        assert_eq!(altitudes(1.0, 5.0, 1.0).expect("grid"), vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(altitudes(1.0, 2.0, 0.3).expect("grid").len(), 4);
        assert!(altitudes(2.0, 1.0, 0.5).is_err());
        assert!(altitudes(1.0, 2.0, 0.0).is_err());
        assert!(altitudes(1.0, 1e9, 1e-3).is_err());
    }
}
