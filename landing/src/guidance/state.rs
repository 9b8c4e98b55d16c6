//! The guidance as a list of numbers, for an FMU state: everything [`Guidance::step`] reads,
//! so that a restored guidance continues bit for bit.
//!
//! Layout (version 1): the hover estimate (2), the ceiling learner (6), the phase, the three
//! notices raised, the output (13), the shape (tag + 2), the plan (tag + anchor + 11), then the
//! command history (its length + the commands). Booleans and tags are stored as small whole
//! numbers; NaN only where the output has none (`plan_end`) and for a free end time.

use super::plan::{Plan, Shape, PLAN_NUMBERS};
use super::{Guidance, GuidanceConfig, GuidanceOutput, HoverThrust, Phase, ThrustCeiling};
use crate::error::{Error, Result};
use crate::guidance::plan::Outcome;
use crate::profiles::Sample;

/// The layout's version (the first number).
const VERSION: f64 = 1.0;

fn flag(b: bool) -> f64 {
    f64::from(u8::from(b))
}

fn phase_number(p: Phase) -> f64 {
    match p {
        Phase::Before => 0.0,
        Phase::Descent => 1.0,
        Phase::Landed => 2.0,
    }
}

fn outcome_number(o: Option<Outcome>) -> f64 {
    match o {
        None => 0.0,
        Some(Outcome::Planned) => 1.0,
        Some(Outcome::Braking) => 2.0,
        Some(Outcome::Fallback) => 3.0,
        Some(Outcome::Infeasible) => 4.0,
    }
}

/// Reads the numbers in order; every read checks that one is left.
struct Reader<'a> {
    x: &'a [f64],
    at: usize,
}

impl Reader<'_> {
    fn next(&mut self) -> Result<f64> {
        let v = *self.x.get(self.at).ok_or_else(|| bad("the state ends early"))?;
        self.at += 1;
        Ok(v)
    }

    fn finite(&mut self) -> Result<f64> {
        let v = self.next()?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad("a number is not finite"))
        }
    }

    fn whole(&mut self, max: u8) -> Result<u8> {
        let v = self.next()?;
        if v.fract() == 0.0 && (0.0..=f64::from(max)).contains(&v) {
            Ok(v as u8)
        } else {
            Err(bad(&format!("{v} is not a whole number in 0..={max}")))
        }
    }

    fn flag(&mut self) -> Result<bool> {
        Ok(self.whole(1)? == 1)
    }

    fn count(&mut self) -> Result<u64> {
        let v = self.finite()?;
        if v.fract() == 0.0 && (0.0..9.0e15).contains(&v) {
            Ok(v as u64)
        } else {
            Err(bad("a count is not a whole number"))
        }
    }
}

fn bad(why: &str) -> Error {
    Error::Infeasible(format!("not a guidance state: {why}"))
}

impl Guidance {
    /// Everything the guidance needs to continue, as numbers (module docs).
    pub fn to_numbers(&self) -> Vec<f64> {
        let h = &self.hover;
        let c = &self.ceiling;
        let o = &self.out;
        let mut x = vec![VERSION, h.theta, h.variance];
        x.extend([
            c.ceiling,
            c.lagged,
            c.expected,
            c.delivered,
            c.short_for,
            flag(c.saturated),
        ]);
        x.push(phase_number(self.phase));
        x.extend(self.raised.map(flag));
        let s = &o.sample;
        x.extend([s.z, s.vz, s.az, s.thrust_ff, flag(s.landed)]);
        x.extend([
            phase_number(o.phase),
            outcome_number(o.outcome),
            o.hover_thrust,
            o.thrust_ceiling,
        ]);
        x.extend([o.plan_end, o.infeasible_periods as f64, o.fallback_periods as f64]);
        let (tag, [a, b]) = self.shape.map_or((0, [0.0, 0.0]), |s| s.to_numbers());
        x.extend([f64::from(tag), a, b]);
        let (tag, anchor, p) = match &self.plan {
            Some((plan, anchor)) => {
                let (tag, p) = plan.to_numbers();
                (tag, *anchor, p)
            }
            None => (0, 0.0, [0.0; PLAN_NUMBERS]),
        };
        x.extend([f64::from(tag), anchor]);
        x.extend(p);
        x.push(self.commands.len() as f64);
        x.extend(self.commands.iter().copied());
        x
    }

    /// The guidance [`Guidance::to_numbers`] wrote, for `config`; refused (never a panic) when
    /// the numbers are not such a state.
    pub fn from_numbers(config: GuidanceConfig, x: &[f64]) -> Result<Self> {
        let mut g = Guidance::new(config)?;
        let mut r = Reader { x, at: 0 };
        if r.next()? != VERSION {
            return Err(bad("unknown version"));
        }
        g.hover = HoverThrust {
            theta: r.finite()?,
            variance: r.finite()?,
        };
        if !(g.hover.theta > 0.0 && g.hover.variance >= 0.0) {
            return Err(bad("the hover estimate must be positive, its variance >= 0"));
        }
        g.ceiling = ThrustCeiling {
            ceiling: r.finite()?,
            lagged: r.finite()?,
            expected: r.finite()?,
            delivered: r.finite()?,
            short_for: r.finite()?,
            saturated: r.flag()?,
        };
        if !(g.ceiling.ceiling > 0.0 && g.ceiling.short_for >= 0.0) {
            return Err(bad("the ceiling must be positive"));
        }
        let phase = |n: u8| [Phase::Before, Phase::Descent, Phase::Landed][usize::from(n)];
        g.phase = phase(r.whole(2)?);
        g.raised = [r.flag()?, r.flag()?, r.flag()?];
        let sample = Sample {
            z: r.finite()?,
            vz: r.finite()?,
            az: r.finite()?,
            thrust_ff: r.finite()?,
            landed: r.flag()?,
        };
        let out_phase = phase(r.whole(2)?);
        let outcome = match r.whole(4)? {
            0 => None,
            1 => Some(Outcome::Planned),
            2 => Some(Outcome::Braking),
            3 => Some(Outcome::Fallback),
            _ => Some(Outcome::Infeasible),
        };
        let (hover_thrust, thrust_ceiling) = (r.finite()?, r.finite()?);
        let plan_end = r.next()?;
        if plan_end.is_infinite() {
            return Err(bad("plan_end is infinite"));
        }
        g.out = GuidanceOutput {
            sample,
            phase: out_phase,
            outcome,
            hover_thrust,
            thrust_ceiling,
            plan_end,
            infeasible_periods: r.count()?,
            fallback_periods: r.count()?,
        };
        let tag = r.whole(5)?;
        let (a, b) = (r.next()?, r.next()?);
        g.shape = match tag {
            0 => None,
            t => Some(Shape::from_numbers(t, [a, b]).ok_or_else(|| bad("not a shape"))?),
        };
        let tag = r.whole(6)?;
        let anchor = r.finite()?;
        let mut p = [0.0; PLAN_NUMBERS];
        for v in &mut p {
            *v = r.next()?;
        }
        g.plan = match tag {
            0 => None,
            t => Some((
                Plan::from_numbers(&g.config.vehicle, t, &p).ok_or_else(|| bad("not a plan"))?,
                anchor,
            )),
        };
        let n = r.count()?;
        if n != g.commands.len() as u64 {
            return Err(bad("the command history does not fit the delay"));
        }
        for slot in g.commands.iter_mut() {
            *slot = r.finite()?;
        }
        if r.at != x.len() {
            return Err(bad("numbers left over"));
        }
        Ok(g)
    }
}
