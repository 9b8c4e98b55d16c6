//! The best a run's true vehicle could do: the yardsticks of the validation.
//!
//! For a draw of a scenario set the plant is not the nominal vehicle. What it could have done
//! at best is computed from its own parameters with the altitude loop's share of its thrust
//! (`thrust_margin` x its T_max, as the nominal reference is planned): the energy-optimal
//! landing's energy and the minimum-time landing's time, both from rest at h_start to the
//! first instant within [`SETTLING_BAND`] of h_end (the tuner's landing time), so that they
//! compare with a run's `descent_energy` and `landing_time`.

use crate::error::Result;
use crate::scenario::Scenario;
use crate::sim::SETTLING_BAND;
use landing::profiles::{EnergyOptimal, MinimumTime};
use landing::{Descent, Profile, Vehicle};

/// The run's plant with omega_max lowered to the loop's share of its thrust.
pub fn usable_vehicle(s: &Scenario) -> Vehicle {
    let p = s.plant_vehicle();
    Vehicle {
        omega_max: p.omega_max * s.thrust_margin.sqrt(),
        ..p
    }
}

/// The first time \[s\] after the start of `profile`'s descent at which it is within
/// [`SETTLING_BAND`] of its end (it descends monotonically).
fn time_to_band(profile: &dyn Profile) -> f64 {
    let (mut lo, mut hi) = (0.0, profile.duration());
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if profile.relative(mid).z < SETTLING_BAND {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The descent of `s` starting at 0.
fn descent(s: &Scenario) -> Result<Descent> {
    Ok(Descent::new(s.h_start, s.h_end, 0.0)?)
}

/// The least rotor energy \[J\] with which the run's true vehicle could reach h_end + 1 cm from
/// rest at h_start (the energy-optimal landing with its usable thrust).
pub fn optimum_energy(s: &Scenario) -> Result<f64> {
    let p = EnergyOptimal::new(&usable_vehicle(s), descent(s)?, None, None)?;
    Ok(p.energy_until(time_to_band(&p)))
}

/// The least time \[s\] in which the run's true vehicle could reach h_end + 1 cm from rest at
/// h_start (the minimum-time landing with its usable thrust).
pub fn minimum_time(s: &Scenario) -> Result<f64> {
    let p = MinimumTime::new(&usable_vehicle(s), descent(s)?)?;
    Ok(time_to_band(&p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use landing::ProfileKind;

    #[test]
    fn yardsticks_of_the_nominal_vehicle_match_the_profiles_closed_forms() {
        let s = Scenario::paper(ProfileKind::MinimumTime);
        // Minimum time to 1 cm: t_f - sqrt(2 * 0.01 / a2) with the loop's 92 % of T_max.
        let v = usable_vehicle(&s);
        let a1 = v.g;
        let a2 = v.accel_max() - v.g;
        let h = s.h_start - s.h_end;
        let t_f = (2.0 * h * (a1 + a2) / (a1 * a2)).sqrt();
        let by_hand = t_f - (2.0 * SETTLING_BAND / a2).sqrt();
        assert!((minimum_time(&s).expect("time") - by_hand).abs() < 1e-9);
        // A heavier plant needs more energy and more time.
        let mut heavy = s.clone();
        heavy.plant = Some(Vehicle {
            mass: 1.1 * s.vehicle.mass,
            ..s.vehicle
        });
        assert!(optimum_energy(&heavy).expect("e") > optimum_energy(&s).expect("e"));
        assert!(minimum_time(&heavy).expect("t") > minimum_time(&s).expect("t"));
        // The energy to 1 cm is a little less than the whole landing's.
        let whole = EnergyOptimal::new(&v, descent(&s).expect("d"), None, None)
            .expect("p")
            .energy();
        let to_band = optimum_energy(&s).expect("e");
        assert!(to_band < whole && to_band > 0.8 * whole, "{to_band} vs {whole}");
    }
}
