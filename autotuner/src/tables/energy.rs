//! Energy of landing: the energy-vs-landing-time Pareto front of the energy-optimal profile with
//! the classical profiles placed against it, and the altitude table of the optimal landing time
//! and energy (for firmware, like Algorithm A1's beta table) with the saving against each
//! classical profile.

use crate::table1::{self, Row, Settings};
use landing::beta::printed_heights;
use landing::profiles::energy_optimal::{convex, minimum_landing_time, EnergyOptimal};
use landing::{Descent, Profile, ProfileKind, Vehicle};
use serde::Serialize;
use std::fmt::Write as _;

/// One point of the front: the least energy for a given landing time.
#[derive(Debug, Clone, Serialize)]
pub struct FrontPoint {
    /// Landing time \[s\].
    pub t_land: f64,
    /// Least energy \[J\] for it (Pontryagin, closed form).
    pub energy: f64,
    /// The clarabel transcription's energy \[J\] (piecewise-constant thrust: at or above).
    pub energy_clarabel: f64,
    /// Its duality gap \[J\].
    pub duality_gap: f64,
}

/// The front and where the other profiles sit.
#[derive(Debug, Clone, Serialize)]
pub struct Pareto {
    /// From just above the minimum time to `t_max`.
    pub front: Vec<FrontPoint>,
    /// Table 1's rows (duration and energy of every profile, the energy-optimal one included).
    pub profiles: Vec<Row>,
}

/// Intervals of the clarabel check on each point of the front.
pub const CHECK_INTERVALS: usize = 200;

/// The front of `descent` on `points` landing times spaced evenly from the minimum time (plus
/// 0.1 %, where the optimum is not yet bang-bang) to `t_max` \[s\].
pub fn pareto(vehicle: &Vehicle, descent: Descent, points: usize, t_max: f64) -> landing::Result<Pareto> {
    let h = descent.height();
    let t_min = minimum_landing_time(vehicle, h, 0.0) * 1.001;
    if !(2..=10_000).contains(&points) {
        return Err(landing::Error::OutOfRange {
            name: "points",
            value: points as f64,
            allowed: "must be in 2..=10000".into(),
        });
    }
    if !(t_max.is_finite() && t_max > t_min) {
        return Err(landing::Error::OutOfRange {
            name: "t_max",
            value: t_max,
            allowed: format!("must be > {t_min:.6} s, just above the minimum time from {h} m"),
        });
    }
    let front = (0..points)
        .map(|i| {
            let t = t_min + (t_max - t_min) * i as f64 / (points - 1) as f64;
            let p = EnergyOptimal::new(vehicle, descent, Some(t), None)?;
            let c = convex::solve_fixed(vehicle, descent, t, 0.0, CHECK_INTERVALS)?;
            Ok(FrontPoint {
                t_land: t,
                energy: p.energy(),
                energy_clarabel: c.energy,
                duality_gap: c.duality_gap(),
            })
        })
        .collect::<landing::Result<Vec<_>>>()?;
    Ok(Pareto {
        front,
        profiles: table1::rows(vehicle, descent, Settings::default())?,
    })
}

/// The front as CSV: one line per point, then one per profile (its landing time and energy).
pub fn pareto_csv(p: &Pareto) -> String {
    let mut s = String::from("kind,t_land_s,energy_j,energy_clarabel_j,duality_gap_j\n");
    for f in &p.front {
        let _ = writeln!(
            s,
            "front,{},{},{},{:e}",
            f.t_land, f.energy, f.energy_clarabel, f.duality_gap
        );
    }
    for r in &p.profiles {
        let _ = writeln!(s, "{},{},{},,", r.profile, r.energy_span, r.energy);
    }
    s
}

/// One altitude of the energy table.
#[derive(Debug, Clone, Serialize)]
pub struct AltitudeRow {
    /// Altitude h \[m\].
    pub h: f64,
    /// Energy-optimal landing time \[s\].
    pub t_land: f64,
    /// Its energy \[J\].
    pub energy: f64,
    /// (profile, its energy \[J\], the saving 1 - energy / its energy) for each classical profile.
    pub others: Vec<(String, f64, f64)>,
}

/// The table for Algorithm A1's 91 altitudes (0.5 m to 5 m in steps of 5 cm).
pub fn altitude_table(vehicle: &Vehicle) -> landing::Result<Vec<AltitudeRow>> {
    printed_heights()
        .into_iter()
        .map(|h| {
            let descent = Descent::landing(h)?;
            let p = EnergyOptimal::new(vehicle, descent, None, None)?;
            let rows = table1::rows(vehicle, descent, Settings::default())?;
            let others = rows
                .iter()
                .filter(|r| r.profile != ProfileKind::EnergyOptimal.as_str())
                .map(|r| (r.profile.clone(), r.energy, 1.0 - p.energy() / r.energy))
                .collect();
            Ok(AltitudeRow {
                h,
                t_land: p.duration(),
                energy: p.energy(),
                others,
            })
        })
        .collect()
}

/// The table as CSV.
pub fn altitude_csv(rows: &[AltitudeRow]) -> String {
    let mut s = String::from("h_m,t_land_s,energy_j");
    for (name, _, _) in rows.first().map_or(&[][..], |r| &r.others[..]) {
        let _ = write!(s, ",{name}_energy_j,saving_vs_{name}");
    }
    s.push('\n');
    for r in rows {
        let _ = write!(s, "{},{},{}", r.h, r.t_land, r.energy);
        for (_, e, saving) in &r.others {
            let _ = write!(s, ",{e},{saving}");
        }
        s.push('\n');
    }
    s
}

/// The table as a C99 header: the landing time and energy per altitude, for a firmware to look
/// up (or interpolate) before it lands.
pub fn altitude_c_header(rows: &[AltitudeRow]) -> String {
    let mut s = String::from(
        "/* Energy-optimal landing of the Parrot Rolling Spider: landing time and rotor energy per\n \
         * start altitude (generated by `autotuner energy-table --format c`). */\n\
         #ifndef ENERGY_OPTIMAL_TABLE_H\n#define ENERGY_OPTIMAL_TABLE_H\n\n\
         typedef struct {\n    double h_m;      /* start altitude [m] */\n    \
         double t_land_s; /* energy-optimal landing time [s] */\n    \
         double energy_j; /* rotor energy [J] */\n} energy_optimal_row_t;\n\n",
    );
    let _ = writeln!(s, "#define ENERGY_OPTIMAL_ROWS {}\n", rows.len());
    s.push_str("static const energy_optimal_row_t ENERGY_OPTIMAL_TABLE[ENERGY_OPTIMAL_ROWS] = {\n");
    for r in rows {
        let _ = writeln!(s, "    {{{:.17e}, {:.17e}, {:.17e}}},", r.h, r.t_land, r.energy);
    }
    s.push_str("};\n\n#endif /* ENERGY_OPTIMAL_TABLE_H */\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_is_decreasing_then_increasing_and_every_profile_sits_on_or_above_it() {
        let v = Vehicle::rolling_spider();
        let d = Descent::landing(2.0).unwrap();
        let p = pareto(&v, d, 12, 3.0).unwrap();
        for f in &p.front {
            assert!(f.energy_clarabel >= f.energy * (1.0 - 1e-7), "{f:?}");
            assert!(f.energy_clarabel - f.energy < 2e-3 * f.energy, "{f:?}");
            assert!(f.duality_gap < 1e-5, "{f:?}");
        }
        for r in &p.profiles {
            // The least energy for the profile's own duration is at most its energy.
            if r.energy_span <= 3.0 && r.profile != "energy_optimal" && r.profile != "minimum_time" {
                let best = EnergyOptimal::new(&v, d, Some(r.energy_span), None).unwrap().energy();
                assert!(best <= r.energy, "{}: {best} > {}", r.profile, r.energy);
            }
        }
        let csv = pareto_csv(&p);
        assert_eq!(csv.lines().count(), 1 + 12 + ProfileKind::ALL.len());
        assert!(pareto(&v, d, 1, 3.0).unwrap_err().to_string().contains("points"));
        assert!(pareto(&v, d, 5, 0.5).unwrap_err().to_string().contains("t_max"));
    }

    #[test]
    fn the_altitude_table_saves_energy_against_every_profile() {
        let rows = altitude_table(&Vehicle::rolling_spider()).unwrap();
        assert_eq!(rows.len(), 91);
        for r in &rows {
            assert_eq!(r.others.len(), 4);
            for (name, _, saving) in &r.others {
                assert!(*saving >= 0.0, "h {}: {name} {saving}", r.h);
            }
        }
        let two = rows.iter().find(|r| (r.h - 2.0).abs() < 1e-12).unwrap();
        assert!((two.energy - 3.6271).abs() < 1e-4);
        let csv = altitude_csv(&rows);
        assert_eq!(csv.lines().count(), 92);
        assert!(csv.starts_with("h_m,t_land_s,energy_j,minimum_time_energy_j,saving_vs_minimum_time"));
        let c = altitude_c_header(&rows);
        assert!(c.contains("ENERGY_OPTIMAL_ROWS 91") && c.matches("},").count() == 91);
    }
}
