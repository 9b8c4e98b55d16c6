//! Each profile against independent facts: boundary conditions, its own ODE by finite
//! differences, the Euler-Lagrange/Pontryagin equation it should solve, thrust limits, and the
//! minimum-time profile flown open-loop through the plant.

use landing::profiles::{MinimumEnergy, MinimumTime, VelocityPenalized, VelocityPenalizedPaper};
use landing::{build, Descent, Plant, Profile, ProfileKind, ProfileOptions, Vehicle};

fn rs() -> Vehicle {
    Vehicle::rolling_spider()
}

fn all(v: &Vehicle, d: Descent) -> Vec<Box<dyn Profile>> {
    ProfileKind::ALL
        .iter()
        .map(|&k| build(k, v, d, ProfileOptions::default()).unwrap())
        .collect()
}

#[test]
fn boundary_conditions_and_holds() {
    let v = rs();
    let d = Descent::new(2.0, 0.5, 1.0).unwrap();
    for p in all(&v, d) {
        let name = p.kind();
        let start = p.relative(0.0);
        assert!(
            (start.z - 1.5).abs() < 1e-12 && start.vz.abs() < 1e-12,
            "{name} start {start:?}"
        );
        let end = p.relative(p.duration());
        assert!(end.z.abs() < 1e-9, "{name} end z {}", end.z);
        if p.kind() != ProfileKind::VelocityPenalizedPaper {
            assert!(end.vz.abs() < 1e-9, "{name} end vz {}", end.vz);
        }
        assert_eq!(p.sample(0.3).z, 2.0);
        assert_eq!(p.sample(0.3).thrust_ff, v.hover_thrust());
        let after = p.sample(1.0 + p.duration() + 0.1);
        assert!(after.landed && after.z == 0.5 && after.vz == 0.0);
        assert!(!p.sample(1.0 + 0.5 * p.duration()).landed);
    }
}

#[test]
fn finite_differences_of_z_give_vz_and_az() {
    let v = rs();
    for h in [0.7, 2.0, 4.5] {
        for p in all(&v, Descent::landing(h).unwrap()) {
            let e = 1e-5;
            for i in 1..40 {
                let s = p.duration() * i as f64 / 40.0;
                let (a, b, c) = (p.relative(s - e), p.relative(s), p.relative(s + e));
                let vz = (c.z - a.z) / (2.0 * e);
                let az = (c.vz - a.vz) / (2.0 * e);
                let az2 = (c.z - 2.0 * b.z + a.z) / (e * e);
                let tol = 1e-5 * (1.0 + b.az.abs());
                // The minimum-time switch is a kink in vz: skip samples that straddle it.
                let straddles = p.kind() == ProfileKind::MinimumTime
                    && (MinimumTime::new(&v, Descent::landing(h).unwrap())
                        .unwrap()
                        .switch_time()
                        - s)
                        .abs()
                        < 2.0 * e;
                if straddles {
                    continue;
                }
                assert!(
                    (vz - b.vz).abs() < 1e-6 * (1.0 + b.vz.abs()),
                    "{} h {h} s {s}: vz {vz} vs {}",
                    p.kind(),
                    b.vz
                );
                assert!((az - b.az).abs() < tol, "{} h {h} s {s}: az {az} vs {}", p.kind(), b.az);
                assert!(
                    (az2 - b.az).abs() < 1e-2 * (1.0 + b.az.abs()),
                    "{} h {h}: z'' {az2} vs {}",
                    p.kind(),
                    b.az
                );
            }
        }
    }
}

#[test]
fn thrust_stays_within_the_rotor_range() {
    let v = rs();
    for h in [0.5, 1.0, 2.0, 3.5, 5.0] {
        for p in all(&v, Descent::landing(h).unwrap()) {
            for i in 0..=2000 {
                let t = p.duration() * i as f64 / 2000.0;
                let f = p.sample(t).thrust_ff;
                assert!(
                    f >= -1e-12 && f <= v.thrust_max() * (1.0 + 1e-12),
                    "{} h {h} t {t}: {f}",
                    p.kind()
                );
            }
        }
    }
}

/// Central differences of order 2 of f at s (step e).
fn d2(f: &dyn Fn(f64) -> f64, s: f64, e: f64) -> f64 {
    (f(s + e) - 2.0 * f(s) + f(s - e)) / (e * e)
}

#[test]
fn minimum_energy_solves_its_pontryagin_equation() {
    // 0 = C x1''' + (x2 - h_e), with x1 = vz: C az'' + z - h_e = 0 (Section 6, shifted ground).
    let v = rs();
    let h = 2.0;
    let p = MinimumEnergy::new(&v, Descent::landing(h).unwrap(), None).unwrap();
    let c = p.beta().unwrap() / v.alpha().powi(2);
    let h_e = h / (1.0 + std::f64::consts::PI.exp());
    let az = |s: f64| p.relative(s).az;
    for i in 1..20 {
        let s = p.duration() * i as f64 / 20.0;
        let r = c * d2(&az, s, 1e-3) + p.relative(s).z - h_e;
        assert!(r.abs() < 1e-5, "s {s}: residual {r}");
    }
}

#[test]
fn velocity_penalized_solves_euler_poisson_and_its_cost_is_the_integral() {
    // gamma z'''' - z'' = 0 (eq 52 with the corrected gamma = beta/alpha^2): gamma az'' = az.
    let v = rs();
    let beta = 1e-13;
    let p = VelocityPenalized::new(&v, Descent::landing(2.0).unwrap(), Some(beta), None).unwrap();
    let gamma = beta / v.alpha().powi(2);
    let az = |s: f64| p.relative(s).az;
    for i in 1..20 {
        let s = p.duration() * i as f64 / 20.0;
        let r = gamma * d2(&az, s, 1e-3) - az(s);
        assert!(r.abs() < 1e-4 * (1.0 + az(s).abs()), "s {s}: residual {r}");
    }
    // J = integral of vz^2 + beta u^2, u = (az + g)/alpha, by Simpson's rule.
    let n = 20_000;
    let dt = p.duration() / n as f64;
    let f = |s: f64| {
        let k = p.relative(s);
        let u = (k.az + v.g) / v.alpha();
        k.vz * k.vz + beta * u * u
    };
    let j: f64 = (0..n)
        .map(|i| {
            let a = i as f64 * dt;
            dt / 6.0 * (f(a) + 4.0 * f(a + 0.5 * dt) + f(a + dt))
        })
        .sum();
    assert!((j - p.cost()).abs() < 1e-9 * j, "{j} vs {}", p.cost());
}

#[test]
fn velocity_penalized_free_optimum_minimises_the_cost() {
    // Golden-section search of J(t_f) on a vehicle strong enough for the free optimum.
    let v = Vehicle {
        omega_max: 4000.0,
        ..rs()
    };
    let d = Descent::landing(2.0).unwrap();
    let j = |t: f64| VelocityPenalized::cost_at(&v, 2.0, 1e-13, t);
    let (mut a, mut b) = (1.5, 3.0);
    let r = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let (c, e) = (b - r * (b - a), a + r * (b - a));
        if j(c) < j(e) {
            b = e
        } else {
            a = c
        }
    }
    let free = VelocityPenalized::new(&v, d, Some(1e-13), None).unwrap();
    assert!(
        (0.5 * (a + b) - free.duration()).abs() < 1e-6,
        "{} vs {}",
        0.5 * (a + b),
        free.duration()
    );
    // Its end thrust is 2 m g and its start thrust 0.
    assert!((free.relative(0.0).az + v.g).abs() < 1e-9);
    assert!((free.relative(free.duration()).az - v.g).abs() < 1e-9);
}

#[test]
fn velocity_penalized_is_lengthened_to_fit_t_max() {
    let v = rs();
    let d = Descent::landing(2.0).unwrap();
    let p = VelocityPenalized::new(&v, d, Some(1e-13), None).unwrap();
    let free = VelocityPenalized::free_optimum_time(&v, 2.0, 1e-13);
    assert!(p.duration() > free);
    let peak = v.mass * (p.relative(p.duration()).az + v.g);
    assert!((peak - v.thrust_max()).abs() < 1e-9, "{peak}");
    let err = VelocityPenalized::new(&v, d, Some(1e-13), Some(0.99 * p.duration()))
        .unwrap_err()
        .to_string();
    assert!(err.contains("T_max") && err.contains("too short"), "{err}");
}

#[test]
fn velocity_penalized_tends_to_the_cubic() {
    let v = rs();
    let h = 2.0;
    let p = VelocityPenalized::new(&v, Descent::landing(h).unwrap(), Some(1e-3), Some(1.2)).unwrap();
    for i in 0..=20 {
        let s = i as f64 / 20.0;
        let cubic = h * (1.0 - 3.0 * s * s + 2.0 * s * s * s);
        let z = p.relative(s * p.duration()).z;
        assert!((z - cubic).abs() < 1e-5, "s {s}: {z} vs {cubic}");
    }
}

#[test]
fn paper_eq58_starts_at_its_feasibility_edge() {
    let v = rs();
    let p = VelocityPenalizedPaper::new(&v, Descent::landing(2.0).unwrap(), None).unwrap();
    assert!((p.relative(0.0).az + v.g).abs() < 1e-12, "starts with zero thrust");
    let below = p.beta().unwrap() * 0.999;
    let e = VelocityPenalizedPaper::new(&v, Descent::landing(2.0).unwrap(), Some(below))
        .unwrap_err()
        .to_string();
    assert!(e.contains("beta") && e.contains("feasibility edge"), "{e}");
    assert!(VelocityPenalizedPaper::new(&v, Descent::landing(5.3).unwrap(), None).is_err());
}

#[test]
fn minimum_time_flown_open_loop_lands_at_rest() {
    let v = rs();
    let p = MinimumTime::new(&v, Descent::landing(2.0).unwrap()).unwrap();
    let mut plant = Plant::new(v, 2.0, 0.0).unwrap();
    let t_s = p.switch_time();
    plant.step(p.sample(0.5 * t_s).thrust_ff, t_s).unwrap();
    let out = plant
        .step(p.sample(0.5 * (t_s + p.duration())).thrust_ff, p.duration() - t_s)
        .unwrap();
    assert!(out.z.abs() < 1e-9 && out.vz.abs() < 1e-9, "{out:?}");
    // The braking arc ends tangent to the ground (z and vz both 0 at t_f, within rounding:
    // 7e-16 m above it here, so no touchdown is recorded yet); with the motors cut the plant
    // must touch down at once, at rest. 1e-9 m too high would land 1.4e-5 s late at 1.4e-4 m/s.
    let out = plant.step(0.0, 0.005).unwrap();
    assert!(out.on_ground && out.z == 0.0 && out.vz == 0.0, "{out:?}");
    let touchdown = plant.state().touchdown_time.expect("the plant recorded no touchdown");
    assert!(
        (touchdown - p.duration()).abs() < 1e-6,
        "touchdown at {touchdown} s, t_f = {} s",
        p.duration()
    );
    assert!(out.touchdown_speed < 1e-6, "touchdown at {} m/s", out.touchdown_speed);
}

#[test]
fn minimum_energy_beta_below_the_edge_is_refused() {
    let v = rs();
    let d = Descent::landing(2.0).unwrap();
    let e = MinimumEnergy::new(&v, d, Some(2.0e-13)).unwrap_err().to_string();
    assert!(e.contains("beta") && e.contains("2.944"), "{e}");
    assert!(MinimumEnergy::new(&v, d, Some(f64::NAN)).is_err());
    assert!(MinimumEnergy::new(&v, d, Some(1e-12)).is_ok());
    let e = build(
        ProfileKind::MinimumTime,
        &v,
        d,
        ProfileOptions {
            beta: Some(1e-13),
            ..ProfileOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("beta"), "{e}");
}

#[test]
fn each_profile_reports_what_it_was_built_from() {
    // Not the default vehicle (which is the Rolling Spider), and a descent that starts late and
    // ends above the ground.
    let v = Vehicle {
        mass: 0.08,
        omega_max: 2800.0,
        ..rs()
    };
    let d = Descent::new(3.0, 0.5, 1.5).unwrap();
    for kind in ProfileKind::ALL {
        let p = build(kind, &v, d, ProfileOptions::default()).unwrap();
        assert_eq!(p.kind(), kind);
        assert_eq!(p.descent(), &d, "{kind}");
        assert_eq!(p.vehicle(), &v, "{kind}");
        match kind {
            ProfileKind::MinimumTime | ProfileKind::EnergyOptimal => assert_eq!(p.beta(), None, "{kind}"),
            _ => assert!(
                p.beta().is_some_and(|b| b.is_finite() && b > 0.0),
                "{kind}: {:?}",
                p.beta()
            ),
        }
        for i in 0..=10 {
            let s = p.sample(d.t_start + p.duration() * i as f64 / 10.0);
            assert_eq!(s.thrust_ff, v.mass * (s.az + v.g), "{kind}: this vehicle's m (az + g)");
        }
    }
    for (kind, beta) in [
        (ProfileKind::MinimumEnergy, 1e-12),
        (ProfileKind::VelocityPenalized, 2e-13),
    ] {
        let options = ProfileOptions {
            beta: Some(beta),
            ..ProfileOptions::default()
        };
        assert_eq!(build(kind, &v, d, options).unwrap().beta(), Some(beta), "{kind}");
    }
}

#[test]
fn minimum_time_brakes_from_the_switch_on() {
    // Right-continuous like Profile::sample: at t_s the braking arc has begun (z and vz are
    // continuous there, az jumps from -(g - T_min/m) to T_max/m - g).
    let v = rs();
    let p = MinimumTime::new(&v, Descent::landing(2.0).unwrap()).unwrap();
    let t_s = p.switch_time();
    let (before, at) = (p.relative(t_s.next_down()), p.relative(t_s));
    assert_eq!(before.az, -v.g, "free fall before t_s");
    assert_eq!(at.az, v.accel_max() - v.g, "full thrust at t_s");
    assert!((before.z - at.z).abs() < 1e-12 && (before.vz - at.vz).abs() < 1e-12);
}

/// The largest az of `p` over its descent, sampled every 0.1 ms.
fn peak_az(p: &dyn Profile) -> f64 {
    let n = (p.duration() / 1e-4) as usize;
    (0..=n)
        .map(|i| p.relative(p.duration() * i as f64 / n as f64).az)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn minimum_energy_is_refused_where_its_braking_needs_more_than_t_max() {
    // A weak vehicle (T_max = 1.15 m g: 1.47 m/s^2 of braking) with the Rolling Spider's alpha.
    // The false-zero curve's peak az falls as 1/sqrt(beta) (its shape depends on alpha only), so
    // from the peak sampled at one beta, the beta whose peak is exactly the braking limit
    // follows; 5 % either side of it must be accepted and refused.
    let strong = rs();
    let weak = Vehicle {
        omega_max: (1.15 * strong.hover_thrust() / strong.thrust_at_omega(1.0)).sqrt(),
        ..strong
    };
    let limit = weak.accel_max() - weak.g;
    assert!((limit / weak.g - 0.15).abs() < 1e-9);
    let d = Descent::landing(2.0).unwrap();
    let edge = MinimumEnergy::new(&strong, d, None).unwrap();
    let beta_at_limit = edge.beta().unwrap() * (peak_az(&edge) / limit).powi(2);
    let e = MinimumEnergy::new(&weak, d, None).unwrap_err().to_string();
    assert!(e.contains("above T_max"), "{e}");
    let e = MinimumEnergy::new(&weak, d, Some(0.95 * beta_at_limit))
        .unwrap_err()
        .to_string();
    assert!(e.contains("above T_max"), "{e}");
    let p = MinimumEnergy::new(&weak, d, Some(1.05 * beta_at_limit)).expect("within T_max");
    assert!(
        peak_az(&p) < limit && peak_az(&p) > 0.9 * limit,
        "{} vs {limit}",
        peak_az(&p)
    );
}

#[test]
fn minimum_energy_edge_leaves_room_for_the_minimum_thrust() {
    // With omega_min > 0 the rotors cannot fall freely: beta* = (alpha D / (g - T_min/m))^2, and
    // the profile at beta* starts at exactly the least thrust, T_min.
    let v = Vehicle {
        omega_min: 0.3 * rs().omega_max,
        ..rs()
    };
    let d = Descent::landing(2.0).unwrap();
    let p = MinimumEnergy::new(&v, d, None).unwrap();
    let start = p.sample(0.0);
    assert!(
        (start.thrust_ff - v.thrust_min()).abs() < 1e-9 * v.thrust_min(),
        "start thrust {} vs T_min {}",
        start.thrust_ff,
        v.thrust_min()
    );
    let free_fall_edge = landing::profiles::beta_star(&rs(), 2.0);
    assert!(
        p.beta().unwrap() > 1.1 * free_fall_edge,
        "{:?} vs {free_fall_edge}",
        p.beta()
    );
    let e = MinimumEnergy::new(&v, d, Some(0.99 * p.beta().unwrap())).unwrap_err();
    assert!(e.to_string().contains("beta"), "{e}");
}

#[test]
fn profile_kinds_have_the_fmu_enumerations_names() {
    let names = [
        "minimum_time",
        "minimum_energy",
        "velocity_penalized",
        "velocity_penalized_paper",
        "energy_optimal",
    ];
    for (kind, name) in ProfileKind::ALL.into_iter().zip(names) {
        assert_eq!(kind.as_str(), name);
        assert_eq!(kind.to_string(), name);
        assert_eq!(name.parse::<ProfileKind>(), Ok(kind));
        assert_eq!(name.replace('_', "-").parse::<ProfileKind>(), Ok(kind));
    }
    let e = "minimum".parse::<ProfileKind>().unwrap_err();
    assert!(e.contains("'minimum'") && names.iter().all(|n| e.contains(n)), "{e}");
}

#[test]
fn a_sample_at_t_start_is_the_descents_first_value() {
    // Right-continuous: the hold of h_start ends at t_start, where the descent's own z, vz and
    // az (and the feedforward m (az + g) that flies it) begin; free fall for minimum time.
    let v = rs();
    let d = Descent::new(2.0, 0.5, 1.0).unwrap();
    for p in all(&v, d) {
        let (at, first) = (p.sample(1.0), p.relative(0.0));
        assert_eq!(
            (at.z, at.vz, at.az),
            (0.5 + first.z, first.vz, first.az),
            "{}",
            p.kind()
        );
        assert_eq!(at.thrust_ff, v.mass * (first.az + v.g), "{}", p.kind());
        let before = p.sample(1.0f64.next_down());
        assert_eq!((before.z, before.vz, before.az), (2.0, 0.0, 0.0), "{}", p.kind());
    }
    let p = MinimumTime::new(&v, d).unwrap();
    assert_eq!(p.sample(1.0).thrust_ff, 0.0, "minimum time falls freely from t_start");
}

#[test]
fn a_descent_longer_than_a_day_or_of_no_time_is_refused() {
    let v = rs();
    let d = Descent::landing(2.0).unwrap();
    // The false-zero touchdown pi/psi grows as beta^(1/4): about 4.5 days at beta = 1e8.
    let e = MinimumEnergy::new(&v, d, Some(1e8)).unwrap_err().to_string();
    assert!(e.contains("would last") && e.contains("86400"), "{e}");
    assert!(MinimumEnergy::new(&v, d, Some(1e5)).is_ok(), "about 15 hours");
    let e = VelocityPenalized::new(&v, d, None, Some(1e5)).unwrap_err().to_string();
    assert!(e.contains("would last"), "{e}");
    assert!(VelocityPenalized::new(&v, d, None, Some(8e4)).is_ok());
    // The smallest positive t_land: with beta = 1e-6 (k < 1) the duration k t / 2 x 2 / k
    // underflows to 0 s, which is refused as such (the profile after it would be NaN).
    let e = VelocityPenalized::new(&v, d, Some(1e-6), Some(f64::from_bits(1)))
        .unwrap_err()
        .to_string();
    assert!(e.contains("would last 0e0 s"), "{e}");
}

#[test]
fn a_velocity_penalized_landing_too_short_names_the_limit_it_breaks() {
    // With a large beta (1e-6) the profile is the cubic h (1 - 3 s^2 + 2 s^3), whose braking
    // and falling peaks are both 6 h / t_f^2: above g (free fall, the lower limit) for
    // t_f = 1 s, between T_max/m - g = 9.40 m/s^2 and g for 1.12 s, within both for 1.2 s.
    let v = rs();
    let d = Descent::landing(2.0).unwrap();
    let with = |t: f64| VelocityPenalized::new(&v, d, Some(1e-6), Some(t));
    let e = with(1.0).unwrap_err().to_string();
    assert!(
        e.contains("below the rotors' minimum") && e.contains("t_land = 1 s is too short"),
        "{e}"
    );
    let e = with(1.12).unwrap_err().to_string();
    assert!(
        e.contains("above T_max") && e.contains("t_land = 1.12 s is too short"),
        "{e}"
    );
    let p = with(1.2).expect("within the thrust range");
    let peak = peak_az(&p);
    assert!((peak - 12.0 / 1.44).abs() < 1e-3, "{peak}");
}

/// The extremes of az over an eq 58 profile until its first zero, sampled on a fine grid
/// (independent of `Eq58::accel_range`'s stationary points).
fn eq58_sampled_accel(p: &VelocityPenalizedPaper) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let n = 200_000;
    for i in 0..=n {
        let s = p.relative(p.duration() * i as f64 / n as f64);
        lo = lo.min(s.az);
        hi = hi.max(s.az);
        if s.z <= 0.0 {
            break;
        }
    }
    (lo, hi)
}

#[test]
fn paper_eq58_is_refused_exactly_where_its_thrust_leaves_the_rotors_range() {
    let v = rs();
    let d = Descent::landing(2.0).unwrap();
    let edge = VelocityPenalizedPaper::new(&v, d, None).unwrap().beta().unwrap();
    let beta = 3.0 * edge;
    let p = VelocityPenalizedPaper::new(&v, d, Some(beta)).unwrap();
    let (lo, hi) = eq58_sampled_accel(&p);
    assert!(lo > -v.g && hi > 0.0, "a start with thrust, a braking peak: {lo} {hi}");
    // T_max [N] just under / over the sampled peak thrust (the shape does not depend on omega).
    let peak = v.mass * (hi + v.g);
    let with_t_max = |t: f64| Vehicle {
        omega_max: v.omega_max * (t / v.thrust_max()).sqrt(),
        ..v
    };
    let e = VelocityPenalizedPaper::new(&with_t_max(peak * 0.999), d, Some(beta))
        .unwrap_err()
        .to_string();
    assert!(e.contains("above T_max"), "{e}");
    assert!(VelocityPenalizedPaper::new(&with_t_max(peak * 1.001), d, Some(beta)).is_ok());
    // T_min just over / under the sampled least thrust: over it the start needs less than the
    // rotors give (refused, naming beta: this beta is then below the edge that T_min moves).
    let least = v.mass * (lo + v.g);
    let with_t_min = |t: f64| Vehicle {
        omega_min: v.omega_max * (t / v.thrust_max()).sqrt(),
        ..v
    };
    let e = VelocityPenalizedPaper::new(&with_t_min(least * 1.001), d, Some(beta))
        .unwrap_err()
        .to_string();
    assert!(e.contains("beta"), "{e}");
    assert!(VelocityPenalizedPaper::new(&with_t_min(least * 0.999), d, Some(beta)).is_ok());
}
