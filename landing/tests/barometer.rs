//! The barometer below the sonar's floor, against independent computations: the previous
//! algorithm (a copy of its update and values it recorded before the barometer existed), the
//! truth of known descents to the ground, the update equations of the module docs written out,
//! the drift's random-walk statistics, state round trips and the parameters' validation.

use landing::sensing::{Noise, Sensing, SensingOutput, SensorConfig, BARO_STREAM};
use nalgebra::{Matrix2, Vector2};

const TS: f64 = 0.005;

fn quiet() -> SensorConfig {
    SensorConfig {
        noise: false,
        ..SensorConfig::rolling_spider()
    }
}

/// The chain as it was before the barometer: stream-0 noise, the sonar floored and fused
/// whatever it reads, the same nalgebra operations in the same order (a copy of the old
/// `Sensing::step` and `Kalman::process`).
struct OldChain {
    c: SensorConfig,
    noise: Noise,
    line: std::collections::VecDeque<(f64, f64)>,
    x: Vector2<f64>,
    p: Matrix2<f64>,
    a_prev: f64,
}

impl OldChain {
    fn new(c: SensorConfig, z0: f64, vz0: f64, az0: f64) -> Self {
        let first = (z0.max(c.sonar_min), az0);
        OldChain {
            c,
            noise: Noise::new(c.seed),
            line: std::iter::repeat_n(first, c.delay - 1).collect(),
            x: Vector2::new(z0, vz0),
            p: Matrix2::zeros(),
            a_prev: az0,
        }
    }

    /// (z_est, vz_est, whether the sonar reading was used).
    fn step(&mut self, z: f64, az: f64) -> (f64, f64, bool) {
        let c = self.c;
        let (nz, na) = if c.noise { self.noise.pair() } else { (0.0, 0.0) };
        let fresh = ((z + c.sonar_noise * nz).max(c.sonar_min), az + c.accel_noise * na);
        let (y, a_new) = if self.line.is_empty() {
            fresh
        } else {
            self.line.push_back(fresh);
            self.line.pop_front().unwrap_or(fresh)
        };
        let ts = c.sample_time;
        let a = Matrix2::new(1.0, ts, 0.0, 1.0);
        let b = Vector2::new(0.5 * ts * ts, ts);
        let x = a * self.x + b * self.a_prev;
        let mut p = a * self.p * a.transpose();
        p[(1, 1)] += c.process_noise;
        self.a_prev = a_new;
        let innovation = y - x[0];
        let used = innovation.abs() <= c.outlier_max;
        if used {
            let k = p.column(0) / (p[(0, 0)] + c.measurement_noise);
            self.x = x + k * innovation;
            let kh = Matrix2::new(k[0], 0.0, k[1], 0.0);
            self.p = (Matrix2::identity() - kh) * p;
        } else {
            self.x = x;
            self.p = p;
        }
        (self.x[0], self.x[1], used)
    }
}

/// 2 m down to 0.6 m and back, 30 s: z = 1.3 + 0.7 cos(0.4 t), az its second derivative. The
/// sonar (2 cm noise) never comes near its 0.44 m floor.
fn above_floor(j: usize) -> (f64, f64) {
    let (t, w) = (j as f64 * TS, 0.4);
    (1.3 + 0.7 * (w * t).cos(), -0.7 * w * w * (w * t).cos())
}

#[test]
fn above_the_floor_the_estimates_are_the_previous_algorithms_to_the_bit() {
    // FNV-1a over the bits of (z_est, vz_est) of every step, and the last step's bits, as the
    // chain computed them before the barometer was added (commit 8ae4dd3).
    let recorded: [(u64, usize, u64, (u64, u64)); 4] = [
        (
            0,
            1,
            0xa100_0579_815e_2a8e,
            (0x3ffe_3c65_b324_e291, 0x3fc2_fc0a_6b21_60a8),
        ),
        (
            1,
            1,
            0x8790_f67b_f57d_7d6e,
            (0x3ffe_252e_a4f1_1a04, 0x3fc2_e766_57be_455a),
        ),
        (
            42,
            3,
            0xbcea_5f7a_6066_05ef,
            (0x3ffe_3a78_888b_69b4, 0x3fc5_20e0_9381_09e1),
        ),
        (
            7,
            2,
            0xe375_7a6c_5e0e_5c9c,
            (0x3ffe_461a_c07f_39e1, 0x3fc3_1d8d_e428_da1c),
        ),
    ];
    for (seed, delay, hash, last) in recorded {
        let cfg = SensorConfig {
            seed,
            delay,
            ..SensorConfig::rolling_spider()
        };
        let mut s = Sensing::new(cfg, 2.0, 0.0, 0.0).expect("valid");
        let mut old = OldChain::new(cfg, 2.0, 0.0, 0.0);
        let mut h = 0xcbf2_9ce4_8422_2325_u64;
        let mut out = s.output();
        for j in 0..6000 {
            let (z, az) = above_floor(j);
            out = s.step(z, az).expect("step");
            for b in [out.z_est.to_bits(), out.vz_est.to_bits()] {
                h ^= b;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
            let (ze, ve, used) = old.step(z, az);
            assert_eq!(
                (out.z_est.to_bits(), out.vz_est.to_bits()),
                (ze.to_bits(), ve.to_bits())
            );
            assert_eq!((out.sonar_used, out.baro_used), (used, false), "seed {seed}, step {j}");
            assert!(out.z_sonar > cfg.sonar_min);
        }
        assert_eq!(h, hash, "seed {seed}, delay {delay}");
        assert_eq!((out.z_est.to_bits(), out.vz_est.to_bits()), last);
    }
}

/// A descent at `v` [m/s] at constant velocity to the ground, which it reaches at a sample,
/// then 1 s at rest (the stop is an acceleration v / Ts over one sample). The chain's initial
/// state (2 m, -v) is the one before the first reading (`Sensing::new`), so the reading of
/// step j is of z = 2 - v (j + 1) Ts. Returns the estimate's error at the reading of the
/// touchdown and at the end \[m\].
fn land(cfg: SensorConfig, v: f64) -> (f64, f64) {
    let k = (2.0 / (v * TS)).round() as usize - 1;
    assert!(
        ((k + 1) as f64 * v * TS - 2.0).abs() < 1e-12,
        "the touchdown falls on a sample"
    );
    let mut s = Sensing::new(cfg, 2.0, -v, 0.0).expect("valid");
    let mut at_touchdown = f64::NAN;
    for j in 0..=k + 200 {
        let z = if j >= k { 0.0 } else { 2.0 - v * (j + 1) as f64 * TS };
        let az = if j == k { v / TS } else { 0.0 };
        let out = s.step(z, az).expect("step");
        if j == k {
            at_touchdown = out.z_est - z;
        }
    }
    (at_touchdown, s.output().z_est)
}

#[test]
fn a_descent_to_the_ground_ends_near_the_ground() {
    // Exact readings: the sonar phase tracks exactly, so the offset estimate stays exactly 0 and
    // the barometer brings the estimate down to the ground exactly.
    for v in [0.2, 0.5] {
        let (td, rest) = land(quiet(), v);
        assert!(td.abs() < 1e-9 && rest.abs() < 2e-3, "{v} m/s: {td}, {rest}");
    }
    // The previous algorithm believes the sonar's floor: 0.44 m at touchdown.
    let mut old = OldChain::new(quiet(), 2.0, -0.5, 0.0);
    let mut ze = 0.0;
    for j in 0..=800 {
        ze = old.step((2.0 - 0.5 * j as f64 * TS).max(0.0), 0.0).0;
    }
    assert!(ze > 0.4, "{ze}");
    // With noise, over many seeds.
    let seeds = 1000;
    for v in [0.2, 0.25, 0.4, 0.5] {
        let mut e: Vec<f64> = (0..seeds)
            .map(|seed| {
                let cfg = SensorConfig {
                    seed,
                    ..SensorConfig::rolling_spider()
                };
                land(cfg, v).0.abs()
            })
            .collect();
        e.sort_by(f64::total_cmp);
        let n = e.len() as f64;
        let mean = e.iter().sum::<f64>() / n;
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        let (p95, worst) = (e[e.len() * 95 / 100], e[e.len() - 1]);
        println!("{v} m/s, {seeds} seeds: |error| at touchdown mean {mean:.4} m, rms {rms:.4} m, 95% {p95:.4} m, worst {worst:.4} m");
        assert!(mean < 0.04 && rms < 0.05, "{v} m/s: mean {mean}, rms {rms}");
        assert!(worst < 0.2, "{v} m/s: worst {worst}");
    }
}

#[test]
fn the_estimator_switches_to_the_barometer_exactly_where_the_sonar_clamps() {
    // Noise off: the reading of z_j comes out of step j (delay 1); it is fused as the sonar's
    // exactly while z_j > 0.44 m, and from the first z_j <= 0.44 m on the barometer's.
    let mut s = Sensing::new(quiet(), 1.0, -0.5, 0.0).expect("valid");
    for j in 0..300 {
        let z = (1.0 - 0.5 * j as f64 * TS).max(0.0);
        let out = s.step(z, 0.0).expect("step");
        assert_eq!((out.sonar_used, out.baro_used), (z > 0.44, z <= 0.44), "z = {z}");
    }
    // Noise on, hovering about the floor so that the sonar goes on and off it: every step's
    // estimate is the documented update of the previous state with the sonar's reading when it
    // is above the floor and the barometer's minus the offset estimate when it is on it.
    let cfg = SensorConfig {
        seed: 3,
        delay: 2,
        ..SensorConfig::rolling_spider()
    };
    let alpha = 1.0 - (-cfg.sample_time / cfg.baro_bias_time).exp();
    let mut s = Sensing::new(cfg, 0.6, 0.0, 0.0).expect("valid");
    let (mut on_sonar, mut on_baro) = (0, 0);
    for j in 0..4000 {
        let t = j as f64 * TS;
        let (z, az) = (0.45 + 0.1 * (2.0 * t).sin(), -0.4 * (2.0 * t).sin());
        let before = s.state();
        let out = s.step(z, az).expect("step");
        let mut k = before.kalman;
        let floor = out.z_sonar <= cfg.sonar_min;
        assert_eq!(floor, out.z_sonar == cfg.sonar_min, "never below the floor");
        let b = before.out.baro_bias;
        let (y, r, gate) = if floor {
            (out.z_baro - b, cfg.baro_measurement_noise, cfg.baro_outlier_max)
        } else {
            (out.z_sonar, cfg.measurement_noise, cfg.outlier_max)
        };
        let used = k.process(y, out.az_imu, TS, cfg.process_noise, r, gate);
        assert_eq!(
            (out.z_est.to_bits(), out.vz_est.to_bits()),
            (k.x[0].to_bits(), k.x[1].to_bits())
        );
        assert_eq!((out.sonar_used, out.baro_used), (used && !floor, used && floor), "{j}");
        let want_b = if out.sonar_used {
            b + alpha * (out.z_baro - out.z_est - b)
        } else {
            b
        };
        assert!(
            (out.baro_bias - want_b).abs() < 1e-12,
            "{j}: {} vs {want_b}",
            out.baro_bias
        );
        on_sonar += usize::from(out.sonar_used);
        on_baro += usize::from(out.baro_used);
    }
    assert!(
        on_sonar > 1000 && on_baro > 1000,
        "{on_sonar} on the sonar, {on_baro} on the barometer"
    );
}

#[test]
fn the_barometer_is_its_own_stream_of_white_noise_plus_a_random_walk() {
    // Bit for bit: z_baro_j = z + d_j + 0.23 n_j and d_{j+1} = d_j + 0.01 sqrt(Ts) m_j, with
    // (n_j, m_j) the pairs of stream 1 of the seed; the sonar keeps stream 0's cosine branch.
    let cfg = SensorConfig {
        seed: 21,
        ..SensorConfig::rolling_spider()
    };
    let mut s = Sensing::new(cfg, 1.0, 0.0, 0.0).expect("valid");
    let (mut sonar, mut baro) = (Noise::new(21), Noise::on_stream(21, BARO_STREAM, 0));
    let mut d = 0.0;
    for j in 0..1000 {
        let z = 1.0 + 0.001 * j as f64;
        let r = s.read(z, 0.0);
        let ((nz, _), (nb, nd)) = (sonar.pair(), baro.pair());
        assert_eq!(r.z_sonar, (z + 0.02 * nz).max(0.44));
        assert_eq!(r.z_baro, z + d + 0.23 * nb);
        d += 0.01 * TS.sqrt() * nd;
        assert_eq!(s.state().drift, d);
    }
    assert_ne!(Noise::on_stream(21, BARO_STREAM, 0), Noise::new(21));

    // Statistics over many seeds: Var d_j = 0.01^2 j Ts, increments independent of the past,
    // the white noise 0.23 m and independent of the sonar's.
    let seeds = 4000u64;
    let (j1, j2) = (400usize, 1600usize);
    let (mut v1, mut v2, mut c12) = (0.0, 0.0, 0.0);
    let (mut wn, mut wn2, mut cross) = (0.0, 0.0, 0.0);
    for seed in 0..seeds {
        let drift_only = SensorConfig {
            seed,
            baro_noise: 0.0,
            ..SensorConfig::rolling_spider()
        };
        let mut s = Sensing::new(drift_only, 1.0, 0.0, 0.0).expect("valid");
        let mut d1 = 0.0;
        for j in 0..=j2 {
            let r = s.read(1.0, 0.0);
            if j == j1 {
                d1 = r.z_baro - 1.0;
            }
            if j == j2 {
                let d2 = r.z_baro - 1.0;
                v1 += d1 * d1;
                v2 += d2 * d2;
                c12 += d1 * (d2 - d1);
            }
        }
        let white_only = SensorConfig {
            seed,
            baro_drift: 0.0,
            ..SensorConfig::rolling_spider()
        };
        let mut s = Sensing::new(white_only, 1.0, 0.0, 0.0).expect("valid");
        for _ in 0..5 {
            let r = s.read(1.0, 0.0);
            let (e, es) = (r.z_baro - 1.0, r.z_sonar - 1.0);
            wn += e;
            wn2 += e * e;
            cross += e * es;
        }
    }
    let n = seeds as f64;
    let (want1, want2) = (1e-4 * j1 as f64 * TS, 1e-4 * j2 as f64 * TS);
    // The sample variance of n normal numbers has a relative standard error sqrt(2 / n), 2.2 %.
    assert!(
        (v1 / n / want1 - 1.0).abs() < 0.08,
        "Var d_{j1} = {} vs {want1}",
        v1 / n
    );
    assert!(
        (v2 / n / want2 - 1.0).abs() < 0.08,
        "Var d_{j2} = {} vs {want2}",
        v2 / n
    );
    let corr = c12 / n / (want1 * (want2 - want1)).sqrt();
    assert!(corr.abs() < 0.06, "increments correlated with the past: {corr}");
    let m = 5.0 * n;
    assert!((wn / m).abs() < 0.01, "white noise mean {}", wn / m);
    assert!(
        ((wn2 / m).sqrt() / 0.23 - 1.0).abs() < 0.02,
        "white noise std {}",
        (wn2 / m).sqrt()
    );
    let corr = cross / m / (0.23 * 0.02);
    assert!(corr.abs() < 0.03, "barometer and sonar noise correlated: {corr}");
}

#[test]
fn a_restored_state_on_the_floor_continues_bit_identically() {
    let cfg = SensorConfig {
        delay: 3,
        seed: 8,
        ..SensorConfig::rolling_spider()
    };
    let traj = |j: usize| ((0.8 - 0.002 * j as f64).max(0.0), 0.0);
    let mut s = Sensing::new(cfg, 0.8, -0.4, 0.0).expect("valid");
    let mut at_switch = None;
    for j in 0..300 {
        let (z, az) = traj(j);
        let out = s.step(z, az).expect("step");
        if out.baro_used && at_switch.is_none() {
            at_switch = Some(j);
        }
    }
    assert!(at_switch.is_some_and(|j| j < 250), "{at_switch:?}");
    let saved = s.state();
    assert!(saved.drift != 0.0 && saved.out.baro_bias != 0.0 && saved.baro_word_pos == 4 * 300);
    let mut copy = Sensing::from_state(cfg, saved.clone()).expect("restores");
    assert_eq!(copy, s);
    let mut outs: Vec<SensingOutput> = Vec::new();
    for j in 300..700 {
        let (z, az) = traj(j);
        let (a, b) = (s.step(z, az).expect("step"), copy.step(z, az).expect("step"));
        assert_eq!(a, b);
        outs.push(a);
    }
    assert!(outs.iter().all(|o| !o.sonar_used) && outs.iter().filter(|o| o.baro_used).count() > 390);
    for bad in [f64::NAN, f64::INFINITY] {
        let mut st = saved.clone();
        st.drift = bad;
        let e = Sensing::from_state(cfg, st).unwrap_err().to_string();
        assert!(e.contains("sensing state"), "{e}");
        let mut st = saved.clone();
        st.out.baro_bias = bad;
        assert!(Sensing::from_state(cfg, st).is_err());
        let mut st = saved.clone();
        st.line[0].z_baro = bad;
        assert!(Sensing::from_state(cfg, st).is_err());
    }
    // A different barometer position is a different chain.
    let other = Sensing::from_state(
        cfg,
        landing::sensing::SensingState {
            baro_word_pos: saved.baro_word_pos + 4,
            ..saved
        },
    )
    .expect("valid");
    assert_ne!(other, s);
}

#[test]
fn bad_barometer_parameters_are_named() {
    let base = SensorConfig::rolling_spider();
    let bad: [(SensorConfig, &str, &str); 10] = [
        (
            SensorConfig {
                baro_noise: -0.1,
                ..base
            },
            "baro_noise",
            "[0, 100] m",
        ),
        (
            SensorConfig {
                baro_noise: f64::NAN,
                ..base
            },
            "baro_noise",
            "[0, 100] m",
        ),
        (
            SensorConfig {
                baro_drift: 10.5,
                ..base
            },
            "baro_drift",
            "[0, 10] m/sqrt(s)",
        ),
        (
            SensorConfig {
                baro_drift: -1e-9,
                ..base
            },
            "baro_drift",
            "[0, 10] m/sqrt(s)",
        ),
        (
            SensorConfig {
                baro_measurement_noise: 0.0,
                ..base
            },
            "baro_measurement_noise",
            "(0, 1000] m^2",
        ),
        (
            SensorConfig {
                baro_measurement_noise: f64::INFINITY,
                ..base
            },
            "baro_measurement_noise",
            "(0, 1000] m^2",
        ),
        (
            SensorConfig {
                baro_bias_time: 0.0,
                ..base
            },
            "baro_bias_time",
            "(0, 10000] s",
        ),
        (
            SensorConfig {
                baro_bias_time: 2e4,
                ..base
            },
            "baro_bias_time",
            "(0, 10000] s",
        ),
        (
            SensorConfig {
                baro_outlier_max: 0.0,
                ..base
            },
            "baro_outlier_max",
            "(0, 1000] m",
        ),
        (
            SensorConfig {
                baro_outlier_max: -1.0,
                ..base
            },
            "baro_outlier_max",
            "(0, 1000] m",
        ),
    ];
    for (cfg, name, range) in bad {
        let e = Sensing::new(cfg, 2.0, 0.0, 0.0).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{name} = ")) && e.contains(range), "{e}");
        assert!(cfg.validate().is_err());
    }
    let edges = [
        SensorConfig {
            baro_noise: 0.0,
            ..base
        },
        SensorConfig {
            baro_noise: 100.0,
            ..base
        },
        SensorConfig {
            baro_drift: 0.0,
            ..base
        },
        SensorConfig {
            baro_drift: 10.0,
            ..base
        },
        SensorConfig {
            baro_measurement_noise: 1e3,
            ..base
        },
        SensorConfig {
            baro_bias_time: 1e4,
            ..base
        },
        SensorConfig {
            baro_outlier_max: 1e3,
            ..base
        },
    ];
    for cfg in edges {
        assert!(cfg.validate().is_ok(), "{cfg:?}");
    }
    // The defaults and their sources' arithmetic: 0.027 mbar at about 8.4 m/hPa; R is the
    // measured choice (sensing.rs), far above the noise's variance.
    assert!((0.027 * 8.4 - base.baro_noise).abs() < 0.005);
    assert_eq!(base.baro_measurement_noise, 50.0);
}
