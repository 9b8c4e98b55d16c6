//! The truly energy-optimal landing: minimum rotor energy E = integral of P dt with the plant's
//! power model P = c omega^3, c = n C_q rho A r^3 / eta ([`Vehicle::power_coefficient`]),
//! subject to the vertical dynamics (eqs 14-22: dz/dt = v, dv/dt = alpha omega^2 - g, eq 19
//! with u = omega^2), omega_min <= omega <= omega_max, z >= h_end, from rest at `h_start` to
//! `h_end` with a touchdown speed at most `v_touchdown`; landing time free or given.
//!
//! # Pontryagin's minimum principle (the fast path)
//!
//! With the rotor speed omega as the control, the Hamiltonian is
//! `H = c omega^3 + lambda_v (alpha omega^2 - g) + lambda_z v`.
//! The costate equations give lambda_z constant and lambda_v' = -lambda_z, so lambda_v is
//! linear in time. dH/d omega = 0 gives `omega = -2 alpha lambda_v / (3 c)` where that lies in
//! the rotor range (this is the issue's `T = (-lambda_v / (1.5 c_T m))^2` with T = m alpha
//! omega^2 and P = c_T T^(3/2)); H is convex in omega >= 0, so otherwise the control sits at the
//! nearer limit. Hence the optimal rotor speed is a **clipped linear function of time**
//!
//! `omega(t) = clip(w0 + w1 t, omega_min, omega_max)`     (1)
//!
//! with lambda_v(t) = -3 c (w0 + w1 t) / (2 alpha), lambda_z = 3 c w1 / (2 alpha). Thrust,
//! velocity, altitude and energy are then polynomials in t on each of the (at most three)
//! arcs (min, ramp, max), integrated here in closed form.
//!
//! * **Fixed landing time t_f**: the two coefficients (w0, w1) are fixed by z(t_f) = h_end and
//!   v(t_f) = -v_touchdown. v(t_f) is increasing in w0 for a given w1, and the height lost is
//!   increasing in the ramp's steepness once w0 is so chosen, so the shooting problem is two
//!   nested bisections, each to machine precision.
//! * **Free landing time**: H is constant on the optimum and 0 for a free final time. At t = 0
//!   (v = 0) this fixes w0 in closed form: `H(0) = c omega0^3 - 3 c w0 (alpha omega0^2 - g) /
//!   (2 alpha)` vanishes at `w0* = (2/3) omega_min^3 / (omega_min^2 - omega_hover^2)` (<= 0; 0
//!   when the rotors can stop, so the optimum ramps from omega = 0 at t = 0). What is left is
//!   one bisection on w1: fly (1) until the vehicle reaches `h_end`, and pick the w1 at which
//!   it does so at -v_touchdown; the landing time follows.
//!
//! The terminal-speed constraint v(t_f) >= -v_touchdown is taken as active: its multiplier is
//! -lambda_v(t_f), of the right sign whenever w0 + w1 t_f >= 0, which is checked. v is convex in
//! time (the thrust increases) and starts and ends at v <= 0, so v <= 0 throughout and z >=
//! h_end holds on the whole descent.
//!
//! # The check
//! [`convex`] transcribes the same problem directly (piecewise-constant thrust, the exact
//! discretisation of the dynamics, power cones) and solves it with clarabel; the tests compare
//! the two and report the interior-point duality gap. The LandingReference FMU uses the
//! Pontryagin path.

pub mod convex;
mod from_state;

use super::{check_duration, Descent, Kinematics, Profile, ProfileKind};
use crate::error::{Error, Result};
use crate::vehicle::Vehicle;

/// What the optimum depends on, in the units of eq 19: alpha [m/s^2 per (rad/s)^2], g
/// [m/s^2], the power coefficient c [W s^3/rad^3] and the rotor range [rad/s].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Model {
    alpha: f64,
    g: f64,
    c: f64,
    w_min: f64,
    w_max: f64,
}

impl Model {
    fn of(v: &Vehicle) -> Self {
        Model {
            alpha: v.alpha(),
            g: v.g,
            c: v.power_coefficient(),
            w_min: v.omega_min,
            w_max: v.omega_max,
        }
    }

    /// Acceleration alpha omega^2 - g at rotor speed `w`.
    fn accel(&self, w: f64) -> f64 {
        self.alpha * w * w - self.g
    }

    /// Hover rotor speed sqrt(g / alpha).
    fn w_hover(&self) -> f64 {
        (self.g / self.alpha).sqrt()
    }

    /// The free-time w0* at which H(0) = 0 (module docs).
    fn free_time_w0(&self) -> f64 {
        let wh = self.w_hover();
        2.0 / 3.0 * self.w_min.powi(3) / (self.w_min * self.w_min - wh * wh)
    }
}

/// Height change since the start \[m\], velocity [m/s] and energy \[J\] at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Node {
    dz: f64,
    v: f64,
    e: f64,
}

/// The trajectory of (1) from a start velocity: arcs [0, t1] at omega_min, [t1, t2] on the
/// ramp, [t2, inf) at omega_max, with the state at t1 and t2.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Arc {
    model: Model,
    w0: f64,
    w1: f64,
    t1: f64,
    t2: f64,
    /// The state at t = 0 (dz = 0, e = 0; v the start velocity).
    start: Node,
    at1: Node,
    at2: Node,
}

impl Arc {
    /// The arc of rotor speed clip(w0 + w1 t, omega_min, omega_max), w1 > 0, from rest.
    fn new(model: Model, w0: f64, w1: f64) -> Self {
        Self::from_velocity(model, w0, w1, 0.0)
    }

    /// The same from vertical velocity `v0` [m/s] at t = 0.
    fn from_velocity(model: Model, w0: f64, w1: f64, v0: f64) -> Self {
        let t1 = ((model.w_min - w0) / w1).max(0.0);
        let t2 = ((model.w_max - w0) / w1).max(t1);
        let start = Node {
            v: v0,
            ..Node::default()
        };
        let mut arc = Arc {
            model,
            w0,
            w1,
            t1,
            t2,
            start,
            at1: start,
            at2: start,
        };
        arc.at1 = arc.flat(start, model.w_min, t1);
        arc.at2 = arc.ramp(arc.at1, t2 - t1);
        arc
    }

    /// `tau` seconds at constant rotor speed `w` from `n`.
    fn flat(&self, n: Node, w: f64, tau: f64) -> Node {
        let a = self.model.accel(w);
        Node {
            dz: n.dz + n.v * tau + 0.5 * a * tau * tau,
            v: n.v + a * tau,
            e: n.e + self.model.c * w.powi(3) * tau,
        }
    }

    /// Rotor speed at the start of the ramp.
    fn w_ramp(&self) -> f64 {
        (self.w0 + self.w1 * self.t1).clamp(self.model.w_min, self.model.w_max)
    }

    /// `tau` seconds along the ramp omega = wa + w1 tau from `n`: the exact integrals of
    /// alpha omega^2 - g (twice) and of c omega^3, written without dividing by w1.
    fn ramp(&self, n: Node, tau: f64) -> Node {
        let Model { alpha, g, c, .. } = self.model;
        let (wa, w1) = (self.w_ramp(), self.w1);
        let q = w1 * tau;
        Node {
            dz: n.dz + n.v * tau + alpha * tau * tau * (wa * wa / 2.0 + wa * q / 3.0 + q * q / 12.0)
                - 0.5 * g * tau * tau,
            v: n.v + alpha * tau * (wa * wa + wa * q + q * q / 3.0) - g * tau,
            e: n.e + c * tau * (wa.powi(3) + 1.5 * wa * wa * q + wa * q * q + q.powi(3) / 4.0),
        }
    }

    /// Rotor speed (1) at time t.
    fn omega(&self, t: f64) -> f64 {
        (self.w0 + self.w1 * t).clamp(self.model.w_min, self.model.w_max)
    }

    /// The state at time t >= 0.
    fn at(&self, t: f64) -> Node {
        if t <= self.t1 {
            self.flat(self.start, self.model.w_min, t)
        } else if t <= self.t2 {
            self.ramp(self.at1, t - self.t1)
        } else {
            self.flat(self.at2, self.model.w_max, t - self.t2)
        }
    }
}

/// With `f(lo) < 0 <= f(hi)` for an increasing `f`: the crossing, bisected until the interval
/// is 2^-52 of its initial width (or cannot shrink).
fn bisect(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    bisect_to(f, lo, hi, f64::EPSILON)
}

/// [`bisect`] until the interval is `rel` of its initial width.
fn bisect_to(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, rel: f64) -> f64 {
    let tol = (hi - lo) * rel;
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi || hi - lo <= tol {
            return hi;
        }
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

/// The ramp steepness is searched as w1 = scale e^x with x in [-X_RANGE, X_RANGE].
const X_RANGE: f64 = 60.0;

/// The energy-optimal profile.
#[derive(Debug, Clone)]
pub struct EnergyOptimal {
    vehicle: Vehicle,
    descent: Descent,
    v_touchdown: f64,
    free_time: bool,
    arc: Arc,
    t_f: f64,
}

/// The minimum time \[s\] to lose `h` \[m\] from rest and touch down at speed `v_td` [m/s]: fall
/// at omega_min, then brake at omega_max (the bang-bang limit of (1)).
pub fn minimum_landing_time(vehicle: &Vehicle, h: f64, v_td: f64) -> f64 {
    let a1 = vehicle.g - vehicle.accel_min();
    let a2 = vehicle.accel_max() - vehicle.g;
    let v_s = ((h + v_td * v_td / (2.0 * a2)) * 2.0 * a1 * a2 / (a1 + a2)).sqrt();
    v_s / a1 + (v_s - v_td) / a2
}

/// [`minimum_landing_time`] from vertical velocity `v0` [m/s] (up positive) instead of rest:
/// fall at omega_min until the braking curve, then brake at omega_max. If the start is past
/// the curve (braking at once cannot slow to `v_td` within `h`) the time of that braking.
pub fn minimum_landing_time_from(vehicle: &Vehicle, h: f64, v0: f64, v_td: f64) -> f64 {
    let a1 = vehicle.g - vehicle.accel_min();
    let a2 = vehicle.accel_max() - vehicle.g;
    let down = -v0;
    let v_s2 = (h + v0 * v0 / (2.0 * a1) + v_td * v_td / (2.0 * a2)) * 2.0 * a1 * a2 / (a1 + a2);
    let v_s = v_s2.sqrt();
    if v_s < down {
        return (down - v_td).max(0.0) / a2;
    }
    (v_s - down) / a1 + (v_s - v_td) / a2
}

/// The speed [m/s] at which a fall at omega_min from rest reaches the ground after `h` \[m\]:
/// sqrt(2 (g - T_min/m) h). A touchdown speed this high needs no braking at all.
pub fn free_fall_speed(vehicle: &Vehicle, h: f64) -> f64 {
    (2.0 * (vehicle.g - vehicle.accel_min()) * h).sqrt()
}

impl EnergyOptimal {
    /// The energy-optimal landing of `descent`, touching down at `v_touchdown` [m/s] (default 0:
    /// at rest), in the given time `t_land` \[s\] or (default) in the energy-optimal time.
    pub fn new(vehicle: &Vehicle, descent: Descent, t_land: Option<f64>, v_touchdown: Option<f64>) -> Result<Self> {
        let vehicle = vehicle.validated()?;
        let descent = descent.validated()?;
        let h = descent.height();
        let v_fall = free_fall_speed(&vehicle, h);
        let v_td = v_touchdown.unwrap_or(0.0);
        if !(v_td.is_finite() && v_td >= 0.0 && v_td < 0.999 * v_fall) {
            return Err(Error::range(
                "v_touchdown",
                v_td,
                format!(
                    "must be finite, >= 0 and < 0.999 x {v_fall:.6} m/s, the speed of a fall at minimum thrust from {h} m \
                     (which needs no braking)"
                ),
            ));
        }
        let model = Model::of(&vehicle);
        let t_min = minimum_landing_time(&vehicle, h, v_td);
        let (arc, t_f) = match t_land {
            None => Self::free_time(model, h, v_td)?,
            Some(t) => {
                let t_max = if v_td > 0.0 {
                    2.0 * h / v_td
                } else {
                    super::MAX_DURATION
                };
                if !(t.is_finite() && t > t_min && t < t_max.min(super::MAX_DURATION)) {
                    return Err(Error::range(
                        "t_land",
                        t,
                        format!(
                            "must be finite, > {t_min:.9} s (the minimum time from {h} m to touchdown at {v_td} m/s) and < \
                             {:.6} s ({})",
                            t_max.min(super::MAX_DURATION),
                            if v_td > 0.0 {
                                "2 h / v_touchdown: a slower descent would have to brake before it falls"
                            } else {
                                "a day"
                            }
                        ),
                    ));
                }
                (Self::fixed_time(model, h, v_td, t)?, t)
            }
        };
        check_duration("energy_optimal", t_f)?;
        // The multiplier of the touchdown-speed constraint is -lambda_v(t_f) >= 0 iff
        // w0 + w1 t_f >= 0 (module docs); at rest (v_td = 0) the constraint is an equality.
        if v_td > 0.0 && arc.w0 + arc.w1 * t_f < 0.0 {
            return Err(Error::Infeasible(format!(
                "energy_optimal: v_touchdown = {v_td} m/s is so close to the free-fall speed {v_fall:.6} m/s that the \
                 optimum touches down slower than asked (the rotors never leave omega_min)"
            )));
        }
        Ok(EnergyOptimal {
            vehicle,
            descent,
            v_touchdown: v_td,
            free_time: t_land.is_none(),
            arc,
            t_f,
        })
    }

    /// Free time: w0 = w0*, and the w1 at which the vehicle reaches h_end at -v_td.
    fn free_time(model: Model, h: f64, v_td: f64) -> Result<(Arc, f64)> {
        Self::free_time_to(model, h, v_td, f64::EPSILON)
    }

    /// [`EnergyOptimal::free_time`] with every bisection stopped at `rel` of its initial
    /// width (machine precision: `f64::EPSILON`; a start for Newton's method needs far less).
    fn free_time_to(model: Model, h: f64, v_td: f64, rel: f64) -> Result<(Arc, f64)> {
        let w0 = model.free_time_w0();
        let scale = model.w_max / (2.0 * h / model.g).sqrt();
        // Signed miss: speed at h_end minus -v_td; if the vehicle stops above h_end it has
        // braked too hard and the miss is v_td plus the height left (positive, continuous).
        let miss = |x: f64| -> (Arc, f64, f64) {
            let arc = Arc::new(model, w0, scale * x.exp());
            let t_stop = Self::stop_time(&arc, rel);
            let left = h + arc.at(t_stop).dz;
            if left > 0.0 {
                return (arc, t_stop, v_td + left);
            }
            let t = bisect_to(|t| -(h + arc.at(t).dz), 0.0, t_stop, rel);
            (arc, t, arc.at(t).v + v_td)
        };
        if miss(-X_RANGE).2 >= 0.0 || miss(X_RANGE).2 < 0.0 {
            return Err(Error::Infeasible(format!(
                "energy_optimal: no ramp steepness lands from {h} m at {v_td} m/s"
            )));
        }
        let x = bisect_to(|x| miss(x).2, -X_RANGE, X_RANGE, rel);
        let (arc, t_f, _) = miss(x);
        Ok((arc, t_f))
    }

    /// When the velocity of `arc` returns to 0 after its minimum (at hover rotor speed), by
    /// bisection to `rel` of the bracket.
    fn stop_time(arc: &Arc, rel: f64) -> f64 {
        let t_hover = (arc.model.w_hover() - arc.w0) / arc.w1;
        let v2 = arc.at2.v;
        if v2 < 0.0 {
            arc.t2 - v2 / arc.model.accel(arc.model.w_max)
        } else {
            bisect_to(|t| arc.at(t).v, t_hover.max(0.0), arc.t2, rel)
        }
    }

    /// Fixed time t_f: for each ramp steepness, the w0 that ends at -v_td; then the steepness
    /// that loses exactly h.
    fn fixed_time(model: Model, h: f64, v_td: f64, t_f: f64) -> Result<Arc> {
        let span = model.w_max - model.w_min;
        let with_w1 = |w1: f64| {
            let w0 = bisect(
                |w0| Arc::new(model, w0, w1).at(t_f).v + v_td,
                model.w_min - w1 * t_f,
                model.w_max,
            );
            Arc::new(model, w0, w1)
        };
        // x: log of the ramp's steepness relative to a ramp across the whole range in t_f.
        let excess_loss = |x: f64| -(h + with_w1(span / t_f * x.exp()).at(t_f).dz);
        if excess_loss(-X_RANGE) >= 0.0 || excess_loss(X_RANGE) < 0.0 {
            return Err(Error::Infeasible(format!(
                "energy_optimal: no rotor-speed ramp lands from {h} m at {v_td} m/s in {t_f} s"
            )));
        }
        let x = bisect(excess_loss, -X_RANGE, X_RANGE);
        Ok(with_w1(span / t_f * x.exp()))
    }

    /// The touchdown speed it plans [m/s].
    pub fn v_touchdown(&self) -> f64 {
        self.v_touchdown
    }

    /// Whether the landing time was left free (the energy-optimal time) or given.
    pub fn is_free_time(&self) -> bool {
        self.free_time
    }

    /// The coefficients (w0 [rad/s], w1 [rad/s^2]) of the rotor-speed law (1).
    pub fn rotor_law(&self) -> (f64, f64) {
        (self.arc.w0, self.arc.w1)
    }

    /// Rotor speed omega [rad/s] at `s` seconds into the descent (1).
    pub fn omega(&self, s: f64) -> f64 {
        self.arc.omega(s.clamp(0.0, self.t_f))
    }

    /// Total thrust \[N\] at `s` seconds into the descent: m alpha omega^2 (eq 14).
    pub fn thrust(&self, s: f64) -> f64 {
        self.vehicle.thrust_at_omega(self.omega(s))
    }

    /// Rotor energy \[J\] of the descent, the exact integral of c omega^3.
    pub fn energy(&self) -> f64 {
        self.energy_until(self.t_f)
    }

    /// Rotor energy \[J\] over the first `s` seconds of the descent.
    pub fn energy_until(&self, s: f64) -> f64 {
        self.arc.at(s.clamp(0.0, self.t_f)).e
    }

    /// The costates (lambda_z [J/m], lambda_v [J s/m]) at `s`, normalised with the cost's
    /// multiplier 1: lambda_v = -3 c (w0 + w1 s) / (2 alpha), lambda_z = 3 c w1 / (2 alpha).
    pub fn costate(&self, s: f64) -> (f64, f64) {
        let m = &self.arc.model;
        let k = 1.5 * m.c / m.alpha;
        (k * self.arc.w1, -k * (self.arc.w0 + self.arc.w1 * s))
    }

    /// The Hamiltonian c omega^3 + lambda_v (alpha omega^2 - g) + lambda_z v \[W\] at `s`:
    /// constant along the optimum, 0 when the landing time is free, and dE/dt_f otherwise.
    pub fn hamiltonian(&self, s: f64) -> f64 {
        let m = &self.arc.model;
        let w = self.omega(s);
        let (lz, lv) = self.costate(s);
        m.c * w.powi(3) + lv * m.accel(w) + lz * self.arc.at(s).v
    }
}

impl Profile for EnergyOptimal {
    fn kind(&self) -> ProfileKind {
        ProfileKind::EnergyOptimal
    }
    fn descent(&self) -> &Descent {
        &self.descent
    }
    fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }
    fn duration(&self) -> f64 {
        self.t_f
    }
    fn beta(&self) -> Option<f64> {
        None
    }
    fn relative(&self, s: f64) -> Kinematics {
        let n = self.arc.at(s);
        Kinematics {
            z: self.descent.height() + n.dz,
            vz: n.v,
            az: self.arc.model.accel(self.arc.omega(s)),
        }
    }
}
