//! The beta table of Algorithm A1 beside the closed-form edge it converges to.

use landing::beta::{algorithm_a1, BetaTable, Family, Grid};
use landing::Vehicle;
use serde::Serialize;
use std::fmt::Write as _;

/// One altitude of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Altitude \[m\].
    pub h: f64,
    /// A1's pick.
    pub beta_a1: Option<f64>,
    /// Its index in the beta grid.
    pub index: Option<usize>,
    /// The closed-form edge.
    pub beta_closed_form: f64,
}

/// Runs A1 on the printed grid at sampling period `ts` and pairs it with the closed form.
pub fn rows(vehicle: &Vehicle, family: Family, ts: f64) -> landing::Result<Vec<Row>> {
    let grid = Grid::printed(family, ts)?;
    let a1 = algorithm_a1(vehicle, family, &grid)?;
    let closed = BetaTable::closed_form(vehicle, family, &grid.heights)?;
    Ok(a1
        .picks
        .iter()
        .zip(&closed.picks)
        .map(|(a, c)| Row {
            h: a.h,
            beta_a1: a.beta,
            index: a.index,
            beta_closed_form: c.beta.unwrap_or(f64::NAN),
        })
        .collect())
}

/// CSV with a header line.
pub fn format_csv(rows: &[Row]) -> String {
    let mut s = String::from("h_m,beta_a1,index,beta_closed_form,relative_difference\n");
    for r in rows {
        let (b, i, d) = match (r.beta_a1, r.index) {
            (Some(b), Some(i)) => (
                format!("{b:e}"),
                i.to_string(),
                format!("{:e}", (b - r.beta_closed_form) / r.beta_closed_form),
            ),
            _ => (String::new(), String::new(), String::new()),
        };
        let _ = writeln!(s, "{:.2},{b},{i},{:e},{d}", r.h, r.beta_closed_form);
    }
    s
}

/// Aligned text.
pub fn format_text(rows: &[Row], family: Family) -> String {
    let mut s = format!(
        "Algorithm A1 ({}) on the printed grid vs the closed-form edge\n{:>6} {:>14} {:>6} {:>14} {:>11}\n",
        family.as_str(),
        "h [m]",
        "beta (A1)",
        "index",
        "beta (closed)",
        "rel diff"
    );
    for r in rows {
        match (r.beta_a1, r.index) {
            (Some(b), Some(i)) => {
                let _ = writeln!(
                    s,
                    "{:>6.2} {:>14.6e} {:>6} {:>14.6e} {:>11.2e}",
                    r.h,
                    b,
                    i,
                    r.beta_closed_form,
                    (b - r.beta_closed_form) / r.beta_closed_form
                );
            }
            _ => {
                let _ = writeln!(
                    s,
                    "{:>6.2} {:>14} {:>6} {:>14.6e} {:>11}",
                    r.h, "none feasible", "-", r.beta_closed_form, "-"
                );
            }
        }
    }
    s
}
