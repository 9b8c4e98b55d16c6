//! Table 1 of the paper recomputed: for each profile the landing time to z < 0.01 m, the
//! minimal altitude, the duration and the energy of flying it through `landing::plant`, beside
//! the paper's values.

use landing::metrics::{landing_time, minimal_altitude, open_loop_energy, LANDING_THRESHOLD};
use landing::{build, Descent, ProfileKind, ProfileOptions, Vehicle};
use serde::Serialize;
use std::fmt::Write as _;

/// Table 1 as printed: (landing time to z < 0.01 m \[s\], minimal altitude \[m\]). The paper's
/// velocity-penalized row comes from eq 58 as printed.
pub fn paper_value(kind: ProfileKind) -> Option<(f64, f64)> {
    match kind {
        ProfileKind::MinimumTime => Some((0.871, 4.4409e-17)),
        ProfileKind::MinimumEnergy => Some((1.768, 5.4839e-9)),
        ProfileKind::VelocityPenalizedPaper => Some((3.317, 2.5135e-3)),
        ProfileKind::VelocityPenalized | ProfileKind::EnergyOptimal => None,
    }
}

/// How Table 1 is computed.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Settings {
    /// Sampling period of the minimal altitude \[s\].
    pub ts: f64,
    /// Window of the minimal altitude \[s\] (the paper's plots span 4 s).
    pub window: f64,
    /// Step of the open-loop plant run for the energy \[s\].
    pub energy_dt: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            ts: 1e-3,
            window: 4.0,
            energy_dt: 1e-4,
        }
    }
}

/// One row.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The profile.
    pub profile: String,
    /// Its beta, if it has one.
    pub beta: Option<f64>,
    /// Descent duration \[s\] (eq 58: its first zero).
    pub duration: f64,
    /// Time to z - h_end < 0.01 m \[s\].
    pub landing_time: f64,
    /// Minimal height above h_end in the window \[m\].
    pub minimal_altitude: f64,
    /// Energy \[J\] until touchdown (eq 58, which lands only at its first zero: until z < 0.01 m).
    pub energy: f64,
    /// The time \[s\] over which `energy` is counted: the duration (eq 58: the landing time).
    pub energy_span: f64,
    /// The paper's landing time \[s\].
    pub paper_landing_time: Option<f64>,
    /// The paper's minimal altitude \[m\].
    pub paper_minimal_altitude: Option<f64>,
}

/// Computes a row for every profile of [`ProfileKind::ALL`] for `descent`.
pub fn rows(vehicle: &Vehicle, descent: Descent, settings: Settings) -> landing::Result<Vec<Row>> {
    ProfileKind::ALL
        .iter()
        .map(|&kind| {
            let p = build(kind, vehicle, descent, ProfileOptions::default())?;
            let t_land = landing_time(p.as_ref(), LANDING_THRESHOLD)?;
            let span = if kind == ProfileKind::VelocityPenalizedPaper {
                t_land
            } else {
                p.duration()
            };
            let paper = paper_value(kind);
            Ok(Row {
                profile: kind.as_str().to_string(),
                beta: p.beta(),
                duration: p.duration(),
                landing_time: t_land,
                minimal_altitude: minimal_altitude(p.as_ref(), settings.ts, settings.window)?,
                energy: open_loop_energy(p.as_ref(), span, settings.energy_dt)?,
                energy_span: span,
                paper_landing_time: paper.map(|p| p.0),
                paper_minimal_altitude: paper.map(|p| p.1),
            })
        })
        .collect()
}

/// The rows as an aligned text table, with the paper's values and the differences.
pub fn format_text(rows: &[Row], descent: &Descent) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 1, recomputed: descent {} m -> {} m (Rolling Spider)",
        descent.h_start, descent.h_end
    );
    let _ = writeln!(
        s,
        "{:<25} {:>12} {:>9} {:>10} {:>10} {:>10} {:>12} {:>12} {:>9}",
        "profile", "beta", "duration", "t(z<1cm)", "paper", "diff", "min alt", "paper", "energy"
    );
    let _ = writeln!(
        s,
        "{:<25} {:>12} {:>9} {:>10} {:>10} {:>10} {:>12} {:>12} {:>9}",
        "", "", "[s]", "[s]", "[s]", "[ms]", "[m]", "[m]", "[J]"
    );
    for r in rows {
        let beta = r.beta.map_or("-".to_string(), |b| format!("{b:.5e}"));
        let (paper_t, diff) = match r.paper_landing_time {
            Some(p) => (format!("{p:.3}"), format!("{:+.1}", (r.landing_time - p) * 1e3)),
            None => ("-".into(), "-".into()),
        };
        let paper_min = r.paper_minimal_altitude.map_or("-".to_string(), |m| format!("{m:.4e}"));
        let _ = writeln!(
            s,
            "{:<25} {:>12} {:>9.4} {:>10.6} {:>10} {:>10} {:>12.4e} {:>12} {:>9.3}",
            r.profile, beta, r.duration, r.landing_time, paper_t, diff, r.minimal_altitude, paper_min, r.energy
        );
    }
    s.push_str(
        "\nThe paper's velocity-penalized row was computed from eq 58 as printed (velocity_penalized_paper);\n\
         velocity_penalized is the corrected finite-horizon optimum, which the paper does not tabulate.\n\
         energy_optimal minimises the rotor energy itself (the paper's minimum_energy minimises the integral of u^2).\n\
         Energy: rotor power through landing::plant until touchdown (eq 58: until z < 0.01 m).\n",
    );
    s
}
