//! The sensing chain against independent computations: a scalar transcription of the Kalman
//! equations (no nalgebra), the steady-state gain of the discrete Riccati equation solved by
//! bisection, noise statistics, the delay, the floor, outlier rejection, and state round trips.

use landing::sensing::{Kalman, Noise, Reading, Sensing, SensingState, SensorConfig};
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TS: f64 = 0.005;

fn quiet() -> SensorConfig {
    SensorConfig {
        noise: false,
        ..SensorConfig::rolling_spider()
    }
}

/// The filter written out element by element, as a reader of the module docs would.
struct ScalarKf {
    z: f64,
    v: f64,
    p11: f64,
    p12: f64,
    p22: f64,
    a_prev: f64,
}

impl ScalarKf {
    fn process(&mut self, y: f64, a: f64, q: f64, r: f64, outlier: f64) {
        let zp = self.z + TS * self.v + 0.5 * TS * TS * self.a_prev;
        let vp = self.v + TS * self.a_prev;
        // A P A' with A = [1 Ts; 0 1], plus Q on the velocity.
        let p11 = self.p11 + 2.0 * TS * self.p12 + TS * TS * self.p22;
        let p12 = self.p12 + TS * self.p22;
        let p22 = self.p22 + q;
        self.a_prev = a;
        if (y - zp).abs() > outlier {
            (self.z, self.v, self.p11, self.p12, self.p22) = (zp, vp, p11, p12, p22);
            return;
        }
        let s = p11 + r;
        let (k1, k2) = (p11 / s, p12 / s);
        self.z = zp + k1 * (y - zp);
        self.v = vp + k2 * (y - zp);
        self.p11 = (1.0 - k1) * p11;
        self.p12 = (1.0 - k1) * p12;
        self.p22 = p22 - k2 * p12;
    }
}

#[test]
fn kalman_matches_a_scalar_transcription() {
    let mut noise = Noise::new(7);
    let mut kf = Kalman::at_rest(2.0, 0.0, 0.0);
    let mut s = ScalarKf {
        z: 2.0,
        v: 0.0,
        p11: 0.0,
        p12: 0.0,
        p22: 0.0,
        a_prev: 0.0,
    };
    let mut used = 0;
    for j in 0..5000 {
        let t = j as f64 * TS;
        let (n1, n2) = noise.pair();
        // A descent with noisy readings and a few wild sonar spikes.
        let spike = if j % 997 == 500 { 1.0 } else { 0.0 };
        let y = 2.0 - 0.1 * t + 0.05 * n1 + spike;
        let a = 0.3 * (3.0 * t).sin() + 0.3 * n2;
        used += usize::from(kf.process(y, a, TS, 0.0005, 0.1, 0.3));
        s.process(y, a, 0.0005, 0.1, 0.3);
        let scale = 1.0 + s.z.abs() + s.v.abs();
        assert!((kf.x[0] - s.z).abs() < 1e-12 * scale, "z at {j}");
        assert!((kf.x[1] - s.v).abs() < 1e-12 * scale, "vz at {j}");
        assert!((kf.p[(0, 0)] - s.p11).abs() < 1e-12);
        assert!((kf.p[(0, 1)] - s.p12).abs() < 1e-12 && (kf.p[(1, 0)] - s.p12).abs() < 1e-12);
        assert!((kf.p[(1, 1)] - s.p22).abs() < 1e-12);
    }
    assert!(used < 5000 && used > 4990, "the spikes are rejected: {used} used");
}

#[test]
fn kalman_gain_converges_to_the_riccati_solution() {
    // Steady state of the prediction covariance M = A (M - M H'H M/(H M H' + R)) A' + G Q G'.
    // Solve it independently: fixed-point iteration in closed scalar form from a far start, then
    // compare the filter's gain with K = M H'/(H M H' + R).
    let (q, r) = (0.0005, 0.1);
    let (mut m11, mut m12, mut m22) = (1.0, 0.0, 1.0);
    for _ in 0..2_000_000 {
        let s = m11 + r;
        let (p11, p12, p22) = (m11 - m11 * m11 / s, m12 - m11 * m12 / s, m22 - m12 * m12 / s);
        m11 = p11 + 2.0 * TS * p12 + TS * TS * p22;
        m12 = p12 + TS * p22;
        m22 = p22 + q;
    }
    let (k1, k2) = (m11 / (m11 + r), m12 / (m11 + r));
    let mut kf = Kalman::at_rest(1.0, 0.0, 0.0);
    for _ in 0..400_000 {
        kf.process(1.0, 0.0, TS, q, r, 0.3);
    }
    // The gain of the next update, seen in how the estimate moves for a small innovation.
    let delta = 0.01;
    let mut probe = kf;
    probe.process(1.0 + delta, 0.0, TS, q, r, 0.3);
    let got = ((probe.x[0] - kf.x[0]) / delta, (probe.x[1] - kf.x[1]) / delta);
    assert!((got.0 - k1).abs() < 1e-9, "K1 {got:?} vs {k1}");
    assert!((got.1 - k2).abs() < 1e-9, "K2 {got:?} vs {k2}");
    // The support package's filter is slow on the sonar: about 0.05 per sample on z.
    assert!(k1 > 0.01 && k1 < 0.2, "{k1}");
}

#[test]
fn noise_has_the_configured_statistics() {
    let cfg = SensorConfig::rolling_spider();
    let mut s = Sensing::new(cfg, 2.0, 0.0, 0.0).expect("valid");
    let n = 100_000;
    let (mut sz, mut szz, mut sa, mut saa, mut sza) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for _ in 0..n {
        let r = s.read(2.0, 0.0);
        let (ez, ea) = (r.z_sonar - 2.0, r.az_imu);
        sz += ez;
        szz += ez * ez;
        sa += ea;
        saa += ea * ea;
        sza += ez * ea;
    }
    let nf = n as f64;
    let (mz, ma) = (sz / nf, sa / nf);
    let (dz, da) = ((szz / nf - mz * mz).sqrt(), (saa / nf - ma * ma).sqrt());
    assert!(mz.abs() < 0.02 * cfg.sonar_noise, "sonar mean {mz}");
    assert!(ma.abs() < 0.02 * cfg.accel_noise, "accel mean {ma}");
    assert!((dz / cfg.sonar_noise - 1.0).abs() < 0.02, "sonar std {dz}");
    assert!((da / cfg.accel_noise - 1.0).abs() < 0.02, "accel std {da}");
    let corr = (sza / nf - mz * ma) / (dz * da);
    assert!(corr.abs() < 0.02, "the two noises are independent: correlation {corr}");
    // The accelerometer's figure is the support package's noise power over Ts.
    let power = 0.8 * 0.0215786550496705_f64.powi(2);
    assert!(((power / 0.005).sqrt() - cfg.accel_noise).abs() < 5e-4);
}

#[test]
fn same_seed_same_noise_other_seed_other_noise() {
    let draw = |seed| {
        let mut n = Noise::new(seed);
        (0..1000).map(|_| n.pair()).collect::<Vec<_>>()
    };
    assert_eq!(draw(3), draw(3));
    assert_ne!(draw(3), draw(4));
    // Value stability across platforms and versions: the first pair of seed 0, pinned to the
    // bit (ChaCha8 is value-stable and `libm` is pure Rust, so this holds on every platform).
    let (a, b) = Noise::new(0).pair();
    assert_eq!(
        (a.to_bits(), b.to_bits()),
        (0xbff8_9193_cdcc_1332, 0x3fd5_5ec3_9a6a_7e3b)
    );
}

#[test]
fn the_position_counts_pairs_taken_not_pairs_drawn_ahead() {
    // The generator draws pairs in blocks; its position, and a generator resumed there, must
    // not see the blocking: resuming mid-block continues with the same pairs.
    for taken in [0usize, 1, 31, 32, 33, 100] {
        let mut n = Noise::new(5);
        for _ in 0..taken {
            n.pair();
        }
        assert_eq!(n.word_pos(), 4 * taken as u128, "after {taken} pairs");
        let mut resumed = Noise::at(5, n.word_pos());
        assert_eq!(resumed, n, "after {taken} pairs");
        for k in 0..70 {
            let (a, b) = (n.pair(), resumed.pair());
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{taken} + {k}"
            );
        }
        assert_ne!(Noise::at(5, n.word_pos() + 4), n);
    }
    // Near the end of the stream (positions count modulo 2^68 words) the pairs drawn ahead
    // wrap around: the position still names the next pair.
    let end = 1u128 << 68;
    let mut n = Noise::at(5, end - 8);
    n.pair();
    assert_eq!(n.word_pos(), end - 4);
    let mut resumed = Noise::at(5, n.word_pos());
    assert_eq!(resumed, n);
    assert_eq!(n.pair().0.to_bits(), resumed.pair().0.to_bits());
    assert_eq!(n.word_pos(), 0);
}

#[test]
fn sincos_is_sin_and_cos_to_the_bit() {
    // Noise::pair takes both from libm::sincos, the draws were made with libm::sin and
    // libm::cos: the same bits for every angle the transform can produce, 2 pi u with u in
    // [0, 1) on the 53-bit grid (the smallest angles, the octant edges and a spread of them).
    let grid = |k: u64| 2.0 * std::f64::consts::PI * (k as f64 * (1.0 / (1u64 << 53) as f64));
    let mut angles: Vec<f64> = (0..64).map(grid).collect();
    angles.extend((0..64).map(|k| grid((1 << 53) - 1 - k)));
    angles.extend((0..=16).flat_map(|i| {
        let edge = f64::from(i) * std::f64::consts::FRAC_PI_4;
        (-64i64..=64).map(move |d| f64::from_bits((edge.to_bits() as i64 + d).max(0) as u64))
    }));
    let mut n = Noise::new(11);
    let mut x = 0x9E37_79B9_7F4A_7C15_u64;
    angles.extend((0..1_000_000).map(|_| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        grid(x >> 11)
    }));
    for a in angles {
        let (s, c) = libm::sincos(a);
        assert_eq!(
            (s.to_bits(), c.to_bits()),
            (libm::sin(a).to_bits(), libm::cos(a).to_bits()),
            "angle {a:e}"
        );
    }
    // And the generator draws what Box-Muller with the separate calls draws from its stream.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut uniform = || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    for _ in 0..100_000 {
        let u1 = 1.0 - uniform();
        let u2 = uniform();
        let radius = libm::sqrt(-2.0 * libm::log(u1));
        let angle = 2.0 * std::f64::consts::PI * u2;
        let want = (radius * libm::cos(angle), radius * libm::sin(angle));
        let (a, b) = n.pair();
        assert_eq!((a.to_bits(), b.to_bits()), (want.0.to_bits(), want.1.to_bits()));
    }
}

#[test]
fn exactly_one_sample_of_delay() {
    // Noise off: the output after step j carries the reading of the input of step j (delay 1),
    // or of step j + 1 - d in general.
    for d in [1usize, 2, 5] {
        let cfg = SensorConfig { delay: d, ..quiet() };
        let mut s = Sensing::new(cfg, 2.0, 0.0, 0.0).expect("valid");
        let z = |j: usize| 2.0 - 0.001 * j as f64;
        let a = |j: usize| 0.01 * j as f64;
        for j in 0..200 {
            let out = s.step(z(j), a(j)).expect("step");
            let src = (j + 1).checked_sub(d);
            let (zw, aw) = src.map_or((2.0, 0.0), |i| (z(i), a(i)));
            assert_eq!(out.z_sonar, zw, "delay {d}, step {j}");
            assert_eq!(out.az_imu, aw, "delay {d}, step {j}");
        }
    }
}

#[test]
fn sonar_reads_the_floor_below_0_44_m() {
    let mut s = Sensing::new(quiet(), 0.3, 0.0, 0.0).expect("valid");
    assert_eq!(s.output().z_sonar, 0.44);
    assert_eq!(s.step(0.2, 0.0).expect("step").z_sonar, 0.44);
    assert_eq!(s.step(0.44, 0.0).expect("step").z_sonar, 0.44);
    assert_eq!(s.step(0.5, 0.0).expect("step").z_sonar, 0.5);
    // With noise: never below the floor, and about half the readings at 0.44 m sit on it.
    let mut s = Sensing::new(SensorConfig::rolling_spider(), 0.44, 0.0, 0.0).expect("valid");
    let on_floor = (0..10_000).filter(|_| s.read(0.44, 0.0).z_sonar == 0.44).count();
    assert!((4700..5300).contains(&on_floor), "{on_floor}");
    assert!((0..1000).all(|_| s.read(0.1, 0.0).z_sonar >= 0.44));
}

#[test]
fn the_estimate_ignores_an_outlier_and_follows_a_step_within_the_gate() {
    let mut s = Sensing::new(quiet(), 1.0, 0.0, 0.0).expect("valid");
    for _ in 0..400 {
        s.step(1.0, 0.0).expect("step");
    }
    // A jump of 0.5 m (beyond the 0.3 m gate) is rejected: the estimate does not move.
    for _ in 0..50 {
        let out = s.step(1.5, 0.0).expect("step");
        assert_eq!(out.z_est, 1.0);
    }
    // A jump of 0.2 m is taken in, slowly (R = 0.1 is large), with the overshoot of a second-order
    // filter (the innovations also build up a velocity estimate).
    let mut last = 1.0;
    for _ in 0..100 {
        last = s.step(1.2, 0.0).expect("step").z_est;
    }
    assert!(last > 1.05 && last < 1.3, "{last}");
}

#[test]
fn exact_readings_of_a_constant_acceleration_are_tracked_exactly() {
    // At rest until t_0, then a constant acceleration: with exact readings the prediction is
    // exact, so the estimate after the reading of t_j is the true state at t_j.
    let a = -0.8;
    let mut s = Sensing::new(quiet(), 2.0, 0.0, 0.0).expect("valid");
    for j in 0..300 {
        let t = j as f64 * TS;
        let out = s.step(2.0 + 0.5 * a * t * t, a).expect("step");
        assert!((out.z_est - (2.0 + 0.5 * a * t * t)).abs() < 1e-12, "{j}");
        assert!((out.vz_est - a * t).abs() < 1e-12, "{j}");
    }
}

#[test]
fn a_restored_state_continues_bit_identically() {
    let cfg = SensorConfig {
        delay: 3,
        seed: 42,
        ..SensorConfig::rolling_spider()
    };
    let mut s = Sensing::new(cfg, 2.0, 0.0, 0.0).expect("valid");
    for j in 0..123 {
        s.step(2.0 - 0.002 * j as f64, 0.1).expect("step");
    }
    let saved: SensingState = s.state();
    let mut copy = Sensing::from_state(cfg, saved.clone()).expect("restores");
    assert_eq!(copy, s);
    for j in 0..500 {
        let z = 1.7 + 0.001 * j as f64;
        assert_eq!(s.step(z, -0.2).expect("step"), copy.step(z, -0.2).expect("step"));
    }
    let bad = SensingState {
        line: Vec::new(),
        ..saved.clone()
    };
    assert!(Sensing::from_state(cfg, bad).is_err());
    let mut nan = saved;
    nan.kalman.x[0] = f64::NAN;
    assert!(Sensing::from_state(cfg, nan).is_err());
}

#[test]
fn bad_parameters_are_named() {
    let base = SensorConfig::rolling_spider();
    let cases: [(SensorConfig, &str); 8] = [
        (
            SensorConfig {
                sample_time: 0.0,
                ..base
            },
            "sample_time",
        ),
        (
            SensorConfig {
                sonar_noise: -1.0,
                ..base
            },
            "sonar_noise",
        ),
        (
            SensorConfig {
                sonar_min: f64::NAN,
                ..base
            },
            "sonar_min",
        ),
        (
            SensorConfig {
                accel_noise: f64::INFINITY,
                ..base
            },
            "accel_noise",
        ),
        (SensorConfig { delay: 0, ..base }, "delay"),
        (
            SensorConfig {
                process_noise: -0.1,
                ..base
            },
            "process_noise",
        ),
        (
            SensorConfig {
                measurement_noise: 0.0,
                ..base
            },
            "measurement_noise",
        ),
        (
            SensorConfig {
                outlier_max: 0.0,
                ..base
            },
            "outlier_max",
        ),
    ];
    for (cfg, name) in cases {
        let e = Sensing::new(cfg, 2.0, 0.0, 0.0).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
    let mut s = Sensing::new(base, 2.0, 0.0, 0.0).expect("valid");
    let before = s.clone();
    assert!(s.step(f64::NAN, 0.0).unwrap_err().to_string().contains('z'));
    assert!(s.step(1.0, f64::INFINITY).is_err());
    assert_eq!(s, before, "a refused step changes nothing");
    assert!(Sensing::new(base, f64::NAN, 0.0, 0.0).is_err());
}

#[test]
fn kalman_parts_are_the_numbers_it_was_made_from() {
    // What an FMU state stores: x, P row by row (not symmetric here, so a transpose shows) and
    // the previous acceleration, each a different number.
    let (x, p, a) = ([1.25, -0.5], [0.1, 0.2, 0.3, 0.4], -2.0);
    let k = Kalman::from_parts(x, p, a);
    assert_eq!(k.parts(), (x, p, a));
    assert_eq!(
        (k.x[0], k.x[1], k.p[(0, 1)], k.p[(1, 0)], k.a_prev),
        (1.25, -0.5, 0.2, 0.3, -2.0)
    );
    let rest = Kalman::at_rest(2.0, 0.25, 0.5);
    assert_eq!(rest.parts(), ([2.0, 0.25], [0.0; 4], 0.5));
}

#[test]
fn a_reading_exactly_at_the_gate_is_used_and_one_beyond_it_is_not() {
    // "Readings more than outlier_max from the prediction are rejected": at rest at 1 m the
    // prediction is exactly 1 m, and 1.25 m is exactly 0.25 m from it.
    let at = |y: f64| {
        let mut k = Kalman::from_parts([1.0, 0.0], [0.01, 0.0, 0.0, 0.01], 0.0);
        let used = k.process(y, 0.0, TS, 0.0005, 0.1, 0.25);
        (used, k.x[0])
    };
    let (used, z) = at(1.25);
    assert!(used && z > 1.0, "at the gate: used {used}, z {z}");
    for y in [1.25f64.next_up(), 0.75f64.next_down()] {
        assert_eq!(at(y), (false, 1.0), "{y} m, beyond the gate");
    }
    assert!(at(0.75).0, "at the gate below");
}

#[test]
fn a_reading_is_the_truth_plus_the_scaled_pair_then_floored() {
    // One draw per sample: the cosine branch (first) to the sonar, the sine branch to the
    // accelerometer, each times its standard deviation, added to the truth.
    let cfg = SensorConfig {
        seed: 9,
        ..SensorConfig::rolling_spider()
    };
    let mut s = Sensing::new(cfg, 2.0, 0.0, 0.0).expect("valid");
    let mut noise = Noise::new(9);
    for (j, z) in [2.0, 1.0, 0.5, 0.45, 0.44, 0.3, 0.0].into_iter().enumerate() {
        let az = 0.1 * j as f64 - 0.3;
        let (nz, na) = noise.pair();
        let r = s.read(z, az);
        assert_eq!(r.z_sonar, (z + 0.02 * nz).max(0.44), "sonar at {z} m");
        assert_eq!(r.az_imu, az + 0.273 * na, "accelerometer at {az} m/s^2");
    }
    let mut exact = Sensing::new(quiet(), 2.0, 0.0, 0.0).expect("valid");
    assert_eq!(
        exact.read(1.5, -0.25),
        Reading {
            z_sonar: 1.5,
            az_imu: -0.25,
            z_baro: 1.5,
        }
    );
    assert_eq!(exact.read(0.2, 0.0).z_sonar, 0.44);
}
