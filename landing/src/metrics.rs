//! What Table 1 reports about a profile: the landing time to z < 0.01 m, the minimal altitude,
//! and the energy of flying it through the plant.

use crate::error::{Error, Result};
use crate::plant::Plant;
use crate::profiles::Profile;

/// Table 1's landing threshold: the landing is over once z - h_end < 0.01 m.
pub const LANDING_THRESHOLD: f64 = 0.01;

/// Time \[s\] after the start of the descent at which the height above `h_end` first drops below
/// `threshold` \[m\], located by bisection to machine precision. The profiles descend
/// monotonically until they land, so the crossing is unique.
pub fn landing_time(profile: &dyn Profile, threshold: f64) -> Result<f64> {
    let h = profile.descent().height();
    if !(threshold.is_finite() && threshold > 0.0 && threshold < h) {
        return Err(Error::range("threshold", threshold, format!("must be in (0, {h}) m")));
    }
    let (mut lo, mut hi) = (0.0, profile.duration());
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return Ok(hi);
        }
        if profile.relative(mid).z >= threshold {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

/// The smallest height above `h_end` \[m\] over the descent's first `window` seconds, from the
/// samples k `ts` and the window's end (the paper's "minimal altitude"; Table 1's eq 58 value
/// is the height at the end of a 4 s window).
pub fn minimal_altitude(profile: &dyn Profile, ts: f64, window: f64) -> Result<f64> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(Error::range("ts", ts, "must be finite and > 0 s"));
    }
    if !(window.is_finite() && window > 0.0) {
        return Err(Error::range("window", window, "must be finite and > 0 s"));
    }
    let end = window.min(profile.duration());
    let n = (end / ts).floor() as usize;
    let sampled = (0..=n).map(|k| profile.relative(k as f64 * ts).z);
    Ok(sampled.fold(profile.relative(end).z, f64::min))
}

/// Energy \[J\] drawn by the rotors when the plant flies the profile's feedforward thrust
/// open-loop over the first `span` seconds of the descent, in steps of `dt` with the thrust of
/// each step's midpoint (error O(dt^2)).
pub fn open_loop_energy(profile: &dyn Profile, span: f64, dt: f64) -> Result<f64> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::range("dt", dt, "must be finite and > 0 s"));
    }
    if !(span.is_finite() && span > 0.0) {
        return Err(Error::range("span", span, "must be finite and > 0 s"));
    }
    let d = profile.descent();
    let mut plant = Plant::new(*profile.vehicle(), d.h_start, 0.0)?;
    let n = (span / dt).ceil() as usize;
    let step = span / n as f64;
    for k in 0..n {
        let t = d.t_start + (k as f64 + 0.5) * step;
        plant.step(profile.sample(t).thrust_ff, step)?;
    }
    Ok(plant.state().energy)
}
