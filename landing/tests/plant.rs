//! The plant's closed-form step against independent computations: free-fall formulas, a fine
//! RK4 integration of the ODEs (with the motor lag), quadrature of the power.

use landing::{Plant, Vehicle};

fn lagged(tau: f64) -> Vehicle {
    Vehicle {
        tau_motor: tau,
        ..Vehicle::rolling_spider()
    }
}

/// RK4 of (z, vz, omega, energy) with the thrust command held, no ground.
fn rk4(v: &Vehicle, mut y: [f64; 4], omega_cmd: f64, h: f64, n: usize) -> [f64; 4] {
    if v.tau_motor == 0.0 {
        y[2] = omega_cmd; // the static motor map
    }
    let f = |y: [f64; 4]| {
        let thrust = v.thrust_at_omega(y[2]);
        let domega = if v.tau_motor == 0.0 {
            0.0
        } else {
            (omega_cmd - y[2]) / v.tau_motor
        };
        [y[1], thrust / v.mass - v.g, domega, v.power_at_omega(y[2])]
    };
    let dt = h / n as f64;
    for _ in 0..n {
        let k1 = f(y);
        let k2 = f(std::array::from_fn(|i| y[i] + 0.5 * dt * k1[i]));
        let k3 = f(std::array::from_fn(|i| y[i] + 0.5 * dt * k2[i]));
        let k4 = f(std::array::from_fn(|i| y[i] + dt * k3[i]));
        y = std::array::from_fn(|i| y[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    y
}

#[test]
fn constant_thrust_step_is_the_parabola() {
    let v = Vehicle::rolling_spider();
    let mut p = Plant::new(v, 2.0, 0.3).unwrap();
    let thrust = 0.5;
    let out = p.step(thrust, 0.1).unwrap();
    let a = thrust / v.mass - v.g;
    assert!((out.z - (2.0 + 0.3 * 0.1 + 0.5 * a * 0.01)).abs() < 1e-15);
    assert!((out.vz - (0.3 + a * 0.1)).abs() < 1e-15);
    assert!((out.az - a).abs() < 1e-14);
    let omega = v.omega_at_thrust(thrust);
    assert!((out.energy - v.power_at_omega(omega) * 0.1).abs() < 1e-15);
}

#[test]
fn lagged_steps_match_fine_rk4() {
    for tau in [0.0, 0.005, 0.05] {
        let v = lagged(tau);
        let mut p = Plant::new(v, 3.0, 0.0).unwrap();
        let mut y = [3.0, 0.0, v.hover_omega(), 0.0];
        for (k, thrust) in [0.2, 1.2, 0.6, 2.0, -1.0, 0.66].into_iter().enumerate() {
            let h = 0.01 + 0.005 * k as f64;
            let out = p.step(thrust, h).unwrap();
            y = rk4(&v, y, p.omega_command(thrust), h, 2000);
            for (got, want, what) in [
                (out.z, y[0], "z"),
                (out.vz, y[1], "vz"),
                (out.omega, y[2], "omega"),
                (out.energy, y[3], "energy"),
            ] {
                assert!(
                    (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                    "tau {tau} step {k}: {what} {got} vs rk4 {want}"
                );
            }
        }
    }
}

#[test]
fn thrust_is_saturated_to_the_rotor_range() {
    let v = Vehicle {
        omega_min: 500.0,
        ..Vehicle::rolling_spider()
    };
    let mut p = Plant::new(v, 1.0, 0.0).unwrap();
    assert_eq!(p.step(10.0, 0.01).unwrap().thrust, v.thrust_max());
    let low = p.step(-3.0, 0.01).unwrap();
    assert!((low.thrust - v.thrust_min()).abs() < 1e-15);
    assert_eq!(low.omega, 500.0);
}

#[test]
fn touchdown_is_located_exactly_and_the_vehicle_rests() {
    let v = Vehicle::rolling_spider();
    let z0 = 1.0;
    let mut p = Plant::new(v, z0, 0.0).unwrap();
    let t_hit = (2.0 * z0 / v.g).sqrt();
    let mut t = 0.0;
    while t < 1.0 {
        p.step(0.0, 0.005).unwrap();
        t += 0.005;
    }
    let s = p.state();
    assert!(s.on_ground);
    assert_eq!((s.z, s.vz), (0.0, 0.0));
    assert!(
        (s.touchdown_time.unwrap() - t_hit).abs() < 1e-12,
        "{:?} vs {t_hit}",
        s.touchdown_time
    );
    assert!((s.touchdown_speed - (2.0 * v.g * z0).sqrt()).abs() < 1e-12);
    // Weight exactly balanced: it stays; a little more: it lifts off at once.
    assert!(p.step(v.hover_thrust(), 0.1).unwrap().on_ground);
    let up = p.step(v.hover_thrust() * 1.1, 0.1).unwrap();
    assert!(!up.on_ground && up.z > 0.0);
    let a = 0.1 * v.g;
    assert!((up.z - 0.5 * a * 0.01).abs() < 1e-15);
}

#[test]
fn the_impact_reaches_the_accelerometer_in_the_step_that_touched_down() {
    // Free fall from 1 m onto the ground: every in-flight step reads -g; the step that touches
    // down reads the impact speed sqrt(2 g z0) over the step; resting reads 0. So the readings
    // integrate to the velocity change (0, from rest to rest) up to the part of the touchdown
    // step flown before the contact (less than g h).
    let v = Vehicle::rolling_spider();
    let (z0, h) = (1.0, 0.005);
    let mut p = Plant::new(v, z0, 0.0).unwrap();
    let (mut sum, mut touched_at) = (0.0, None);
    for k in 0..200 {
        let o = p.step(0.0, h).unwrap();
        sum += o.az * h;
        match (o.on_ground, touched_at) {
            (false, _) => assert!((o.az + v.g).abs() < 1e-12, "step {k}: {o:?}"),
            (true, None) => {
                touched_at = Some(k);
                assert_eq!(o.az, o.touchdown_speed / h, "step {k}");
                assert!((o.touchdown_speed - (2.0 * v.g * z0).sqrt()).abs() < 1e-12);
            }
            (true, Some(_)) => assert_eq!(o.az, 0.0, "step {k}: resting"),
        }
    }
    assert!(touched_at.is_some());
    assert!(sum.abs() < v.g * h, "the readings integrate to {sum} m/s");
    // A saved state keeps the impact: resumed mid-touchdown, the plant reports the same reading.
    let mut q = Plant::new(v, 0.001, -0.3).unwrap();
    let o = q.step(0.0, h).unwrap();
    assert!(o.on_ground && o.az > 0.0);
    let r = Plant::from_state(v, *q.state()).unwrap();
    assert_eq!(r.output(), o);
}

#[test]
fn lagged_touchdown_and_lift_off_are_located() {
    let v = lagged(0.05);
    let mut p = Plant::new(v, 0.2, -1.0).unwrap();
    // One long step with the rotors spinning down: compare the touchdown instant with a
    // bisection on the RK4 solution.
    p.step(0.0, 0.5).unwrap();
    let t_hit = p.state().touchdown_time.expect("touched down");
    let z_at = |t: f64| rk4(&v, [0.2, -1.0, v.hover_omega(), 0.0], 0.0, t, 4000)[0];
    let (mut lo, mut hi) = (0.0, 0.5);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if z_at(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    assert!((t_hit - hi).abs() < 1e-9, "{t_hit} vs rk4 {hi}");
    // Spinning up on the ground: lift-off when omega passes hover speed.
    let mut q = Plant::new(v, 0.0, 0.0).unwrap();
    q.step(0.0, 1.0).unwrap(); // rotors down to almost nothing
    let w0 = q.state().omega;
    let cmd = v.thrust_max();
    let out = q.step(cmd, 0.2).unwrap();
    let wc = v.omega_max;
    let t_lift = -v.tau_motor * ((v.hover_omega() - wc) / (w0 - wc)).ln();
    assert!(!out.on_ground);
    // After lift-off z'' = thrust/m - g with omega(s) known: integrate with RK4 from lift-off.
    let y = rk4(&v, [0.0, 0.0, v.hover_omega(), 0.0], wc, 0.2 - t_lift, 4000);
    assert!((out.z - y[0]).abs() < 1e-10, "{} vs {}", out.z, y[0]);
}

#[test]
fn energy_on_the_ground_keeps_counting() {
    let v = Vehicle::rolling_spider();
    let mut p = Plant::new(v, 0.0, 0.0).unwrap();
    let out = p.step(0.5 * v.hover_thrust(), 2.0).unwrap();
    assert!(out.on_ground);
    let want = v.power_at_omega(v.omega_at_thrust(0.5 * v.hover_thrust())) * 2.0;
    assert!((out.energy - want).abs() < 1e-12);
}

#[test]
fn lagged_energy_matches_simpson_quadrature() {
    let v = lagged(0.03);
    let mut p = Plant::new(v, 1.0, 0.0).unwrap();
    let w0 = p.state().omega;
    let wc = p.omega_command(1.25);
    let e = p.step(1.25, 0.2).unwrap().energy;
    let n = 20_000;
    let dt = 0.2 / n as f64;
    let pw = |s: f64| v.power_at_omega(wc + (w0 - wc) * (-s / v.tau_motor).exp());
    let simpson: f64 = (0..n)
        .map(|i| {
            let a = i as f64 * dt;
            dt / 6.0 * (pw(a) + 4.0 * pw(a + 0.5 * dt) + pw(a + dt))
        })
        .sum();
    assert!((e - simpson).abs() < 1e-12 * simpson, "{e} vs {simpson}");
}

#[test]
fn bad_input_is_an_error() {
    let v = Vehicle::rolling_spider();
    assert!(Plant::new(v, -0.1, 0.0).is_err());
    assert!(Plant::new(v, f64::NAN, 0.0).is_err());
    assert!(Plant::new(v, 1.0, f64::INFINITY).is_err());
    let mut p = Plant::new(v, 1.0, 0.0).unwrap();
    let before = p.clone();
    for (thrust, h) in [
        (f64::NAN, 0.01),
        (0.5, 0.0),
        (0.5, -0.01),
        (0.5, f64::NAN),
        (f64::INFINITY, 0.01),
    ] {
        let e = p.step(thrust, h).unwrap_err().to_string();
        assert!(e.contains("thrust_cmd") || e.contains("step size"), "{e}");
    }
    assert_eq!(p, before, "a refused step changes nothing");
    let e = Plant::new(Vehicle { eta: 1.5, ..v }, 1.0, 0.0).unwrap_err().to_string();
    assert!(e.contains("eta") && e.contains("(0, 1]"), "{e}");
}
