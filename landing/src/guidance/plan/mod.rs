//! The plans the guidance flies: each profile replanned in closed form (or by a few Newton
//! steps) from a state (z, vz), z measured from `h_end`.
//!
//! | profile | from a state (z, vz) |
//! |---|---|
//! | minimum_time | the bang-bang switching law: fall at T_min until the braking curve z = vz^2 / (2 a2), then brake at T_plan (eqs 34-37 from a moving start) |
//! | minimum_energy | the false-zero LQ solution through the state with the same psi: only the decaying modes of the Euler-Lagrange equation, the false zero h_e chosen so that it touches down at rest |
//! | velocity_penalized | the Euler-Poisson solution (roots 0, 0, +-k) through the state, to rest at h_end at the same end time; lengthened to the shortest feasible time when the thrust would not fit |
//! | velocity_penalized_paper | eq 58's damped oscillation through the state (same psi, gamma) |
//! | energy_optimal | Pontryagin's clipped rotor-speed ramp from a moving start ([`EnergyOptimal::replan`]) |
//!
//! Where a plan would need more braking than T_plan (the vehicle is past the plan's braking
//! curve: heavier, weaker, or late), it brakes at the constant deceleration that stops exactly
//! at h_end, vz^2 / (2 z), up to the whole estimated thrust; past that curve no landing is
//! possible and the guidance answers with maximum braking.

mod eq58;
mod false_zero;
mod minimum_time;
mod velocity_penalized;

pub use eq58::Oscillation;
pub use false_zero::FalseZeroPlan;
pub use minimum_time::{BangBang, Braking};
pub use velocity_penalized::Bvp;

use super::capability::Capability;
use crate::profiles::{Descent, EnergyOptimal, Kinematics, Profile};
use crate::vehicle::Vehicle;
use std::f64::consts::{FRAC_PI_2, PI};

/// One plan, as a function of the time `s` \[s\] since its anchor, z from h_end.
#[derive(Debug, Clone)]
pub enum Plan {
    /// Minimum time.
    BangBang(BangBang),
    /// Constant deceleration to rest at h_end (any profile past its braking curve).
    Braking(Braking),
    /// Minimum energy (false zero).
    FalseZero(FalseZeroPlan),
    /// Velocity penalized.
    Bvp(Bvp),
    /// Eq 58 as printed.
    Oscillation(Oscillation),
    /// Energy optimal.
    Energy(Box<EnergyOptimal>),
}

impl Plan {
    /// The kinematics `s` seconds after the anchor (the end state after the landing).
    pub fn at(&self, s: f64) -> Kinematics {
        let s = s.max(0.0);
        match self {
            Plan::BangBang(p) => p.at(s),
            Plan::Braking(p) => p.at(s),
            Plan::FalseZero(p) => p.at(s),
            Plan::Bvp(p) => p.at(s),
            Plan::Oscillation(p) => p.at(s),
            Plan::Energy(p) => {
                if s >= p.duration() {
                    Kinematics {
                        z: 0.0,
                        vz: -p.v_touchdown(),
                        az: 0.0,
                    }
                } else {
                    p.relative(s)
                }
            }
        }
    }

    /// Time from the anchor to touchdown at h_end \[s\].
    pub fn duration(&self) -> f64 {
        match self {
            Plan::BangBang(p) => p.t_f,
            Plan::Braking(p) => p.duration(),
            Plan::FalseZero(p) => p.duration(),
            Plan::Bvp(p) => p.duration(),
            Plan::Oscillation(p) => p.t_f,
            Plan::Energy(p) => p.duration(),
        }
    }

    /// Whether a minimum-time plan is braking at `s` (the switch is latched).
    pub fn braking_at(&self, s: f64) -> bool {
        match self {
            Plan::BangBang(p) => p.braking_at(s),
            Plan::Braking(_) => true,
            _ => false,
        }
    }
}

/// What stays fixed over one descent once it has started: the shape parameters each profile
/// keeps while it is replanned, computed for the vehicle estimated at the start of the descent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Minimum time: nothing beyond the accelerations.
    MinimumTime,
    /// The false zero's decay rate psi [1/s].
    MinimumEnergy {
        /// psi = 1/(sqrt 2 C^(1/4)), C = beta/alpha^2.
        psi: f64,
    },
    /// The Euler-Poisson rate k [1/s] and the planned end time \[s\] (absolute).
    VelocityPenalized {
        /// k = alpha / sqrt(beta).
        k: f64,
        /// When the plan lands.
        t_end: f64,
    },
    /// Eq 58's rates psi, gamma [1/s].
    Eq58 {
        /// Decay rate.
        psi: f64,
        /// Angular rate.
        gamma: f64,
    },
    /// Energy optimal: the touchdown speed [m/s] and the given end time (absolute; None: free).
    EnergyOptimal {
        /// Touchdown speed.
        v_touchdown: f64,
        /// When a landing of given duration ends.
        t_end: Option<f64>,
    },
}

/// How a replanning went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The profile, planned within T_plan.
    Planned,
    /// Past the plan's braking curve: braking to rest at h_end with more than T_plan (at most
    /// the estimated thrust).
    Braking,
    /// The profile's solver found no plan from this state; braking instead (counted).
    Fallback,
    /// No landing is possible with the estimated thrust: maximum braking.
    Infeasible,
}

/// The replanning of one profile from state (z > 0, v) with capability `cap`: the plan and
/// how it was found. `previous` is the plan flown a period ago (with the time since its
/// anchor), for the minimum-time latch and the energy-optimal warm start.
pub fn replan(
    shape: &mut Shape,
    nominal: &Vehicle,
    cap: &Capability,
    (anchor, z, v): (f64, f64, f64),
    previous: Option<(&Plan, f64)>,
) -> (Plan, Outcome) {
    let v_end = match shape {
        Shape::EnergyOptimal { v_touchdown, .. } => *v_touchdown,
        _ => 0.0,
    };
    // Past the curve of the whole estimated thrust: no landing (a stop within ARRIVED below
    // h_end is braking at the whole thrust, not a crash).
    let stop = |a: f64| {
        if v < -v_end {
            (v * v - v_end * v_end) / (2.0 * a)
        } else {
            0.0
        }
    };
    if z <= stop(cap.a_full()) {
        let outcome = if z + super::ARRIVED < stop(cap.a_full()) {
            Outcome::Infeasible
        } else {
            Outcome::Braking
        };
        return (
            Plan::Braking(Braking {
                z0: z,
                v0: v.min(-1e-9),
                a: cap.a_full(),
            }),
            outcome,
        );
    }
    // A profile without a plan from here flies the minimum-time law instead.
    let fallback = || match BangBang::new(z, v, cap.a_fall(), cap.a_plan()) {
        Some(p) => (Plan::BangBang(p), Outcome::Fallback),
        None => (Plan::Braking(Braking::to_rest(z, v.min(-1e-9))), Outcome::Fallback),
    };
    // Braking to rest at h_end: the plan's own braking arc if it needs no more than T_plan
    // (at rest or rising there is nothing to brake: the minimum-time law).
    let braking = || {
        if v >= 0.0 {
            return fallback();
        }
        let b = Braking::to_rest(z, v);
        let outcome = if b.deceleration() <= cap.a_plan() * (1.0 + 1e-9) {
            Outcome::Planned
        } else {
            Outcome::Braking
        };
        (Plan::Braking(b), outcome)
    };
    let past_plan_curve = v < 0.0 && z < stop(cap.a_plan());
    match shape {
        Shape::MinimumTime => {
            let latched = v < 0.0 && previous.is_some_and(|(p, s)| p.braking_at(s));
            if latched || past_plan_curve {
                return braking();
            }
            match BangBang::new(z, v, cap.a_fall(), cap.a_plan()) {
                Some(p) => (Plan::BangBang(p), Outcome::Planned),
                None => braking(),
            }
        }
        Shape::MinimumEnergy { psi } => {
            if past_plan_curve {
                return braking();
            }
            match FalseZeroPlan::new(*psi, z, v) {
                // Close to h_end and fast, the false zero touches down softly only by braking
                // harder than the plan may: brake instead.
                Some(p) if p.peak_accel() > cap.a_plan() * (1.0 + 1e-9) => braking(),
                Some(p) => (Plan::FalseZero(p), Outcome::Planned),
                None => fallback(),
            }
        }
        Shape::Eq58 { psi, gamma } => {
            if past_plan_curve {
                return braking();
            }
            (
                Plan::Oscillation(Oscillation::new(*psi, *gamma, z, v)),
                Outcome::Planned,
            )
        }
        Shape::VelocityPenalized { k, t_end } => {
            if past_plan_curve {
                return braking();
            }
            match feasible_bvp(*k, (*t_end - anchor).max(0.0), z, v, cap) {
                Some(p) => {
                    *t_end = anchor + p.duration();
                    (Plan::Bvp(p), Outcome::Planned)
                }
                None => fallback(),
            }
        }
        Shape::EnergyOptimal { v_touchdown, t_end } => {
            if past_plan_curve {
                return braking();
            }
            let vehicle = cap.plan_vehicle(nominal);
            let Ok(descent) = Descent::new(z, 0.0, anchor) else {
                return fallback();
            };
            let t_land = t_end.map(|t| t - anchor).filter(|t| *t > 0.0);
            let plan = match previous {
                Some((Plan::Energy(p), s)) => p.replan(&vehicle, descent, v, t_land, s),
                _ => EnergyOptimal::from_state(&vehicle, descent, v, t_land, Some(*v_touchdown)),
            };
            match plan {
                Ok(p) => (Plan::Energy(Box::new(p)), Outcome::Planned),
                Err(_) => fallback(),
            }
        }
    }
}

/// The velocity-penalized plan of `t` seconds if its thrust fits in [T_min, T_plan]; otherwise
/// the shortest longer one that fits (doubling, then bisecting); None if none within 64 x.
fn feasible_bvp(k: f64, t: f64, z: f64, v: f64, cap: &Capability) -> Option<Bvp> {
    let fits = |t: f64| {
        Bvp::new(k, t, z, v).filter(|p| {
            let (lo, hi) = p.accel_range();
            lo >= -cap.a_fall() * (1.0 + 1e-9) && hi <= cap.a_plan() * (1.0 + 1e-9)
        })
    };
    let t = t.max(1e-3);
    if let Some(p) = fits(t) {
        return Some(p);
    }
    let (mut lo, mut hi) = (t, 2.0 * t);
    let mut found = None;
    for _ in 0..6 {
        if let Some(p) = fits(hi) {
            found = Some(p);
            break;
        }
        lo = hi;
        hi *= 2.0;
    }
    let mut best = found?;
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        match fits(mid) {
            Some(p) => {
                best = p;
                hi = mid;
            }
            None => lo = mid,
        }
        if hi - lo <= 1e-9 * hi {
            break;
        }
    }
    Some(best)
}

/// The shape of each profile for the vehicle estimated at the start of the descent, from
/// height `h` \[m\] above h_end at `t_start` \[s\]: the parameters the open-loop profile of that
/// vehicle and reserve would have.
pub fn shape_for(
    kind: crate::profiles::ProfileKind,
    options: &crate::profiles::ProfileOptions,
    vehicle: &Vehicle,
    h: f64,
    t_start: f64,
) -> crate::Result<Shape> {
    use crate::profiles::{beta_edge, beta_star, ProfileKind as K, VelocityPenalized, DEFAULT_BETA};
    let alpha = vehicle.alpha();
    Ok(match kind {
        K::MinimumTime => Shape::MinimumTime,
        K::MinimumEnergy => {
            let beta = options.beta.unwrap_or_else(|| beta_star(vehicle, h));
            let c = beta / (alpha * alpha);
            // The false zero brakes hardest at psi t = pi/2, with 2 psi^2 D e^(-pi/2): where that
            // is more than the plan's thrust gives (a heavy vehicle, a large reserve), the
            // curve is slowed (a larger beta) until it fits.
            let d = h * PI.exp() / (1.0 + PI.exp());
            let fits = ((vehicle.accel_max() - vehicle.g) / (2.0 * d * (-FRAC_PI_2).exp())).sqrt();
            Shape::MinimumEnergy {
                psi: (1.0 / (2f64.sqrt() * c.powf(0.25))).min(fits),
            }
        }
        K::VelocityPenalized => {
            let descent = Descent::new(h, 0.0, t_start)?;
            let open_loop = VelocityPenalized::new(vehicle, descent, options.beta, options.t_land)?;
            let beta = options.beta.unwrap_or(DEFAULT_BETA);
            Shape::VelocityPenalized {
                k: alpha / beta.sqrt(),
                t_end: t_start + open_loop.duration(),
            }
        }
        K::VelocityPenalizedPaper => {
            let beta = match options.beta {
                Some(b) => b,
                None => beta_edge(vehicle, h)?,
            };
            let gamma = beta / alpha;
            Shape::Eq58 {
                psi: 1.0 / gamma.sqrt(),
                gamma,
            }
        }
        K::EnergyOptimal => Shape::EnergyOptimal {
            v_touchdown: options.v_touchdown.unwrap_or(0.0),
            t_end: options.t_land.map(|t| t_start + t),
        },
    })
}

/// The number of parameters [`Plan::to_numbers`] writes after its tag.
pub const PLAN_NUMBERS: usize = 11;

impl Plan {
    /// The plan as a tag (1..=6) and its parameters (unused ones 0), for an FMU state.
    pub fn to_numbers(&self) -> (u8, [f64; PLAN_NUMBERS]) {
        let mut x = [0.0; PLAN_NUMBERS];
        let tag = match self {
            Plan::BangBang(p) => {
                x[..6].copy_from_slice(&[p.z0, p.v0, p.a1, p.a2, p.t_s, p.t_f]);
                1
            }
            Plan::Braking(p) => {
                x[..3].copy_from_slice(&[p.z0, p.v0, p.a]);
                2
            }
            Plan::FalseZero(p) => {
                x[..4].copy_from_slice(&[p.psi, p.h_e, p.r, p.phi]);
                3
            }
            Plan::Bvp(p) => {
                x[..6].copy_from_slice(&[p.k, p.t, p.c[0], p.c[1], p.c[2], p.c[3]]);
                4
            }
            Plan::Oscillation(p) => {
                x[..5].copy_from_slice(&[p.psi, p.gamma, p.a, p.b, p.t_f]);
                5
            }
            Plan::Energy(p) => {
                x = p.to_numbers();
                6
            }
        };
        (tag, x)
    }

    /// The plan [`Plan::to_numbers`] wrote (the energy-optimal one on `nominal`'s rotors);
    /// None when the numbers are not a plan.
    pub fn from_numbers(nominal: &Vehicle, tag: u8, x: &[f64; PLAN_NUMBERS]) -> Option<Self> {
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        let plan = match tag {
            1 => {
                let [z0, v0, a1, a2, t_s, t_f] = [x[0], x[1], x[2], x[3], x[4], x[5]];
                (a1 > 0.0 && a2 > 0.0 && t_s >= 0.0 && t_f >= t_s).then_some(Plan::BangBang(BangBang {
                    z0,
                    v0,
                    a1,
                    a2,
                    t_s,
                    t_f,
                }))
            }
            2 => {
                let [z0, v0, a] = [x[0], x[1], x[2]];
                (z0 >= 0.0 && v0 < 0.0 && a > 0.0).then_some(Plan::Braking(Braking { z0, v0, a }))
            }
            3 => {
                let [psi, h_e, r, phi] = [x[0], x[1], x[2], x[3]];
                (psi > 0.0 && r >= 0.0 && phi > -0.75 * PI && phi < FRAC_PI_2)
                    .then_some(Plan::FalseZero(FalseZeroPlan { psi, h_e, r, phi }))
            }
            4 => {
                let [k, t] = [x[0], x[1]];
                (k > 0.0 && t > 0.0).then_some(Plan::Bvp(Bvp {
                    k,
                    t,
                    c: [x[2], x[3], x[4], x[5]],
                }))
            }
            5 => {
                let [psi, gamma, a, b, t_f] = [x[0], x[1], x[2], x[3], x[4]];
                (psi > 0.0 && gamma > 0.0 && t_f > 0.0).then_some(Plan::Oscillation(Oscillation {
                    psi,
                    gamma,
                    a,
                    b,
                    t_f,
                }))
            }
            6 => EnergyOptimal::from_numbers(nominal, x)
                .ok()
                .map(|p| Plan::Energy(Box::new(p))),
            _ => None,
        }?;
        // A plan whose kinematics are not finite is no plan.
        let d = plan.duration();
        let k = plan.at(0.5 * d);
        (d.is_finite() && d >= 0.0 && k.z.is_finite() && k.vz.is_finite() && k.az.is_finite()).then_some(plan)
    }
}

impl Shape {
    /// The shape as a tag (1..=5) and two parameters (the energy-optimal end time: NaN when
    /// free), for an FMU state.
    pub fn to_numbers(&self) -> (u8, [f64; 2]) {
        match *self {
            Shape::MinimumTime => (1, [0.0, 0.0]),
            Shape::MinimumEnergy { psi } => (2, [psi, 0.0]),
            Shape::VelocityPenalized { k, t_end } => (3, [k, t_end]),
            Shape::Eq58 { psi, gamma } => (4, [psi, gamma]),
            Shape::EnergyOptimal { v_touchdown, t_end } => (5, [v_touchdown, t_end.unwrap_or(f64::NAN)]),
        }
    }

    /// The shape [`Shape::to_numbers`] wrote; None when the numbers are not one.
    pub fn from_numbers(tag: u8, [a, b]: [f64; 2]) -> Option<Self> {
        match tag {
            1 => Some(Shape::MinimumTime),
            2 => (a.is_finite() && a > 0.0).then_some(Shape::MinimumEnergy { psi: a }),
            3 => (a.is_finite() && a > 0.0 && b.is_finite()).then_some(Shape::VelocityPenalized { k: a, t_end: b }),
            4 => (a.is_finite() && a > 0.0 && b.is_finite() && b > 0.0).then_some(Shape::Eq58 { psi: a, gamma: b }),
            5 => (a.is_finite() && a >= 0.0 && (b.is_nan() || b.is_finite())).then_some(Shape::EnergyOptimal {
                v_touchdown: a,
                t_end: (!b.is_nan()).then_some(b),
            }),
            _ => None,
        }
    }
}
