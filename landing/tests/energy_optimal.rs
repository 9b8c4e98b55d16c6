//! The energy-optimal profile against independent computations: Pontryagin's conditions by
//! finite differences, its closed-form energy against quadrature and against the plant flown
//! open-loop, the clarabel transcription (a different method on a different discretisation),
//! every other profile's energy, and its constraints with omega_min > 0 and v_touchdown > 0.

use landing::metrics::open_loop_energy;
use landing::profiles::energy_optimal::{convex, free_fall_speed, minimum_landing_time, EnergyOptimal};
use landing::{build, Descent, Error, Profile, ProfileKind, ProfileOptions, Vehicle};

fn rs() -> Vehicle {
    Vehicle::rolling_spider()
}

fn free(v: &Vehicle, h: f64) -> EnergyOptimal {
    EnergyOptimal::new(v, Descent::landing(h).unwrap(), None, None).unwrap()
}

/// Composite Simpson quadrature of the rotor power c omega(t)^3 on `n` (even) panels.
fn simpson_energy(v: &Vehicle, p: &EnergyOptimal, n: usize) -> f64 {
    let h = p.duration() / n as f64;
    let f = |k: usize| v.power_at_omega(p.omega(k as f64 * h));
    let inner: f64 = (1..n).map(|k| if k % 2 == 1 { 4.0 * f(k) } else { 2.0 * f(k) }).sum();
    h / 3.0 * (f(0) + inner + f(n))
}

#[test]
fn from_2_m_it_costs_3_63_j_in_0_97_s_as_notes_say() {
    let p = free(&rs(), 2.0);
    assert!((p.energy() - 3.6271).abs() < 1e-4, "{}", p.energy());
    assert!((p.duration() - 0.97288).abs() < 1e-5, "{}", p.duration());
    // The rotors can stop, so the free-time optimum ramps from omega = 0 at t = 0 (w0* = 0).
    assert_eq!(p.rotor_law().0, 0.0);
}

#[test]
fn boundary_conditions_and_monotone_descent() {
    let v = rs();
    for h in [0.01, 0.5, 2.0, 5.0, 100.0] {
        let p = free(&v, h);
        let end = p.relative(p.duration());
        assert!(
            end.z.abs() < 1e-12 * h.max(1.0) && end.vz.abs() < 1e-9 * h.max(1.0),
            "{h}: {end:?}"
        );
        let mut z = h;
        for i in 1..=200 {
            let k = p.relative(p.duration() * i as f64 / 200.0);
            assert!(k.z <= z + 1e-15 && k.z >= -1e-12 && k.vz <= 1e-12, "{h}: {k:?}");
            z = k.z;
        }
    }
}

#[test]
fn the_hamiltonian_is_constant_zero_for_free_time_and_de_dt_for_fixed_time() {
    let v = rs();
    let d = Descent::landing(2.0).unwrap();
    let p = free(&v, 2.0);
    for i in 0..=20 {
        let s = p.duration() * i as f64 / 20.0;
        assert!(p.hamiltonian(s).abs() < 1e-9, "H({s}) = {}", p.hamiltonian(s));
    }
    for t in [0.95, 1.2, 2.0] {
        let q = EnergyOptimal::new(&v, d, Some(t), None).unwrap();
        let h0 = q.hamiltonian(0.0);
        for i in 1..=20 {
            let s = t * i as f64 / 20.0;
            assert!((q.hamiltonian(s) - h0).abs() < 1e-9 * (1.0 + h0.abs()), "t {t}, s {s}");
        }
        // dE*/dt_f = H: the sensitivity of the optimal cost to the final time.
        let e = 1e-5;
        let de = (EnergyOptimal::new(&v, d, Some(t + e), None).unwrap().energy()
            - EnergyOptimal::new(&v, d, Some(t - e), None).unwrap().energy())
            / (2.0 * e);
        assert!((de - h0).abs() < 1e-5 * (1.0 + h0.abs()), "t {t}: dE/dt {de} vs H {h0}");
    }
    // E is flat at the free optimum: every fixed time costs more.
    for t in [0.95, 0.97, 0.975, 1.0] {
        let q = EnergyOptimal::new(&v, d, Some(t), None).unwrap();
        assert!(q.energy() >= p.energy() - 1e-12, "{t}");
    }
}

#[test]
fn the_control_minimises_the_hamiltonian_pointwise() {
    let v = rs();
    let q = EnergyOptimal::new(&v, Descent::landing(2.0).unwrap(), Some(1.3), None).unwrap();
    let c = v.power_coefficient();
    for i in 0..=40 {
        let s = 1.3 * i as f64 / 40.0;
        let (_, lv) = q.costate(s);
        let h = |w: f64| c * w.powi(3) + lv * (v.alpha() * w * w - v.g);
        let w = q.omega(s);
        for k in 0..=400 {
            let other = v.omega_max * k as f64 / 400.0;
            assert!(h(w) <= h(other) + 1e-9, "s {s}: omega {w} vs {other}");
        }
    }
}

#[test]
fn closed_form_energy_against_quadrature_and_the_plant() {
    let v = rs();
    for h in [0.5, 2.0, 5.0] {
        let p = free(&v, h);
        let simpson = simpson_energy(&v, &p, 20_000);
        assert!(
            (p.energy() - simpson).abs() < 1e-9 * p.energy(),
            "{h}: {} vs {simpson}",
            p.energy()
        );
        let plant = open_loop_energy(&p, p.duration(), 1e-4).unwrap();
        assert!(
            (plant - p.energy()).abs() < 1e-6 * p.energy(),
            "{h}: {plant} vs {}",
            p.energy()
        );
    }
}

#[test]
fn the_clarabel_transcription_agrees_and_certifies() {
    let v = rs();
    let d = Descent::landing(2.0).unwrap();
    for t in [0.95, 1.2, 2.5] {
        let q = EnergyOptimal::new(&v, d, Some(t), None).unwrap();
        let c = convex::solve_fixed(&v, d, t, 0.0, 400).unwrap();
        assert!(c.duality_gap() <= convex::MAX_RELATIVE_GAP * c.primal, "{c:?}");
        // The held thrust is a restriction of the continuous problem: never cheaper, and close.
        assert!(
            c.energy >= q.energy() * (1.0 - 1e-7),
            "{t}: {} < {}",
            c.energy,
            q.energy()
        );
        assert!(
            c.energy - q.energy() < 1e-4 * q.energy(),
            "{t}: {} vs {}",
            c.energy,
            q.energy()
        );
        // The held thrust follows the Pontryagin thrust at each interval's midpoint.
        let n = c.thrust.len();
        let dt = t / n as f64;
        for (k, f) in c.thrust.iter().enumerate() {
            let want = q.thrust((k as f64 + 0.5) * dt);
            assert!(
                (f - want).abs() < 0.02 * v.thrust_max(),
                "{t}: interval {k}: {f} vs {want}"
            );
        }
    }
    let p = free(&v, 2.0);
    let c = convex::solve_free(&v, d, 0.0, 200).unwrap();
    assert!(
        (c.energy - p.energy()).abs() < 1e-4 * p.energy(),
        "{} vs {}",
        c.energy,
        p.energy()
    );
    assert!(
        (c.t_land - p.duration()).abs() < 1e-3 * p.duration(),
        "{} vs {}",
        c.t_land,
        p.duration()
    );
}

#[test]
fn constraints_hold_with_omega_min_and_a_touchdown_speed() {
    let v = Vehicle {
        omega_min: 800.0,
        ..rs()
    };
    let d = Descent::new(3.0, 0.5, 0.0).unwrap();
    for t_land in [None, Some(1.6)] {
        let p = EnergyOptimal::new(&v, d, t_land, Some(0.4)).unwrap();
        let end = p.relative(p.duration());
        assert!(
            end.z.abs() < 1e-12 && (end.vz + 0.4).abs() < 1e-9,
            "{t_land:?}: {end:?}"
        );
        for i in 0..=1000 {
            let s = p.duration() * i as f64 / 1000.0;
            let w = p.omega(s);
            let k = p.relative(s);
            assert!((v.omega_min..=v.omega_max).contains(&w), "{s}: {w}");
            assert!(
                k.z >= -1e-12 && k.vz <= 0.0 && k.vz >= -free_fall_speed(&v, 2.5),
                "{s}: {k:?}"
            );
            let thrust = v.mass * (k.az + v.g);
            assert!((thrust - p.thrust(s)).abs() < 1e-12, "{s}");
        }
        if t_land.is_none() {
            // w0* < omega_min: the free-time optimum falls at omega_min first.
            assert!(
                p.omega(0.0) == v.omega_min && p.rotor_law().0 < 0.0,
                "{:?}",
                p.rotor_law()
            );
            assert!(p.hamiltonian(0.3).abs() < 1e-9 && p.hamiltonian(p.duration()).abs() < 1e-9);
        }
        let c = match t_land {
            None => convex::solve_free(&v, d, 0.4, 200).unwrap(),
            Some(t) => convex::solve_fixed(&v, d, t, 0.4, 400).unwrap(),
        };
        assert!(
            (c.energy - p.energy()).abs() < 2e-4 * p.energy(),
            "{t_land:?}: {} vs {}",
            c.energy,
            p.energy()
        );
    }
    // Landing faster is cheaper.
    let soft = EnergyOptimal::new(&v, d, None, None).unwrap();
    let hard = EnergyOptimal::new(&v, d, None, Some(0.4)).unwrap();
    assert!(hard.energy() < soft.energy());
}

#[test]
fn cheapest_of_all_profiles_at_every_altitude_of_the_table() {
    let v = rs();
    for i in 0..=9 {
        let h = 0.5 + 0.5 * f64::from(i);
        let d = Descent::landing(h).unwrap();
        let p = EnergyOptimal::new(&v, d, None, None).unwrap();
        let mine = open_loop_energy(&p, p.duration(), 1e-4).unwrap();
        for kind in ProfileKind::ALL {
            if kind == ProfileKind::EnergyOptimal {
                continue;
            }
            let other = build(kind, &v, d, ProfileOptions::default()).unwrap();
            let span = if kind == ProfileKind::VelocityPenalizedPaper {
                landing::metrics::landing_time(other.as_ref(), landing::metrics::LANDING_THRESHOLD).unwrap()
            } else {
                other.duration()
            };
            let theirs = open_loop_energy(other.as_ref(), span, 1e-4).unwrap();
            assert!(mine <= theirs, "h {h}: energy_optimal {mine} > {kind} {theirs}");
            if kind == ProfileKind::MinimumEnergy && h == 2.0 {
                assert!(mine <= 0.6 * theirs, "{mine} vs false zero {theirs}");
            }
        }
    }
}

#[test]
fn continuous_in_its_parameters() {
    let v = rs();
    let a = free(&v, 2.0);
    let b = free(&v, 2.0 * (1.0 + 1e-9));
    assert!((a.energy() - b.energy()).abs() < 1e-7 && (a.duration() - b.duration()).abs() < 1e-7);
    let d = Descent::landing(2.0).unwrap();
    let c = EnergyOptimal::new(&v, d, None, Some(1e-9)).unwrap();
    assert!((a.energy() - c.energy()).abs() < 1e-7);
    let e = EnergyOptimal::new(&v, d, Some(1.5), None).unwrap();
    let f = EnergyOptimal::new(&v, d, Some(1.5 + 1e-9), None).unwrap();
    assert!((e.energy() - f.energy()).abs() < 1e-7);
}

fn refused(r: landing::Result<EnergyOptimal>, name: &str) -> String {
    match r {
        Err(Error::OutOfRange { name: n, .. }) if n == name => r.unwrap_err().to_string(),
        other => panic!("expected {name} out of range, got {other:?}"),
    }
}

#[test]
fn bad_input_is_refused_with_the_reason() {
    let v = rs();
    let d = Descent::landing(2.0).unwrap();
    for bad in [-0.1, f64::NAN, f64::INFINITY, 6.3, 100.0] {
        let e = refused(EnergyOptimal::new(&v, d, None, Some(bad)), "v_touchdown");
        assert!(e.contains("6.26"), "{e}");
    }
    let t_min = minimum_landing_time(&v, 2.0, 0.0);
    assert!(
        (t_min - 0.912734).abs() < 1e-6,
        "the minimum-time profile's t_f: {t_min}"
    );
    for bad in [0.5, t_min, f64::NAN, -1.0, 1e9] {
        let e = refused(EnergyOptimal::new(&v, d, Some(bad), None), "t_land");
        assert!(e.contains("0.9127"), "{e}");
    }
    // With a touchdown speed the descent cannot be slower than 2 h / v_touchdown.
    let e = refused(EnergyOptimal::new(&v, d, Some(11.0), Some(0.4)), "t_land");
    assert!(e.contains("2 h / v_touchdown"), "{e}");
    let opts = |beta, v_touchdown| ProfileOptions {
        beta,
        t_land: None,
        v_touchdown,
    };
    let e = build(ProfileKind::EnergyOptimal, &v, d, opts(Some(1e-13), None)).unwrap_err();
    assert!(e.to_string().contains("beta"), "{e}");
    let e = build(ProfileKind::MinimumTime, &v, d, opts(None, Some(0.2))).unwrap_err();
    assert!(e.to_string().contains("v_touchdown"), "{e}");
    assert!(convex::solve_fixed(&v, d, 1.2, 0.0, 3).is_err());
    assert!(convex::solve_fixed(&v, d, 0.9, 0.0, 100).is_err());
}
