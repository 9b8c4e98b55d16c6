//! Property tests: no input, however wild, makes a public constructor or a step panic; a
//! constructor refuses bad input with an error naming the argument; and whatever is accepted
//! gives finite samples (the profiles and the plant).

use landing::beta::Grid;
use landing::control::{ControllerOptions, Gains, Pid, Reference};
use landing::sensing::{Kalman, Reading, SensingState, MAX_DELAY};
use landing::{
    build, Descent, Plant, PlantOutput, PlantState, ProfileKind, ProfileOptions, Sensing, SensingOutput, SensorConfig,
    Vehicle,
};
use proptest::prelude::*;

/// Any f64, with the special values and the interesting small and large ones well represented.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(f64::MAX),
        -10.0..10.0f64,
        -1e-12..1e-12f64,
        any::<f64>(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn descent_and_profiles_never_panic(h0 in wild(), h1 in wild(), t0 in wild(), beta in wild(), t_land in wild(), v_td in wild(), k in 0usize..5, use_beta: bool, use_t: bool, use_v: bool) {
        if let Ok(d) = Descent::new(h0, h1, t0) {
            let options = ProfileOptions { beta: use_beta.then_some(beta), t_land: use_t.then_some(t_land), v_touchdown: use_v.then_some(v_td) };
            if let Ok(p) = build(ProfileKind::ALL[k], &Vehicle::rolling_spider(), d, options) {
                prop_assert!(p.duration().is_finite() && p.duration() > 0.0);
                for i in 0..=10 {
                    let s = p.sample(d.t_start + p.duration() * i as f64 / 10.0);
                    prop_assert!(s.z.is_finite() && s.vz.is_finite() && s.thrust_ff.is_finite());
                }
            }
        }
    }

    #[test]
    fn vehicle_validation_never_panics(m in wild(), g in wild(), ct in wild(), r in wild(), wmax in wild(), wmin in wild(), eta in wild(), tau in wild(), n in 0u32..9) {
        let v = Vehicle { mass: m, g, ct, r, omega_max: wmax, omega_min: wmin, eta, tau_motor: tau, n_rotors: n, ..Vehicle::rolling_spider() };
        if v.validate().is_ok() {
            prop_assert!(v.thrust_max() > v.hover_thrust());
        }
    }

    #[test]
    fn plant_never_panics(z0 in wild(), vz0 in wild(), cmds in proptest::collection::vec((wild(), wild()), 1..20), tau in prop_oneof![Just(0.0), 0.0..0.2f64]) {
        let v = Vehicle { tau_motor: tau, ..Vehicle::rolling_spider() };
        if let Ok(mut p) = Plant::new(v, z0, vz0) {
            for (thrust, h) in cmds {
                if let Ok(out) = p.step(thrust, h) {
                    prop_assert!(finite_output(&out), "an accepted step gave {out:?}");
                    prop_assert!(out.z >= 0.0, "z {}", out.z);
                }
            }
        }
    }

    #[test]
    fn pid_new_never_panics_and_names_what_it_refuses(kp in maybe(3.0), ki in maybe(0.01), kd in maybe(0.5), dt in maybe(0.005), hover in maybe(0.667), t_max in maybe(1.3), z in wild(), vz in wild()) {
        let gains = Gains { kp, ki, kd };
        let expected = [("kp", kp, kp >= 0.0), ("ki", ki, ki >= 0.0), ("kd", kd, kd >= 0.0), ("dt", dt, dt > 0.0), ("hover_thrust", hover, hover > 0.0), ("t_max", t_max, t_max > hover)]
            .into_iter()
            .find(|&(_, x, ok)| !(ok && x.is_finite()))
            .map(|(name, _, _)| name);
        match (Pid::new(gains, ControllerOptions::default(), dt, hover, t_max), expected) {
            (Ok(mut pid), None) => {
                prop_assert_eq!(*pid.gains(), gains);
                prop_assert_eq!(pid.integral(), 0.0);
                let r = Reference { z: 1.0, vz: 0.0, thrust_ff: hover };
                let u = pid.update(&r, z, vz);
                if z.is_finite() && vz.is_finite() && u.is_finite() {
                    prop_assert!((0.0..=t_max).contains(&u), "thrust {u} outside [0, {t_max}]");
                }
            }
            (Err(e), Some(name)) => prop_assert!(names(&e, name), "expected {name}: {e}"),
            (got, want) => prop_assert!(false, "Pid::new gave {:?}, expected an error naming {want:?}", got.map(|_| "a controller")),
        }
    }

    #[test]
    fn sensing_new_never_panics_and_names_what_it_refuses(c in config(), z0 in maybe(1.0), vz0 in maybe(0.0), az0 in maybe(0.0), z in wild(), az in wild()) {
        let expected = config_error(&c).or_else(|| [("z0", z0), ("vz0", vz0), ("az0", az0)].into_iter().find(|(_, x)| !x.is_finite()).map(|(n, _)| n));
        match (Sensing::new(c, z0, vz0, az0), expected) {
            (Ok(mut s), None) => {
                prop_assert_eq!(*s.config(), c);
                let out = s.output();
                prop_assert_eq!((out.z_est, out.vz_est, out.az_imu), (z0, vz0, az0));
                prop_assert_eq!(out.z_sonar, z0.max(c.sonar_min));
                prop_assert_eq!((out.z_baro, out.baro_bias, out.sonar_used, out.baro_used), (z0, 0.0, false, false));
                let state = s.state();
                prop_assert_eq!(state.line.len(), c.delay - 1);
                prop_assert_eq!(&Sensing::from_state(c, state).expect("its own state"), &s);
                let before = s.clone();
                match s.step(z, az) {
                    Ok(_) => prop_assert!(z.is_finite() && az.is_finite()),
                    Err(e) => {
                        prop_assert!(names(&e, if z.is_finite() { "az" } else { "z" }), "{e}");
                        prop_assert_eq!(&s, &before);
                    }
                }
            }
            (Err(e), Some(name)) => prop_assert!(names(&e, name), "expected {name}: {e}"),
            (got, want) => prop_assert!(false, "Sensing::new gave {:?}, expected an error naming {want:?}", got.map(|_| "a chain")),
        }
    }

    #[test]
    fn sensing_from_state_never_panics_and_names_what_it_refuses(c in config(), line in proptest::collection::vec((maybe(1.0), maybe(0.0), maybe(1.0)), 0..4), x in [maybe(1.0), maybe(0.0)], p in [maybe(1e-3), maybe(0.0), maybe(0.0), maybe(1e-3)], a_prev in maybe(0.0), out in [maybe(1.0), maybe(0.0), maybe(1.0), maybe(0.0), maybe(1.0), maybe(0.0)], used in any::<(bool, bool)>(), drift in maybe(0.0), word_pos in prop_oneof![Just(0u128), 0..1_000_000u128, any::<u128>()], baro_word_pos in prop_oneof![Just(0u128), 0..1_000_000u128, any::<u128>()]) {
        let numbers: Vec<f64> = line.iter().flat_map(|&(z, a, b)| [z, a, b]).chain(x).chain(p).chain([a_prev]).chain(out).chain([drift]).collect();
        let expected = config_error(&c)
            .or_else(|| (Some(line.len()) != c.delay.checked_sub(1)).then_some("delay line"))
            .or_else(|| numbers.iter().any(|n| !n.is_finite()).then_some("sensing state"));
        let state = SensingState {
            noise_word_pos: word_pos,
            baro_word_pos,
            drift,
            line: line.iter().map(|&(z_sonar, az_imu, z_baro)| Reading { z_sonar, az_imu, z_baro }).collect(),
            kalman: Kalman::from_parts(x, p, a_prev),
            out: SensingOutput {
                z_sonar: out[0],
                az_imu: out[1],
                z_est: out[2],
                vz_est: out[3],
                z_baro: out[4],
                baro_bias: out[5],
                sonar_used: used.0,
                baro_used: used.1,
            },
        };
        match (Sensing::from_state(c, state.clone()), expected) {
            (Ok(mut s), None) => {
                let back = s.state();
                prop_assert_eq!(back.noise_word_pos, word_pos & ((1 << 68) - 1), "ChaCha's positions count modulo 2^68 words");
                prop_assert_eq!(back.baro_word_pos, baro_word_pos & ((1 << 68) - 1));
                prop_assert_eq!(SensingState { noise_word_pos: word_pos, baro_word_pos, ..back }, state);
                let _ = s.step(1.0, 0.0);
            }
            (Err(e), Some(name)) => prop_assert!(names(&e, name), "expected {name}: {e}"),
            (got, want) => prop_assert!(false, "Sensing::from_state gave {:?}, expected an error naming {want:?}", got.map(|_| "a chain")),
        }
    }

    #[test]
    fn plant_from_state_never_panics_and_names_what_it_refuses(mass in maybe(0.068), t in maybe(1.0), z in maybe(1.0), vz in maybe(0.0), omega in prop_oneof![Just(1879.7), 0.0..3000.0f64, wild()], energy in maybe(1.0), on_ground: bool, speed in maybe(0.0), touchdown in prop_oneof![Just(None), maybe(0.5).prop_map(Some)], thrust in wild()) {
        let v = Vehicle { mass, ..Vehicle::rolling_spider() };
        let state = PlantState { t, z, vz, omega, energy, on_ground, touchdown_speed: speed, touchdown_time: touchdown, impact: 0.0 };
        let finite = [t, z, vz, omega, energy, speed].iter().all(|x| x.is_finite()) && touchdown.is_none_or(f64::is_finite);
        let expected = match v.validate() {
            Err(e) => Some(e.to_string()),
            Ok(()) if !finite || z < 0.0 || energy < 0.0 || speed < 0.0 => Some("not a plant state".into()),
            Ok(()) if on_ground && (z != 0.0 || vz != 0.0) => Some("on the ground but moving".into()),
            Ok(()) if !(v.omega_min..=v.omega_max).contains(&omega) => Some("omega = ".into()),
            Ok(()) => None,
        };
        match (Plant::from_state(v, state), expected) {
            (Ok(mut plant), None) => {
                prop_assert_eq!(plant.state(), &state);
                prop_assert_eq!(plant.vehicle(), &v);
                if let Ok(out) = plant.step(thrust, 0.005) {
                    prop_assert!(thrust.is_finite() && finite_output(&out) && out.z >= 0.0, "{out:?}");
                    prop_assert_eq!(plant.state().t, t + 0.005);
                }
            }
            (Err(e), Some(what)) => prop_assert!(e.to_string().contains(&what), "expected {what}: {e}"),
            (got, want) => prop_assert!(false, "Plant::from_state gave {:?}, expected an error: {want:?}", got.map(|_| "a plant")),
        }
    }

    #[test]
    fn grid_new_never_panics_and_names_what_it_refuses(betas in proptest::collection::vec(maybe(1e-13), 0..5), heights in proptest::collection::vec(maybe(2.0), 0..5), ts in maybe(0.005), tsim in maybe(5.0)) {
        let expected = if !(ts.is_finite() && ts > 0.0) {
            Some("ts = ")
        } else if !(tsim.is_finite() && tsim >= ts) {
            Some("tsim = ")
        } else if betas.iter().any(|b| !(b.is_finite() && *b >= 0.0)) {
            Some("beta = ")
        } else if heights.iter().any(|h| !(h.is_finite() && *h > 0.0)) {
            Some("h = ")
        } else if betas.is_empty() || heights.is_empty() {
            Some("must not be empty")
        } else {
            None
        };
        match (Grid::new(betas.clone(), heights.clone(), ts, tsim), expected) {
            (Ok(g), None) => prop_assert_eq!(g, Grid { betas, heights, ts, tsim }),
            (Err(e), Some(what)) => prop_assert!(e.to_string().contains(what), "expected {what}: {e}"),
            (got, want) => prop_assert!(false, "Grid::new gave {got:?}, expected an error: {want:?}"),
        }
    }
}

/// A plausible value `x` (most cases) or a wild one.
fn maybe(x: f64) -> impl Strategy<Value = f64> {
    prop_oneof![3 => Just(x), 3 => (0.5 * x.abs())..(2.0 * x.abs() + 1e-9), 4 => wild()]
}

/// A sensing chain's parameters, each the Rolling Spider's, a nearby one or a wild one.
fn config() -> impl Strategy<Value = SensorConfig> {
    let d = SensorConfig::rolling_spider();
    (
        (
            maybe(d.sample_time),
            maybe(d.sonar_noise),
            maybe(d.sonar_min),
            maybe(d.accel_noise),
        ),
        prop_oneof![Just(1usize), 0usize..5, Just(MAX_DELAY), Just(MAX_DELAY + 1)],
        (maybe(d.process_noise), maybe(d.measurement_noise), maybe(d.outlier_max)),
        (
            maybe(d.baro_noise),
            maybe(d.baro_drift),
            maybe(d.baro_measurement_noise),
            maybe(d.baro_bias_time),
            maybe(d.baro_outlier_max),
        ),
        any::<bool>(),
        any::<u64>(),
    )
        .prop_map(
            |(
                (sample_time, sonar_noise, sonar_min, accel_noise),
                delay,
                (process_noise, measurement_noise, outlier_max),
                (baro_noise, baro_drift, baro_measurement_noise, baro_bias_time, baro_outlier_max),
                noise,
                seed,
            )| SensorConfig {
                sample_time,
                sonar_noise,
                sonar_min,
                accel_noise,
                delay,
                process_noise,
                measurement_noise,
                outlier_max,
                baro_noise,
                baro_drift,
                baro_measurement_noise,
                baro_bias_time,
                baro_outlier_max,
                noise,
                seed,
            },
        )
}

/// The field `SensorConfig::validate` must name (its documented ranges, checked in field order),
/// or None for a valid configuration.
fn config_error(c: &SensorConfig) -> Option<&'static str> {
    let within =
        |x: f64, lo: f64, hi: f64, lo_open: bool| x.is_finite() && (if lo_open { x > lo } else { x >= lo }) && x <= hi;
    [
        ("sample_time", within(c.sample_time, 0.0, 1.0, true)),
        ("sonar_noise", within(c.sonar_noise, 0.0, 10.0, false)),
        ("sonar_min", within(c.sonar_min, 0.0, 100.0, false)),
        ("accel_noise", within(c.accel_noise, 0.0, 100.0, false)),
        ("delay", (1..=MAX_DELAY).contains(&c.delay)),
        ("process_noise", within(c.process_noise, 0.0, 1e3, false)),
        ("measurement_noise", within(c.measurement_noise, 0.0, 1e3, true)),
        ("outlier_max", within(c.outlier_max, 0.0, 1e3, true)),
        ("baro_noise", within(c.baro_noise, 0.0, 100.0, false)),
        ("baro_drift", within(c.baro_drift, 0.0, 10.0, false)),
        (
            "baro_measurement_noise",
            within(c.baro_measurement_noise, 0.0, 1e3, true),
        ),
        ("baro_bias_time", within(c.baro_bias_time, 0.0, 1e4, true)),
        ("baro_outlier_max", within(c.baro_outlier_max, 0.0, 1e3, true)),
    ]
    .into_iter()
    .find(|&(_, ok)| !ok)
    .map(|(name, _)| name)
}

/// Whether `e` is the out-of-range error of the argument `name` ("name = value is out of range").
fn names(e: &landing::Error, name: &str) -> bool {
    matches!(e, landing::Error::OutOfRange { name: n, .. } if *n == name)
        && e.to_string().starts_with(&format!("{name} = "))
}

fn finite_output(o: &PlantOutput) -> bool {
    [o.z, o.vz, o.az, o.thrust, o.omega, o.power, o.energy, o.touchdown_speed]
        .iter()
        .all(|x| x.is_finite())
}
