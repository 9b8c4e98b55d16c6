//! Vertical dynamics of the multirotor (eqs 14-22, z up) as a stepper with ground contact and
//! energy.
//!
//! Over one step the commanded total thrust is held. It is saturated to what the rotors can give
//! (omega in [omega_min, omega_max]); with `tau_motor = 0` the rotor speed follows at once (the
//! Simulink model's static motor map), otherwise it follows the first-order lag
//! `tau d(omega)/dt = omega_cmd - omega`. Both cases are integrated in closed form: with
//! `E(s) = exp(-s/tau)` the rotor speed is `omega_c + d E`, so thrust is a quadratic and power a
//! cubic in `E`, and velocity, altitude and energy are their exact integrals.
//!
//! Ground contact: the first time z reaches 0 inside a step is located (exactly for
//! `tau = 0`, a quadratic; by bracketing on 64 sub-intervals and bisection to machine precision
//! otherwise, which could miss only a dip below ground and back shorter than 1/64 of a step). At
//! touchdown z = 0, vz = 0, the impact speed is kept, and the vehicle rests until its thrust
//! exceeds its weight (the lift-off instant is located exactly). Rotor power is spent on the
//! ground too.
//!
//! The impact is an impulse: the ground stops the vehicle in much less than a step. A sampled
//! accelerometer registers it as one large reading (its anti-aliasing filter spreads the impulse
//! over its sample), so the acceleration output `az` of the step that touched down carries it
//! as the impact speed over the step length, on top of the acceleration at the step's end. Without it
//! an estimator driven by the accelerometer would believe the vehicle still descends after it
//! has stopped on the ground.

use crate::error::{Error, Result};
use crate::vehicle::Vehicle;

/// The integrated state of the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Time since the start \[s\].
    pub t: f64,
    /// Altitude above ground z \[m\] (x2 of eq 22).
    pub z: f64,
    /// Vertical velocity vz [m/s], up positive (x1 of eq 21).
    pub vz: f64,
    /// Actual rotor speed omega [rad/s].
    pub omega: f64,
    /// Energy drawn by the rotors since the start \[J\].
    pub energy: f64,
    /// Resting on the ground.
    pub on_ground: bool,
    /// Speed [m/s] (>= 0) at the last touchdown, 0 before any.
    pub touchdown_speed: f64,
    /// Time \[s\] of the last touchdown, if any.
    pub touchdown_time: Option<f64>,
    /// The impact of the last step [m/s^2] (>= 0): the speed the ground took in it over the
    /// step's length (0 in a step without a touchdown).
    pub impact: f64,
}

/// What the plant reports after a step (all at the end of the step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOutput {
    /// Altitude z \[m\].
    pub z: f64,
    /// Vertical velocity vz [m/s].
    pub vz: f64,
    /// Vertical acceleration az [m/s^2] (0 while resting on the ground), plus the impact of a
    /// touchdown in the last step ([`PlantState::impact`]).
    pub az: f64,
    /// Actual total thrust \[N\].
    pub thrust: f64,
    /// Rotor speed [rad/s].
    pub omega: f64,
    /// Rotor power \[W\].
    pub power: f64,
    /// Energy since the start \[J\].
    pub energy: f64,
    /// Resting on the ground.
    pub on_ground: bool,
    /// Speed at the last touchdown [m/s].
    pub touchdown_speed: f64,
}

/// The vertical plant: a [`Vehicle`] and its [`PlantState`].
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    vehicle: Vehicle,
    state: PlantState,
    derived: Derived,
}

/// The vehicle's constants that every step uses, computed once (each exactly as the
/// [`Vehicle`] method of the same name computes it, so the step's numbers do not change).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Derived {
    /// n K_a [N s^2/rad^2]: total thrust per omega^2 (`thrust_at_omega(omega) / omega^2`).
    thrust_per_omega2: f64,
    /// n K_a / m [m/s^2 per (rad/s)^2].
    accel_per_omega2: f64,
    /// [`Vehicle::power_coefficient`].
    power_coefficient: f64,
    /// [`Vehicle::hover_omega`] [rad/s].
    hover_omega: f64,
}

impl Derived {
    fn of(v: &Vehicle) -> Self {
        let thrust_per_omega2 = f64::from(v.n_rotors) * v.k_a();
        Derived {
            thrust_per_omega2,
            accel_per_omega2: thrust_per_omega2 / v.mass,
            power_coefficient: v.power_coefficient(),
            hover_omega: v.hover_omega(),
        }
    }
}

/// Rotor speed over a segment: omega(s) = wc + d E(s), E = exp(-s/tau) (E = 0 for tau = 0).
#[derive(Debug, Clone, Copy)]
struct Rotor {
    wc: f64,
    d: f64,
    tau: f64,
}

impl Rotor {
    /// exp(-s/tau) and its complement 1 - exp(-s/tau), without cancellation.
    #[inline]
    fn decay(&self, s: f64) -> (f64, f64) {
        if self.tau == 0.0 {
            (0.0, 1.0)
        } else {
            lag_decay(s, self.tau)
        }
    }

    #[inline]
    fn omega(&self, s: f64) -> f64 {
        self.wc + self.d * self.decay(s).0
    }

    /// Integral over [0, s] of E^k, k = 1, 2, 3: tau (1 - E^k) / k (0 for tau = 0).
    #[inline]
    fn int_pow(&self, s: f64, k: i32) -> f64 {
        if self.tau == 0.0 {
            return 0.0;
        }
        let one_minus = -(-f64::from(k) * s / self.tau).exp_m1();
        self.tau * one_minus / f64::from(k)
    }

    /// Double integral over [0, s] of E^k: tau (s - tau (1 - E^k)/k) / k.
    #[inline]
    fn int2_pow(&self, s: f64, k: i32) -> f64 {
        if self.tau == 0.0 {
            return 0.0;
        }
        let kf = f64::from(k);
        let one_minus = -(-kf * s / self.tau).exp_m1();
        self.tau * (s - self.tau * one_minus / kf) / kf
    }
}

/// Acceleration over a segment, a(s) = a0 + a1 E + a2 E^2, with its integrals.
#[derive(Debug, Clone, Copy)]
struct Motion {
    rotor: Rotor,
    a0: f64,
    a1: f64,
    a2: f64,
}

impl Motion {
    /// The motion with rotor speed `rotor`, `c` = n K_a / m and gravity `g`.
    #[inline]
    fn new(c: f64, g: f64, rotor: Rotor) -> Self {
        Motion {
            rotor,
            a0: c * rotor.wc * rotor.wc - g,
            a1: 2.0 * c * rotor.wc * rotor.d,
            a2: c * rotor.d * rotor.d,
        }
    }

    #[inline]
    fn accel(&self, s: f64) -> f64 {
        let e = self.rotor.decay(s).0;
        self.a0 + e * (self.a1 + e * self.a2)
    }

    /// (z, vz) after `s` seconds of free flight from (z0, v0).
    #[inline]
    fn advance(&self, z0: f64, v0: f64, s: f64) -> (f64, f64) {
        let r = &self.rotor;
        let v = v0 + self.a0 * s + self.a1 * r.int_pow(s, 1) + self.a2 * r.int_pow(s, 2);
        let z = z0 + v0 * s + 0.5 * self.a0 * s * s + self.a1 * r.int2_pow(s, 1) + self.a2 * r.int2_pow(s, 2);
        (z, v)
    }

    /// First s in (0, span] where z reaches 0 descending, if any.
    #[inline]
    fn touchdown(&self, z0: f64, v0: f64, span: f64) -> Option<f64> {
        if self.rotor.tau == 0.0 {
            return first_root_quadratic(0.5 * self.a0, v0, z0, span);
        }
        // The acceleration is monotone in s (omega is), so its smaller end bounds z from below.
        let a_lo = self.accel(0.0).min(self.accel(span));
        first_root_quadratic(0.5 * a_lo, v0, z0, span)?;
        const PIECES: usize = 64;
        let z_at = |s: f64| self.advance(z0, v0, s).0;
        let mut lo = 0.0;
        for i in 1..=PIECES {
            let hi = span * i as f64 / PIECES as f64;
            if z_at(hi) <= 0.0 {
                return Some(bisect_last_positive(z_at, lo, hi));
            }
            lo = hi;
        }
        None
    }
}

/// [`Rotor::decay`] of a motor lag `tau` > 0. Out of line: inlined, the compiler evaluates
/// the exponential before the `tau == 0` test (it may, the intrinsic has no side effects), so the
/// static motor map would pay for one exp per step it does not use.
#[inline(never)]
fn lag_decay(s: f64, tau: f64) -> (f64, f64) {
    let x = -s / tau;
    (x.exp(), -x.exp_m1())
}

/// Touchdown of state `s` with velocity `vz`, `after` seconds into the current step of `h`
/// seconds.
#[inline]
fn land(s: &mut PlantState, vz: f64, after: f64, h: f64) {
    s.z = 0.0;
    s.vz = 0.0;
    s.on_ground = true;
    s.touchdown_speed = (-vz).max(0.0);
    s.touchdown_time = Some(s.t + after);
    s.impact += s.touchdown_speed / h;
}

/// The overflow refusal of [`Plant::advance`] (out of line: the step's common path only tests).
#[cold]
fn overflow(h: f64, out: &PlantOutput) -> Error {
    Error::Infeasible(format!("the step of {h} s overflows: {out:?}"))
}

/// Smallest root s in (0, span] of a s^2 + b s + c = 0 with c >= 0 (the descending crossing),
/// by the cancellation-free quadratic formula.
#[inline]
fn first_root_quadratic(a: f64, b: f64, c: f64, span: f64) -> Option<f64> {
    // On [0, span], a s^2 + b s + c >= c - |b| span - |a| span^2. Clearly above zero (the
    // common case, a step in flight well above the ground), it has no root there, and the
    // formula below could only produce one where the polynomial is within rounding of zero
    // (the formula is backward stable), so it would return None too: skip its square root and
    // divisions. A unit test compares both on near-critical coefficients.
    if c - b.abs() * span - a.abs() * span * span > 1e-6 * c {
        return None;
    }
    roots_in_span(a, b, c, span)
}

/// [`first_root_quadratic`] computed in full.
fn roots_in_span(a: f64, b: f64, c: f64, span: f64) -> Option<f64> {
    if c <= 0.0 {
        // Starting on the ground plane: a crossing now if moving or accelerating down.
        return (b < 0.0 || (b == 0.0 && a < 0.0)).then_some(0.0);
    }
    let roots = if a == 0.0 {
        [-c / b, f64::NAN]
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return None;
        }
        let q = -0.5 * (b + disc.sqrt().copysign(b));
        [q / a, c / q]
    };
    roots
        .into_iter()
        .filter(|s| s.is_finite() && *s > 0.0 && *s <= span)
        .min_by(f64::total_cmp)
}

/// With f(lo) > 0 >= f(hi): the crossing, bisected until the interval cannot shrink.
fn bisect_last_positive(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return hi;
        }
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

impl Plant {
    /// A plant at altitude `z0` \[m\] (>= 0) with velocity `vz0` [m/s], rotors at hover speed.
    /// At `z0 = 0` with `vz0 <= 0` it starts resting on the ground.
    pub fn new(vehicle: Vehicle, z0: f64, vz0: f64) -> Result<Self> {
        vehicle.validate()?;
        if !(z0.is_finite() && z0 >= 0.0) {
            return Err(Error::range("z0", z0, "must be finite and >= 0 m"));
        }
        if !vz0.is_finite() {
            return Err(Error::range("vz0", vz0, "must be finite (m/s)"));
        }
        let on_ground = z0 == 0.0 && vz0 <= 0.0;
        let derived = Derived::of(&vehicle);
        let omega = derived.hover_omega;
        Ok(Plant {
            vehicle,
            derived,
            state: PlantState {
                t: 0.0,
                z: z0,
                vz: if on_ground { 0.0 } else { vz0 },
                omega,
                energy: 0.0,
                on_ground,
                touchdown_speed: 0.0,
                touchdown_time: None,
                impact: 0.0,
            },
        })
    }

    /// A plant resumed from a saved `state` (as an FMU restores its state); the state must be
    /// one a plant can be in: finite, z >= 0, at rest (z = vz = 0) when on the ground, omega in
    /// the rotor range.
    pub fn from_state(vehicle: Vehicle, state: PlantState) -> Result<Self> {
        vehicle.validate()?;
        let s = &state;
        let finite = [s.t, s.z, s.vz, s.omega, s.energy, s.touchdown_speed, s.impact]
            .iter()
            .all(|x| x.is_finite())
            && s.touchdown_time.is_none_or(f64::is_finite);
        if !finite || s.z < 0.0 || s.energy < 0.0 || s.touchdown_speed < 0.0 || s.impact < 0.0 {
            return Err(Error::Infeasible(format!("not a plant state: {state:?}")));
        }
        if s.on_ground && (s.z != 0.0 || s.vz != 0.0) {
            return Err(Error::Infeasible(format!("on the ground but moving: {state:?}")));
        }
        if !(vehicle.omega_min..=vehicle.omega_max).contains(&s.omega) {
            return Err(Error::range("omega", s.omega, "must be within the rotor range"));
        }
        Ok(Plant {
            vehicle,
            state,
            derived: Derived::of(&vehicle),
        })
    }

    /// The vehicle.
    #[inline]
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The current state.
    #[inline]
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// The rotor-speed command [rad/s] that thrust `thrust_cmd` \[N\] saturates to.
    #[inline]
    pub fn omega_command(&self, thrust_cmd: f64) -> f64 {
        let v = &self.vehicle;
        // Vehicle::omega_at_thrust with its constant computed once.
        (thrust_cmd.max(0.0) / self.derived.thrust_per_omega2)
            .sqrt()
            .clamp(v.omega_min, v.omega_max)
    }

    /// Holds the total thrust command `thrust_cmd` \[N\] for `h` seconds, advances the state and
    /// returns the outputs then ([`Plant::advance`] and [`Plant::output`]).
    #[inline]
    pub fn step(&mut self, thrust_cmd: f64, h: f64) -> Result<PlantOutput> {
        self.advance(thrust_cmd, h)?;
        Ok(self.output())
    }

    /// Holds the total thrust command `thrust_cmd` \[N\] for `h` seconds and advances the state.
    /// A step whose result is not finite (a legal but huge `h` overflows the closed forms)
    /// fails and leaves the plant as it was, so every output stays finite.
    #[inline]
    pub fn advance(&mut self, thrust_cmd: f64, h: f64) -> Result<()> {
        if !thrust_cmd.is_finite() {
            return Err(Error::range("thrust_cmd", thrust_cmd, "must be finite (N)"));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::range("h", h, "step size must be finite and > 0 s"));
        }
        // Stepped in place, with a copy to go back to: building the new state in a local and
        // copying it over stalls on the copy (store forwarding, measured with perf).
        let before = self.state;
        self.advance_state(thrust_cmd, h);
        let o = self.output();
        let finite = [o.z, o.vz, o.az, o.thrust, o.omega, o.power, o.energy, o.touchdown_speed]
            .iter()
            .all(|x| x.is_finite())
            && self.state.t.is_finite();
        if !finite {
            self.state = before;
            return Err(overflow(h, &o));
        }
        Ok(())
    }

    /// Holds `thrust_cmd` \[N\] for `h` seconds (both finite, `h` > 0): the state then.
    #[inline]
    fn advance_state(&mut self, thrust_cmd: f64, h: f64) {
        let v = self.vehicle;
        let wc = self.omega_command(thrust_cmd);
        let s = &mut self.state;
        let mut rotor = Rotor {
            wc,
            d: if v.tau_motor == 0.0 { 0.0 } else { s.omega - wc },
            tau: v.tau_motor,
        };
        let k = self.derived;
        s.energy += Self::energy(k.power_coefficient, &rotor, h);
        s.impact = 0.0;
        let mut left = h;
        // At most: flight -> touchdown -> rest -> lift-off -> flight.
        for _ in 0..4 {
            if left <= 0.0 {
                break;
            }
            let span = if s.on_ground {
                match Self::lift_off(&rotor, k.hover_omega, left) {
                    Some(span) => {
                        s.on_ground = false;
                        span
                    }
                    None => left,
                }
            } else {
                let motion = Motion::new(k.accel_per_omega2, v.g, rotor);
                match motion.touchdown(s.z, s.vz, left) {
                    Some(span) => {
                        let (_, vz) = motion.advance(s.z, s.vz, span);
                        land(s, vz, h - left + span, h);
                        span
                    }
                    None => {
                        let (z, vz) = motion.advance(s.z, s.vz, left);
                        if z < 0.0 {
                            // A crossing lost to rounding (only with extreme inputs): land at the end.
                            land(s, vz, h, h);
                        } else {
                            s.z = z;
                            s.vz = vz;
                        }
                        left
                    }
                }
            };
            let omega = rotor.omega(span);
            rotor.d = if v.tau_motor == 0.0 { 0.0 } else { omega - wc };
            left -= span;
        }
        s.omega = rotor.omega(0.0);
        s.t += h;
    }

    /// The outputs for the current state.
    #[inline]
    pub fn output(&self) -> PlantOutput {
        let v = &self.vehicle;
        let s = &self.state;
        let k = &self.derived;
        // Vehicle::thrust_at_omega and power_at_omega with their constants computed once.
        let thrust = k.thrust_per_omega2 * s.omega * s.omega;
        let az = if s.on_ground { 0.0 } else { thrust / v.mass - v.g } + s.impact;
        PlantOutput {
            z: s.z,
            vz: s.vz,
            az,
            thrust,
            omega: s.omega,
            power: k.power_coefficient * s.omega.powi(3),
            energy: s.energy,
            on_ground: s.on_ground,
            touchdown_speed: s.touchdown_speed,
        }
    }

    /// Energy \[J\] over [0, h]: the integral of c (wc + d E)^3.
    #[inline]
    fn energy(power_coefficient: f64, r: &Rotor, h: f64) -> f64 {
        let (wc, d) = (r.wc, r.d);
        let integral = wc.powi(3) * h
            + 3.0 * wc * wc * d * r.int_pow(h, 1)
            + 3.0 * wc * d * d * r.int_pow(h, 2)
            + d.powi(3) * r.int_pow(h, 3);
        power_coefficient * integral
    }

    /// When, within `span`, a resting vehicle's thrust first exceeds its weight.
    #[inline]
    fn lift_off(r: &Rotor, hover: f64, span: f64) -> Option<f64> {
        let w0 = r.omega(0.0);
        if w0 > hover {
            return Some(0.0);
        }
        if r.tau == 0.0 || r.wc <= hover {
            return None;
        }
        // wc + d E(s) = hover with d < 0 < wc - hover.
        let s = -r.tau * ((hover - r.wc) / r.d).ln();
        (s <= span).then_some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A xorshift stream of uniform numbers in [0, 1).
    fn uniforms(mut x: u64) -> impl FnMut() -> f64 {
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn a_step_that_overflows_fails_and_keeps_the_state() {
        let mut p = Plant::new(Vehicle::rolling_spider(), 2.0, 0.0).expect("plant");
        p.step(0.7, 0.005).expect("a normal step");
        let before = p.clone();
        let err = p.step(0.7, 1e300).expect_err("energy overflows");
        assert!(err.to_string().contains("overflows"), "{err}");
        assert_eq!(p, before);
        assert!(p.step(0.7, 0.005).is_ok());
    }

    #[test]
    fn a_step_whose_power_overflows_fails_though_its_state_is_finite() {
        // A vehicle far outside the Rolling Spider's ranges (Vehicle::validate bounds neither r
        // nor omega_max): rotor power c omega^3 just past f64::MAX, its energy over 5 ms finite.
        let v = Vehicle {
            r: 1000.0,
            omega_max: 1e100,
            ..Vehicle::rolling_spider()
        };
        let c = v.power_coefficient();
        let omega = (f64::MAX / c).cbrt() * 1.1_f64.cbrt();
        assert!(omega < v.omega_max && (c * omega.powi(3)).is_infinite());
        let mut p = Plant::new(v, 2.0, 0.0).expect("plant");
        let before = p.clone();
        let err = p.step(v.thrust_at_omega(omega), 0.005).expect_err("power overflows");
        assert!(err.to_string().contains("overflows"), "{err}");
        assert_eq!(p, before);
    }

    #[test]
    fn the_quick_rejection_agrees_with_the_full_root_search() {
        let mut u = uniforms(0x2545_F491_4F6C_DD1D);
        let mut skipped = 0;
        for i in 0..2_000_000 {
            let span = [0.005, 0.0005, 0.05][i % 3] * (0.5 + u());
            let a = match i % 7 {
                0 => 0.0,
                1 => (u() - 0.5) * 1e-9,
                _ => (u() - 0.5) * 100.0,
            };
            let b = match i % 5 {
                0 => 0.0,
                1 => -0.0,
                _ => (u() - 0.5) * 20.0,
            };
            // c placed around the edge of the quick test, from well inside to well outside.
            let edge = b.abs() * span + a.abs() * span * span;
            let c = match i % 4 {
                0 => edge * (1.0 + 1e-6 * (1.0 + 4.0 * u())),
                1 => edge * (1.0 + 1e-3 * u()),
                2 => edge * (1.0 + 10.0 * u()),
                _ => 5.0 * u(),
            };
            if c - edge > 1e-6 * c {
                skipped += 1;
            }
            let quick = first_root_quadratic(a, b, c, span);
            let full = roots_in_span(a, b, c, span);
            assert_eq!(
                quick.map(f64::to_bits),
                full.map(f64::to_bits),
                "a {a:e} b {b:e} c {c:e} span {span:e}"
            );
        }
        assert!(skipped > 1_000_000, "the quick test must be exercised: {skipped}");
    }
}
