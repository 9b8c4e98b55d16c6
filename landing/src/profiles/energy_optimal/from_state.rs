//! The energy-optimal landing from a moving start: what the landing guidance re-solves every
//! controller period from the estimated state (`crate::guidance`).
//!
//! Pontryagin's conditions do not depend on the start velocity: the optimal rotor speed is
//! still the clipped ramp (1) of the parent module, `omega(t) = clip(w0 + w1 t)`, with the
//! costates lambda_v = -k (w0 + w1 t), lambda_z = k w1, k = 3 c / (2 alpha). What changes is
//! the transversality condition of a free landing time at t = 0, where v = v0 is no longer 0:
//!
//! `H(0) / c = omega0^3 - 3/2 w0 (omega0^2 - omega_hover^2) + 3/2 w1 v0 / alpha = 0`,
//! `omega0 = clip(w0)`,
//!
//! so w0 is no longer the constant w0* but depends on w1 (and for v0 = 0 it is w0* again).
//! Every such extremal through a descending state is a from-rest extremal shifted in time: run
//! backwards, the velocity returns to 0 while the rotors are at omega_min, where H = 0 gives
//! the from-rest w0*. This is how a cold start is guessed; the guidance warm-starts from the
//! plan it flew a period ago instead.
//!
//! The unknowns (w0, w1, t_f) solve three equations: `z(t_f) = h_end`, `v(t_f) = -v_touchdown`,
//! and `H(0) = 0` (free time) or `t_f = t_land` (given time). They are solved by Newton's method
//! on the closed-form arcs with a forward-difference Jacobian and a step halved until the
//! residual falls; the arcs are continuously differentiable in (w0, w1, t_f), so it converges
//! quadratically from a nearby plan (two or three iterations from the last period's).

use super::{free_fall_speed, Arc, EnergyOptimal, Model};
use crate::error::{Error, Result};
use crate::profiles::Descent;
use crate::vehicle::Vehicle;

/// The residual below which a plan is accepted: |z miss| < 1e-9 h, |v miss| < 1e-9 of the fall
/// speed, |H(0)| < 1e-9 c omega_hover^3.
const TOLERANCE: f64 = 1e-9;

/// The most Newton iterations one solve may take.
const MAX_ITERATIONS: usize = 40;

/// How far the bisections of a cold start's guess go (a share of their brackets): Newton's
/// method polishes the rest.
const GUESS_PRECISION: f64 = 1e-6;

/// The unknowns of one solve: the rotor law (w0 [rad/s], w1 [rad/s^2]) and the landing time
/// t_f \[s\] after the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Unknowns {
    pub(super) w0: f64,
    pub(super) w1: f64,
    pub(super) t_f: f64,
}

/// One landing problem from a moving start.
#[derive(Debug, Clone, Copy)]
struct Problem {
    model: Model,
    /// Height to lose \[m\].
    h: f64,
    /// Start velocity [m/s].
    v0: f64,
    /// Touchdown speed [m/s].
    v_td: f64,
    /// A given landing time \[s\]; None: free.
    t_land: Option<f64>,
}

impl Problem {
    /// Scales that make the three residuals dimensionless.
    fn scales(&self) -> [f64; 3] {
        let fall = free_fall_speed_of(&self.model, self.h, self.v0);
        [self.h, fall, self.model.w_hover().powi(3)]
    }

    /// (z miss \[m\], v miss [m/s], H(0)/c or t_f - t_land) of `x`, scaled.
    fn residual(&self, x: &Unknowns) -> [f64; 3] {
        let m = &self.model;
        let arc = Arc::from_velocity(*m, x.w0, x.w1, self.v0);
        let end = arc.at(x.t_f);
        let third = match self.t_land {
            None => {
                let w = x.w0.clamp(m.w_min, m.w_max);
                let wh2 = m.g / m.alpha;
                (w.powi(3) - 1.5 * x.w0 * (w * w - wh2) + 1.5 * x.w1 * self.v0 / m.alpha) / self.scales()[2]
            }
            Some(t) => (x.t_f - t) / t.max(1e-3),
        };
        let s = self.scales();
        [(self.h + end.dz) / s[0], (end.v + self.v_td) / s[1], third]
    }

    /// Newton's method from `guess`; None if it does not converge.
    fn solve(&self, guess: Unknowns) -> Option<Unknowns> {
        let norm = |r: &[f64; 3]| r.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let mut x = self.keep_valid(guess);
        let mut r = self.residual(&x);
        for _ in 0..MAX_ITERATIONS {
            if !norm(&r).is_finite() {
                return None;
            }
            if norm(&r) < TOLERANCE {
                return Some(x);
            }
            let step = self.newton_step(&x, &r)?;
            let mut lambda = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let trial = self.keep_valid(Unknowns {
                    w0: x.w0 + lambda * step[0],
                    w1: x.w1 + lambda * step[1],
                    t_f: x.t_f + lambda * step[2],
                });
                let rt = self.residual(&trial);
                if norm(&rt) < norm(&r) {
                    x = trial;
                    r = rt;
                    accepted = true;
                    break;
                }
                lambda *= 0.5;
            }
            if !accepted {
                return None;
            }
        }
        (norm(&r) < TOLERANCE).then_some(x)
    }

    /// w1 > 0 and t_f > 0, as the ramp (1) and a landing require.
    fn keep_valid(&self, x: Unknowns) -> Unknowns {
        let m = &self.model;
        let w1_floor = 1e-9 * m.w_max;
        Unknowns {
            w0: x.w0,
            w1: x.w1.max(w1_floor),
            t_f: x.t_f.max(1e-9),
        }
    }

    /// The Newton step -J^-1 r with J by forward differences.
    fn newton_step(&self, x: &Unknowns, r: &[f64; 3]) -> Option<[f64; 3]> {
        let m = &self.model;
        let base = [x.w0, x.w1, x.t_f];
        let scale = [m.w_max, m.w_max, 1.0];
        let mut j = nalgebra::Matrix3::zeros();
        for (col, (&b, &sc)) in base.iter().zip(&scale).enumerate() {
            let d = 1e-7 * b.abs().max(1e-3 * sc);
            let mut p = base;
            p[col] += d;
            let rp = self.residual(&Unknowns {
                w0: p[0],
                w1: p[1],
                t_f: p[2],
            });
            for row in 0..3 {
                j[(row, col)] = (rp[row] - r[row]) / d;
            }
        }
        let step = j.lu().solve(&nalgebra::Vector3::new(-r[0], -r[1], -r[2]))?;
        step.iter().all(|s| s.is_finite()).then(|| [step[0], step[1], step[2]])
    }

    /// A start for Newton's method without a previous plan: the from-rest optimum of the height
    /// from which a fall at omega_min reaches (h, v0), shifted to where its velocity is v0.
    /// Only a start: its bisections stop at [`GUESS_PRECISION`] (the free landing time; a
    /// given one is solved to machine precision by [`EnergyOptimal::new`]).
    fn cold_guess(&self, vehicle: &Vehicle) -> Result<Unknowns> {
        let m = &self.model;
        let a1 = m.g - m.alpha * m.w_min * m.w_min;
        let h_rest = self.h + self.v0 * self.v0 / (2.0 * a1);
        let (arc, t_f) = match self.t_land {
            None => EnergyOptimal::free_time_to(*m, h_rest, self.v_td, GUESS_PRECISION)?,
            Some(t) => {
                let descent = Descent::new(h_rest, 0.0, 0.0)?;
                let rest = EnergyOptimal::new(vehicle, descent, Some(t + self.v0.max(0.0) / a1), Some(self.v_td))?;
                (rest.arc, rest.t_f)
            }
        };
        let (w0, w1) = (arc.w0, arc.w1);
        let at = |s: f64| arc.at(s).v;
        // Going up: the fall at omega_min reaches rest v0 / a1 from now. Going down: the time on
        // the from-rest arc at which it first falls at v0 (before its speed peaks).
        let shift = if self.v0 >= 0.0 {
            -self.v0 / a1
        } else {
            let t_peak = ((m.w_hover() - w0) / w1).clamp(0.0, t_f);
            if at(t_peak) >= self.v0 {
                t_peak
            } else {
                super::bisect_to(|s| self.v0 - at(s), 0.0, t_peak, GUESS_PRECISION)
            }
        };
        Ok(Unknowns {
            w0: w0 + w1 * shift,
            w1,
            t_f: (t_f - shift).max(1e-3),
        })
    }
}

/// The speed of a fall at omega_min from height `h` above the end with velocity `v0`.
fn free_fall_speed_of(m: &Model, h: f64, v0: f64) -> f64 {
    let a1 = m.g - m.alpha * m.w_min * m.w_min;
    (v0 * v0 + 2.0 * a1 * h).sqrt().max(1e-6)
}

impl EnergyOptimal {
    /// The energy-optimal landing of `descent` (from `h_start` at `t_start`) starting with
    /// vertical velocity `v0` [m/s] instead of at rest; `t_land` and `v_touchdown` as in
    /// [`EnergyOptimal::new`]. `v0 = 0` gives [`EnergyOptimal::new`]'s landing.
    ///
    /// Infeasible when even braking at omega_max from the start cannot slow to `v_touchdown`
    /// within the height (the state is past the minimum-time braking curve).
    pub fn from_state(
        vehicle: &Vehicle,
        descent: Descent,
        v0: f64,
        t_land: Option<f64>,
        v_touchdown: Option<f64>,
    ) -> Result<Self> {
        if v0 == 0.0 {
            return Self::new(vehicle, descent, t_land, v_touchdown);
        }
        let (vehicle, problem) = Self::problem(vehicle, descent, v0, t_land, v_touchdown)?;
        let guess = problem.cold_guess(&vehicle)?;
        Self::finish(vehicle, descent, problem, guess)
    }

    /// [`EnergyOptimal::from_state`] warm-started from `self`: the rotor law this plan has
    /// `elapsed` seconds after its start, and its landing time less `elapsed`. From the state
    /// this plan predicts at `elapsed` the result is this plan, shifted (the guidance's
    /// seamless replanning). Falls back to a cold start when the warm one does not converge.
    pub fn replan(
        &self,
        vehicle: &Vehicle,
        descent: Descent,
        v0: f64,
        t_land: Option<f64>,
        elapsed: f64,
    ) -> Result<Self> {
        let (vehicle, problem) = Self::problem(vehicle, descent, v0, t_land, Some(self.v_touchdown))?;
        let (w0, w1) = self.rotor_law();
        let warm = Unknowns {
            w0: w0 + w1 * elapsed,
            w1,
            t_f: (self.t_f - elapsed).max(1e-3),
        };
        match Self::finish(vehicle, descent, problem, warm) {
            Ok(p) => Ok(p),
            Err(_) => {
                let guess = problem.cold_guess(&vehicle)?;
                Self::finish(vehicle, descent, problem, guess)
            }
        }
    }

    /// Checks the inputs of a moving-start problem.
    fn problem(
        vehicle: &Vehicle,
        descent: Descent,
        v0: f64,
        t_land: Option<f64>,
        v_touchdown: Option<f64>,
    ) -> Result<(Vehicle, Problem)> {
        let vehicle = vehicle.validated()?;
        let descent = descent.validated()?;
        if !v0.is_finite() || v0.abs() > 1e3 {
            return Err(Error::range("v0", v0, "must be finite and within +-1000 m/s"));
        }
        let h = descent.height();
        let model = Model::of(&vehicle);
        let v_td = v_touchdown.unwrap_or(0.0);
        let v_fall = free_fall_speed_of(&model, h, v0).max(free_fall_speed(&vehicle, h));
        if !(v_td.is_finite() && v_td >= 0.0 && v_td < 0.999 * v_fall) {
            return Err(Error::range(
                "v_touchdown",
                v_td,
                format!("must be finite, >= 0 and < 0.999 x {v_fall:.6} m/s, the speed of a fall at minimum thrust"),
            ));
        }
        let a2 = model.accel(model.w_max);
        if v0 < -v_td && h < (v0 * v0 - v_td * v_td) / (2.0 * a2) {
            return Err(Error::Infeasible(format!(
                "energy_optimal: from {h} m at {v0} m/s even full thrust ({a2:.4} m/s^2 up) cannot slow to {v_td} m/s"
            )));
        }
        if let Some(t) = t_land {
            if !(t.is_finite() && t > 0.0 && t <= super::super::MAX_DURATION) {
                return Err(Error::range("t_land", t, "must be finite, > 0 s and at most a day"));
            }
        }
        Ok((
            vehicle,
            Problem {
                model,
                h,
                v0,
                v_td,
                t_land,
            },
        ))
    }

    /// Solves `problem` from `guess` into a profile.
    fn finish(vehicle: Vehicle, descent: Descent, problem: Problem, guess: Unknowns) -> Result<Self> {
        let x = problem.solve(guess).ok_or_else(|| {
            Error::Infeasible(format!(
                "energy_optimal: no rotor-speed ramp found from {} m at {} m/s",
                problem.h, problem.v0
            ))
        })?;
        super::super::check_duration("energy_optimal", x.t_f)?;
        let arc = Arc::from_velocity(problem.model, x.w0, x.w1, problem.v0);
        Ok(EnergyOptimal {
            vehicle,
            descent,
            v_touchdown: problem.v_td,
            free_time: problem.t_land.is_none(),
            arc,
            t_f: x.t_f,
        })
    }

    /// The start velocity [m/s] of this landing (0 from rest).
    pub fn start_velocity(&self) -> f64 {
        self.arc.start.v
    }
}

impl EnergyOptimal {
    /// The numbers that make this plan (for an FMU state): the vehicle's mass \[kg\] and
    /// omega_max [rad/s] (the rest is the `nominal` vehicle given back to
    /// [`EnergyOptimal::from_numbers`]), the descent (h_start, h_end, t_start), the start
    /// velocity, the rotor law (w0, w1), the landing time, the touchdown speed and 1 for a
    /// free landing time.
    pub fn to_numbers(&self) -> [f64; 11] {
        let d = &self.descent;
        [
            self.vehicle.mass,
            self.vehicle.omega_max,
            d.h_start,
            d.h_end,
            d.t_start,
            self.arc.start.v,
            self.arc.w0,
            self.arc.w1,
            self.t_f,
            self.v_touchdown,
            f64::from(u8::from(self.free_time)),
        ]
    }

    /// The plan [`EnergyOptimal::to_numbers`] wrote, on `nominal`'s rotors; refused when the
    /// numbers are not a plan (non-finite, out of range).
    pub fn from_numbers(nominal: &Vehicle, x: &[f64; 11]) -> Result<Self> {
        let vehicle = Vehicle {
            mass: x[0],
            omega_max: x[1],
            ..*nominal
        }
        .validated()?;
        let descent = Descent::new(x[2], x[3], x[4])?;
        let [v0, w0, w1, t_f, v_td, free] = [x[5], x[6], x[7], x[8], x[9], x[10]];
        let ok = [v0, w0, w1, t_f, v_td].iter().all(|v| v.is_finite())
            && w1 > 0.0
            && t_f > 0.0
            && t_f <= super::super::MAX_DURATION
            && v_td >= 0.0
            && (free == 0.0 || free == 1.0);
        if !ok {
            return Err(Error::Infeasible(format!("not an energy-optimal plan: {x:?}")));
        }
        let model = Model::of(&vehicle);
        Ok(EnergyOptimal {
            vehicle,
            descent,
            v_touchdown: v_td,
            free_time: free == 1.0,
            arc: Arc::from_velocity(model, w0, w1, v0),
            t_f,
        })
    }
}
