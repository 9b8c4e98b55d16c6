//! Scenario sets for robust tuning: the nominal scenario with its plant and sensing chain drawn
//! from ranges (a payload, a sagging battery, slower motors, noisier sensors), each draw with
//! its own noise seed.
//!
//! What varies, and what stays: the controller and the reference keep the *nominal* vehicle
//! (the drone does not know its payload or battery state), while the plant gets
//!
//! - mass `m (1 + d_m)` (a payload, default d_m in [-0.1, 0.1]),
//! - `omega_max (1 + d_w)` (battery sag: the same command spins the rotors slower, default d_w in
//!   [-0.15, 0], i.e. up to 28 % less thrust),
//! - motor time constant `tau_motor` \[s\] (default [0, 0.03]: the Simulink model's static map up
//!   to a 30 ms lag),
//!
//! and the sensing chain gets sonar noise \[m\] (default [0.01, 0.03]) and accelerometer noise
//! [m/s^2] (default [0.2, 0.35]) around the defaults of [`landing::SensorConfig`].
//!
//! Draws are a Latin hypercube (every range cut into `samples` strata, each stratum used once,
//! seeded) or a full grid (`samples` levels per varying range, ends included). Draw `i` gets the
//! noise seed `noise_seed + i`. The ranges can come from flags or from a TOML or JSON file with
//! the same names (`mass = [-0.1, 0.1]`, ...; see [`Ranges`]).

use crate::error::{Error, Result};
use crate::objective::RunSpec;
use crate::scenario::Scenario;
use landing::Vehicle;
use rand::rngs::StdRng;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// The ranges drawn from (each `[lo, hi]`, lo <= hi; lo = hi fixes a value).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ranges {
    /// Relative change of the plant's mass (+0.1 = a 10 % payload), in [-0.5, 1].
    pub mass: [f64; 2],
    /// Relative change of the plant's omega_max (battery sag), in [-0.5, 0.5].
    pub omega_max: [f64; 2],
    /// The plant's motor time constant \[s\], in [0, 0.2].
    pub tau_motor: [f64; 2],
    /// Sonar noise standard deviation \[m\], in [0, 1].
    pub sonar_noise: [f64; 2],
    /// Accelerometer noise standard deviation per sample [m/s^2], in [0, 10].
    pub accel_noise: [f64; 2],
}

impl Default for Ranges {
    fn default() -> Self {
        Ranges {
            mass: [-0.1, 0.1],
            omega_max: [-0.15, 0.0],
            tau_motor: [0.0, 0.03],
            sonar_noise: [0.01, 0.03],
            accel_noise: [0.2, 0.35],
        }
    }
}

impl Ranges {
    fn all(&self) -> [(&'static str, [f64; 2], (f64, f64)); 5] {
        [
            ("mass", self.mass, (-0.5, 1.0)),
            ("omega_max", self.omega_max, (-0.5, 0.5)),
            ("tau_motor", self.tau_motor, (0.0, 0.2)),
            ("sonar_noise", self.sonar_noise, (0.0, 1.0)),
            ("accel_noise", self.accel_noise, (0.0, 10.0)),
        ]
    }

    /// Checks every range; the error names it and the allowed interval.
    pub fn validate(&self) -> Result<()> {
        for (name, [lo, hi], (min, max)) in self.all() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo >= min && hi <= max) {
                return Err(Error::invalid(
                    name,
                    format!("[{lo}, {hi}]"),
                    format!("must be a range [lo, hi] with {min} <= lo <= hi <= {max}"),
                ));
            }
        }
        Ok(())
    }

    /// Reads ranges from a TOML (`.toml`) or JSON (anything else) text; missing names keep
    /// their defaults, unknown names are refused.
    pub fn parse(text: &str, toml_format: bool) -> std::result::Result<Self, String> {
        let r: Ranges = if toml_format {
            toml::from_str(text).map_err(|e| e.to_string())?
        } else {
            serde_json::from_str(text).map_err(|e| e.to_string())?
        };
        r.validate().map_err(|e| e.to_string())?;
        Ok(r)
    }
}

/// How the draws are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// A seeded Latin hypercube of `samples` draws.
    #[default]
    LatinHypercube,
    /// Every combination of `samples` levels of each range that varies.
    Grid,
}

/// A set of scenarios around a nominal one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScenarioSet {
    /// The ranges.
    pub ranges: Ranges,
    /// Latin hypercube: the number of draws (1..=4096); grid: levels per varying range (2..=16).
    pub samples: usize,
    /// How the draws are placed.
    pub sampling: Sampling,
    /// Seed of the Latin hypercube.
    pub seed: u64,
    /// Noise seed of the first draw (draw i: `noise_seed + i`).
    pub noise_seed: u64,
}

impl ScenarioSet {
    /// 16 Latin-hypercube draws of the default ranges, seed 7, noise seeds 1000, 1001, ...
    pub fn default_for_tuning() -> Self {
        ScenarioSet {
            ranges: Ranges::default(),
            samples: 16,
            sampling: Sampling::LatinHypercube,
            seed: 7,
            noise_seed: 1000,
        }
    }

    /// The same kind of set drawn afresh (other hypercube and noise seeds), for validation on
    /// scenarios the tuning never saw.
    pub fn held_out(&self) -> Self {
        ScenarioSet {
            seed: self.seed.wrapping_add(1_000_003),
            noise_seed: self.noise_seed.wrapping_add(1_000_000),
            sampling: Sampling::LatinHypercube,
            samples: self.samples.max(32),
            ..*self
        }
    }

    /// The unit-cube points of the draws (one coordinate per range, in [0, 1]).
    fn points(&self) -> Result<Vec<[f64; 5]>> {
        match self.sampling {
            Sampling::LatinHypercube => {
                if !(1..=4096).contains(&self.samples) {
                    return Err(Error::invalid("samples", self.samples, "must be in [1, 4096]"));
                }
                let mut rng = StdRng::seed_from_u64(self.seed);
                Ok(crate::tune::latin_hypercube(self.samples, 5, &mut rng)
                    .into_iter()
                    .map(|p| [p[0], p[1], p[2], p[3], p[4]])
                    .collect())
            }
            Sampling::Grid => {
                if !(2..=16).contains(&self.samples) {
                    return Err(Error::invalid(
                        "samples",
                        self.samples,
                        "must be in [2, 16] levels for a grid",
                    ));
                }
                let all = self.ranges.all();
                let varying: Vec<usize> = (0..5).filter(|&i| all[i].1[0] < all[i].1[1]).collect();
                let n = self.samples;
                let total = n
                    .checked_pow(varying.len() as u32)
                    .filter(|&t| t <= 4096)
                    .ok_or_else(|| {
                        Error::invalid("samples", n, format!("{n}^{} grid points exceed 4096", varying.len()))
                    })?;
                Ok((0..total)
                    .map(|mut k| {
                        let mut p = [0.0; 5];
                        for &dim in &varying {
                            p[dim] = (k % n) as f64 / (n - 1) as f64;
                            k /= n;
                        }
                        p
                    })
                    .collect())
            }
        }
    }

    /// The corners of the plant's ranges around `nominal`: mass, omega_max and tau_motor each at
    /// one end of its range (8 runs: every combination, so each extreme alone and together),
    /// the sensors at the middle of their ranges; noise seeds `noise_seed + 500000 + i`.
    pub fn corners(&self, nominal: &Scenario) -> Result<Vec<RunSpec>> {
        self.ranges.validate()?;
        let r = &self.ranges;
        let v = nominal.vehicle;
        let mid = |[lo, hi]: [f64; 2]| 0.5 * (lo + hi);
        (0..8)
            .map(|i: usize| {
                let end = |bit: usize, [lo, hi]: [f64; 2]| if i >> bit & 1 == 1 { hi } else { lo };
                let mut s = nominal.clone();
                s.plant = Some(Vehicle {
                    mass: v.mass * (1.0 + end(0, r.mass)),
                    omega_max: v.omega_max * (1.0 + end(1, r.omega_max)),
                    tau_motor: end(2, r.tau_motor),
                    ..v
                });
                s.sensor.sonar_noise = mid(r.sonar_noise);
                s.sensor.accel_noise = mid(r.accel_noise);
                s.noise_seeds = 1;
                s.validate()?;
                Ok(RunSpec {
                    scenario: s,
                    seed: self.noise_seed.wrapping_add(500_000 + i as u64),
                })
            })
            .collect()
    }

    /// What the validation flies: the held-out draws ([`ScenarioSet::held_out`]) and the
    /// corners of the ranges.
    pub fn validation_runs(&self, nominal: &Scenario) -> Result<Vec<RunSpec>> {
        let mut runs = self.held_out().runs(nominal)?;
        runs.extend(self.corners(nominal)?);
        Ok(runs)
    }

    /// The runs of the set around `nominal` (whose own noise seeds are replaced by the draws').
    pub fn runs(&self, nominal: &Scenario) -> Result<Vec<RunSpec>> {
        self.ranges.validate()?;
        let at = |[lo, hi]: [f64; 2], s: f64| lo + (hi - lo) * s;
        let r = &self.ranges;
        let v = nominal.vehicle;
        self.points()?
            .into_iter()
            .enumerate()
            .map(|(i, p)| {
                let plant = Vehicle {
                    mass: v.mass * (1.0 + at(r.mass, p[0])),
                    omega_max: v.omega_max * (1.0 + at(r.omega_max, p[1])),
                    tau_motor: at(r.tau_motor, p[2]),
                    ..v
                };
                let mut s = nominal.clone();
                s.plant = Some(plant);
                s.sensor.sonar_noise = at(r.sonar_noise, p[3]);
                s.sensor.accel_noise = at(r.accel_noise, p[4]);
                s.noise_seeds = 1;
                s.validate()?;
                Ok(RunSpec {
                    scenario: s,
                    seed: self.noise_seed.wrapping_add(i as u64),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use landing::ProfileKind;

    #[test]
    fn latin_hypercube_draws_cover_every_stratum_of_every_range() {
        let set = ScenarioSet::default_for_tuning();
        let nominal = Scenario::paper(ProfileKind::MinimumEnergy);
        let runs = set.runs(&nominal).expect("runs");
        assert_eq!(runs.len(), 16);
        let m0 = nominal.vehicle.mass;
        let mut strata: Vec<usize> = runs
            .iter()
            .map(|r| {
                let d = r.scenario.plant_vehicle().mass / m0 - 1.0;
                (((d + 0.1) / 0.2) * 16.0).floor() as usize
            })
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..16).collect::<Vec<_>>());
        for r in &runs {
            let p = r.scenario.plant_vehicle();
            assert!((0.0..=0.03).contains(&p.tau_motor));
            assert!(p.omega_max <= nominal.vehicle.omega_max);
            assert!((0.01..=0.03).contains(&r.scenario.sensor.sonar_noise));
            assert_eq!(
                r.scenario.vehicle, nominal.vehicle,
                "the controller keeps the nominal vehicle"
            );
        }
        let seeds: Vec<u64> = runs.iter().map(|r| r.seed).collect();
        assert_eq!(seeds, (1000..1016).collect::<Vec<_>>());
        assert_eq!(set.runs(&nominal).expect("again"), runs, "seeded");
        let other = set.held_out().runs(&nominal).expect("held out");
        assert!(other.iter().all(|o| runs.iter().all(|r| r.seed != o.seed)));
    }

    #[test]
    fn grid_takes_every_combination_of_the_varying_ranges() {
        let set = ScenarioSet {
            ranges: Ranges {
                sonar_noise: [0.02, 0.02],
                accel_noise: [0.273, 0.273],
                ..Ranges::default()
            },
            samples: 2,
            sampling: Sampling::Grid,
            ..ScenarioSet::default_for_tuning()
        };
        let nominal = Scenario::paper(ProfileKind::MinimumTime);
        let runs = set.runs(&nominal).expect("runs");
        assert_eq!(runs.len(), 8, "2 levels of mass, omega_max, tau_motor");
        let corners: std::collections::BTreeSet<_> = runs
            .iter()
            .map(|r| {
                let p = r.scenario.plant_vehicle();
                (
                    (p.mass * 1e9).round() as i64,
                    (p.omega_max * 1e6).round() as i64,
                    (p.tau_motor * 1e9).round() as i64,
                )
            })
            .collect();
        assert_eq!(corners.len(), 8);
    }

    #[test]
    fn bad_ranges_and_files_are_refused_with_their_names() {
        let bad = Ranges {
            mass: [0.2, 0.1],
            ..Ranges::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("mass"));
        let r = Ranges::parse("mass = [-0.2, 0.2]\ntau_motor = [0.0, 0.05]\n", true).expect("toml");
        assert_eq!(r.mass, [-0.2, 0.2]);
        assert_eq!(r.omega_max, Ranges::default().omega_max);
        let r = Ranges::parse(r#"{"sonar_noise": [0.0, 0.05]}"#, false).expect("json");
        assert_eq!(r.sonar_noise, [0.0, 0.05]);
        assert!(Ranges::parse("mas = [0, 1]", true).unwrap_err().contains("mas"));
        assert!(Ranges::parse(r#"{"tau_motor": [0, 5]}"#, false)
            .unwrap_err()
            .contains("tau_motor"));
    }
}
