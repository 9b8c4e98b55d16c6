//! The Rolling Spider's altitude sensing chain, as the Parrot support package models it
//! (MathWorks' `asbQuadcopter` parameter scripts, summarised in `shared/NOTES.md`, "The Parrot
//! model's sensors, estimator and motors"):
//!
//! ```text
//! true z, az --> sonar (noise, 0.44 m floor), accelerometer (noise), barometer (noise, drift)
//!            --> sensor delay (`delay` samples)
//!            --> Kalman filter on [z, vz] driven by az, measuring the sonar above its floor
//!                and the bias-corrected barometer on it --> z_est, vz_est
//! ```
//!
//! One call of [`Sensing::step`] is one sample period `Ts` (the controller's, 5 ms). It samples
//! the true altitude and acceleration of the plant at `t_j` and returns what the controller can
//! use at `t_{j+1}`: the readings of the plant at `t_{j+1-delay}` and the estimate after
//! processing them. A fixed-step co-simulation exchanges values only at communication points, so
//! a reading taken at `t_j` cannot reach the controller before `t_{j+1}`: that one-step
//! exchange *is* the support package's one-sample sensor delay (`Sensors.sensorDelay = 1`);
//! `delay > 1` adds `delay - 1` samples in a delay line. Before the first reading has come
//! through, the outputs are the exact initial readings (the vehicle starts at rest at a known
//! altitude, as the Simulink model's initial conditions).
//!
//! The filter (the support package's `Estimator.alt.kf`), with `A = [1 Ts; 0 1]`,
//! `B = [Ts^2/2; Ts]`, `G = [0; 1]`, `H = [1 0]`, for each reading `(y_j, a_j)`:
//!
//! ```text
//! predict:  x- = A x + B a_{j-1},        P- = A P A' + G Q G'
//! update:   if |y_j - x-[0]| <= outlier_max:
//!               K = P- H' / (H P- H' + R),  x = x- + K (y_j - x-[0]),  P = (I - K H) P-
//!           else x = x-, P = P-   (the reading is an outlier: not used)
//! ```
//!
//! The measurement `y_j` is the sonar's while the sonar reads above its floor, with the support
//! package's `R` and gate. A sonar reading at (or below) `sonar_min` is the clamp, not an
//! altitude, and is not fused: the update then measures the barometer instead,
//! `y_j = z_baro_j - b`, with `R = baro_measurement_noise` and the gate `baro_outlier_max`.
//! `b` is the barometer's offset, estimated while the sonar is fused: after each update with
//! a sonar reading, `b += alpha (z_baro_j - x[0] - b)`, a first-order low-pass of
//! `z_baro - z_est` with the time constant `baro_bias_time`, discretised exactly
//! (`alpha = 1 - exp(-Ts / baro_bias_time)`); on the floor (and after a rejected sonar reading)
//! `b` is held. It starts at the barometer's exact initial offset, 0 (its drift at t = 0).
//! Above the floor the filter does exactly what the support package's does, the same
//! operations on the same numbers: the barometer only moves `b`.
//!
//! The barometer reads `z_baro = z + d + baro_noise n`: white noise `n` per sample and a drift
//! `d` that is a random walk, `d_{j+1} = d_j + baro_drift sqrt(Ts) m_j` from `d_0 = 0` (so
//! `Var d_j = baro_drift^2 j Ts`); `n_j`, `m_j` standard normal.
//!
//! i.e. the acceleration drives the prediction from one reading to the next (Simulink's
//! discrete Kalman filter with input `u[n]`: `x[n+1|n] = A x[n|n] + B u[n]`), and the estimate
//! reported is the filtered `x[n|n]`. The accelerometer is modelled as measuring the vertical
//! kinematic acceleration (gravity already removed, as the support package's estimator does
//! with the attitude before its altitude filter); in this one-dimensional model there is no
//! attitude to get wrong.
//!
//! Noise is white and Gaussian, drawn from ChaCha8 (`rand_chacha`, value-stable across
//! platforms) seeded with [`SensorConfig::seed`], through the Box-Muller transform computed
//! with the pure-Rust `libm` (so the same seed gives the same bits on every platform, not only
//! on this one). One draw per sample gives both noises (the cosine branch to the sonar, the sine
//! branch to the accelerometer), so the generator's position is the number of samples taken.
//! The barometer draws from a second generator, the same seed on ChaCha stream
//! [`BARO_STREAM`] (1), one pair per sample (the cosine branch to its white noise, the sine
//! branch to its drift's step): the sonar's and accelerometer's noise is the same as without a
//! barometer, sample for sample.

use crate::error::{Error, Result};
use nalgebra::{Matrix2, Vector2};
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// The sensing chain's parameters. Every default is the Rolling Spider's, with its source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// Sample period Ts \[s\]: 0.005 s, the support package's 200 Hz sample time of sensors,
    /// estimator and controller.
    pub sample_time: f64,
    /// Standard deviation of the sonar's white noise \[m\]: 0.02 m, **our choice**: the support
    /// package's scripts give no sonar noise. Ultrasonic rangefinders resolve a few mm to 1 cm
    /// at 0.5-2 m; a quadrotor altitude filter published for a sonar (WAVELab's Pelican height
    /// estimator) assumes 0.05 m (R = 0.0025 m^2). 2 cm sits between the two; the estimator's
    /// own R = 0.1 m^2 (0.32 m) is a deliberately distrustful tuning, not a sensor figure.
    pub sonar_noise: f64,
    /// The sonar's lowest reading \[m\]: 0.44 m (`Sensors.altSensorMin`); below it the sonar
    /// reads 0.44 m.
    pub sonar_min: f64,
    /// Standard deviation of the z accelerometer's white noise per sample [m/s^2]: 0.273 m/s^2,
    /// from the band-limited white noise power 0.8 x 0.0215786550496705^2 (m/s^2)^2 s of
    /// `sensorsVars.m` over the 0.005 s sample time (variance = power / Ts).
    pub accel_noise: f64,
    /// Sensor delay \[samples\], >= 1: 1 (`Sensors.sensorDelay = 1`). The controller at `t_k`
    /// sees the plant as it was at `t_{k-delay}`.
    pub delay: usize,
    /// Process noise Q on the velocity [(m/s)^2]: 0.0005 (`Estimator.alt.kf.Q`, `G = [0; 1]`).
    pub process_noise: f64,
    /// Measurement noise R of the sonar [m^2]: 0.1 (`Estimator.alt.kf.R`).
    pub measurement_noise: f64,
    /// Sonar readings further than this from the predicted altitude are rejected \[m\]: 0.3 m
    /// (`Estimator.alt.deltaSonarToCurrentMax`).
    pub outlier_max: f64,
    /// Standard deviation of the barometer's white noise per sample \[m\]: 0.23 m, a **stated
    /// stand-in**: the Rolling Spider's own pressure sensor's figures are not in the project's
    /// sources. An MS5611-class MEMS barometer resolves 0.027 mbar RMS at OSR 1024 (MS5611-01BA03
    /// datasheet; AirSim's barometer model, `BarometerSimpleParams`, uses the same figure), and
    /// at sea level 1 hPa (1 mbar) is about 8.4 m of altitude (8.3 m in the standard
    /// atmosphere at 15 C): 0.027 x 8.4 = 0.23 m. It is applied to every 5 ms sample.
    pub baro_noise: f64,
    /// Intensity of the barometer's drift, a random walk \[m/sqrt(s)\]: 0.01 m/sqrt(s), **our
    /// choice** (3 cm after 10 s, 8 cm after a minute). A random walk rather than a first-order
    /// Gauss-Markov process: over a landing of seconds a Gauss-Markov drift with a correlation
    /// time of minutes to hours (AirSim's is 1 h) is one.
    pub baro_drift: f64,
    /// Measurement noise R of the bias-corrected barometer \[m^2\]: 50 m^2, **chosen by
    /// measurement** (docs/landing.md): the worst touchdown speed of the tuner's validation runs
    /// over R in {0.0529 (the barometer's noise variance), 1, 3, 13.2 (its variance scaled like
    /// the support package's sonar R, 250x), 50, 1000}. Trusted more, the barometer's 0.23 m
    /// noise jolts the estimate below the sonar's floor, and the guidance and the controller
    /// with it; over the second or two below the floor the accelerometer carries the estimate
    /// and the barometer only keeps it from drifting.
    pub baro_measurement_noise: f64,
    /// Time constant of the low-pass that estimates the barometer's offset while the sonar is
    /// fused \[s\]: 1.5 s, **our choice**, near the 1.6 s that minimises the variance of the
    /// estimate of a random-walk offset under white noise, `baro_drift^2 tau / 2` (lag) +
    /// `baro_noise^2 Ts / (2 tau)` (noise), at `tau = baro_noise sqrt(Ts) / baro_drift`.
    pub baro_bias_time: f64,
    /// Bias-corrected barometer readings further than this from the predicted altitude are
    /// rejected \[m\]: 1.0 m, **our choice**: about 4.3 standard deviations of `baro_noise`
    /// (a false rejection every ~6 minutes at 200 Hz), where the sonar's 0.3 m gate would
    /// reject one reading in five.
    pub baro_outlier_max: f64,
    /// Noise on (true) or off: off, the readings are exact (floor and delay still apply).
    pub noise: bool,
    /// Seed of the noise: the same seed gives the same noise on every platform and thread.
    pub seed: u64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self::rolling_spider()
    }
}

/// The largest sensor delay accepted \[samples\].
pub const MAX_DELAY: usize = 1000;

fn in_range(name: &'static str, x: f64, lo: f64, hi: f64, lo_open: bool, unit: &str) -> Result<()> {
    let above = if lo_open { x > lo } else { x >= lo };
    if x.is_finite() && above && x <= hi {
        Ok(())
    } else {
        let open = if lo_open { "(" } else { "[" };
        Err(Error::range(
            name,
            x,
            format!("must be in {open}{lo}, {hi}] {unit}").trim_end().to_string(),
        ))
    }
}

impl SensorConfig {
    /// The Rolling Spider's sensing chain (the defaults listed on the fields), noise on, seed 0.
    pub fn rolling_spider() -> Self {
        SensorConfig {
            sample_time: 0.005,
            sonar_noise: 0.02,
            sonar_min: 0.44,
            accel_noise: 0.273,
            delay: 1,
            process_noise: 0.0005,
            measurement_noise: 0.1,
            outlier_max: 0.3,
            baro_noise: 0.23,
            baro_drift: 0.01,
            baro_measurement_noise: 50.0,
            baro_bias_time: 1.5,
            baro_outlier_max: 1.0,
            noise: true,
            seed: 0,
        }
    }

    /// Checks every field; the error names the first bad one and its allowed range.
    pub fn validate(&self) -> Result<()> {
        in_range("sample_time", self.sample_time, 0.0, 1.0, true, "s")?;
        in_range("sonar_noise", self.sonar_noise, 0.0, 10.0, false, "m")?;
        in_range("sonar_min", self.sonar_min, 0.0, 100.0, false, "m")?;
        in_range("accel_noise", self.accel_noise, 0.0, 100.0, false, "m/s^2")?;
        if !(1..=MAX_DELAY).contains(&self.delay) {
            return Err(Error::range(
                "delay",
                self.delay as f64,
                format!("must be in [1, {MAX_DELAY}] samples"),
            ));
        }
        in_range("process_noise", self.process_noise, 0.0, 1e3, false, "(m/s)^2")?;
        in_range("measurement_noise", self.measurement_noise, 0.0, 1e3, true, "m^2")?;
        in_range("outlier_max", self.outlier_max, 0.0, 1e3, true, "m")?;
        in_range("baro_noise", self.baro_noise, 0.0, 100.0, false, "m")?;
        in_range("baro_drift", self.baro_drift, 0.0, 10.0, false, "m/sqrt(s)")?;
        in_range(
            "baro_measurement_noise",
            self.baro_measurement_noise,
            0.0,
            1e3,
            true,
            "m^2",
        )?;
        in_range("baro_bias_time", self.baro_bias_time, 0.0, 1e4, true, "s")?;
        in_range("baro_outlier_max", self.baro_outlier_max, 0.0, 1e3, true, "m")
    }

    /// The gain of the barometer's offset low-pass per sample, `1 - exp(-Ts / baro_bias_time)`
    /// (its exact discretisation; `libm`, so the same bits on every platform).
    fn bias_gain(&self) -> f64 {
        -libm::expm1(-self.sample_time / self.baro_bias_time)
    }
}

/// One sample of the raw sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Sonar altitude \[m\] (>= `sonar_min`).
    pub z_sonar: f64,
    /// Accelerometer, vertical acceleration [m/s^2].
    pub az_imu: f64,
    /// Barometer altitude \[m\] (the true altitude plus drift and noise).
    pub z_baro: f64,
}

/// What the chain delivers to the controller at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingOutput {
    /// The delayed sonar reading \[m\].
    pub z_sonar: f64,
    /// The delayed accelerometer reading [m/s^2].
    pub az_imu: f64,
    /// Estimated altitude \[m\].
    pub z_est: f64,
    /// Estimated vertical velocity [m/s].
    pub vz_est: f64,
    /// The delayed barometer reading \[m\].
    pub z_baro: f64,
    /// The estimate of the barometer's offset from the altitude \[m\] (subtracted from
    /// `z_baro` when the barometer is fused).
    pub baro_bias: f64,
    /// Whether this sample's sonar reading was fused (above the floor and within the gate).
    pub sonar_used: bool,
    /// Whether this sample's barometer reading was fused (the sonar on its floor and the
    /// barometer within its gate). The accelerometer always drives the prediction; before
    /// the first reading neither flag is set.
    pub baro_used: bool,
}

/// The altitude Kalman filter on x = [z, vz] (see the module docs for its equations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kalman {
    /// The estimate x = [z, vz] [m, m/s].
    pub x: Vector2<f64>,
    /// Its covariance P.
    pub p: Matrix2<f64>,
    /// The acceleration of the previous reading, which drives the next prediction [m/s^2].
    pub a_prev: f64,
}

impl Kalman {
    /// A filter at the exactly known state (z, vz) with acceleration `a` (P = 0).
    pub fn at_rest(z: f64, vz: f64, a: f64) -> Self {
        Kalman {
            x: Vector2::new(z, vz),
            p: Matrix2::zeros(),
            a_prev: a,
        }
    }

    /// A filter from its numbers: x = [z, vz], P row by row, the previous acceleration.
    pub fn from_parts(x: [f64; 2], p: [f64; 4], a_prev: f64) -> Self {
        Kalman {
            x: Vector2::from(x),
            p: Matrix2::new(p[0], p[1], p[2], p[3]),
            a_prev,
        }
    }

    /// Its numbers: x = [z, vz], P row by row, the previous acceleration.
    pub fn parts(&self) -> ([f64; 2], [f64; 4], f64) {
        let p = &self.p;
        (
            [self.x[0], self.x[1]],
            [p[(0, 0)], p[(0, 1)], p[(1, 0)], p[(1, 1)]],
            self.a_prev,
        )
    }

    /// One reading: predict over `ts` \[s\] with the previous acceleration, then update with the
    /// altitude measurement `y` \[m\] (measurement noise `rm` \[m^2\]) unless it lies further
    /// than `outlier_max` \[m\] from the prediction; `az` [m/s^2] is the acceleration of this
    /// reading, which drives the next prediction. Returns whether `y` was used.
    #[inline]
    pub fn process(&mut self, y: f64, az: f64, ts: f64, q: f64, rm: f64, outlier_max: f64) -> bool {
        let a = Matrix2::new(1.0, ts, 0.0, 1.0);
        let b = Vector2::new(0.5 * ts * ts, ts);
        let x = a * self.x + b * self.a_prev;
        let mut p = a * self.p * a.transpose();
        p[(1, 1)] += q;
        self.a_prev = az;
        let innovation = y - x[0];
        if innovation.abs() > outlier_max {
            self.x = x;
            self.p = p;
            return false;
        }
        let k = p.column(0) / (p[(0, 0)] + rm);
        self.x = x + k * innovation;
        // (I - K H) P with H = [1 0].
        let kh = Matrix2::new(k[0], 0.0, k[1], 0.0);
        self.p = (Matrix2::identity() - kh) * p;
        true
    }
}

/// Pairs [`Noise`] draws ahead: the draws of a block are independent, so the processor
/// overlaps their logarithms, square roots and sines, which one draw at a time it runs back to
/// back (the noise draw was the largest cost of a sensing step, measured with perf).
const AHEAD: usize = 32;

/// Seeded Gaussian noise: ChaCha8 and Box-Muller (see the module docs). Draws are made in
/// blocks of `AHEAD` pairs; every pair is computed from the same two uniforms with the same
/// operations as one at a time, so the numbers do not depend on the blocking.
#[derive(Debug, Clone)]
pub struct Noise {
    rng: ChaCha8Rng,
    /// Pairs drawn ahead; the next one is `ahead[next]` (none left when `next == AHEAD`).
    ahead: [(f64, f64); AHEAD],
    next: usize,
}

/// 32-bit words of the generator's stream one pair takes (two `next_u64`).
const WORDS_PER_PAIR: u128 = 4;

/// ChaCha's positions count modulo 2^68 words (a 64-bit block counter of 16-word blocks).
const WORD_POS_MASK: u128 = (1 << 68) - 1;

impl Noise {
    /// The generator for `seed`, at its start.
    pub fn new(seed: u64) -> Self {
        Self::from_rng(ChaCha8Rng::seed_from_u64(seed))
    }

    /// The generator for `seed` after `word_pos` 32-bit words ([`Noise::word_pos`]).
    pub fn at(seed: u64, word_pos: u128) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_word_pos(word_pos);
        Self::from_rng(rng)
    }

    /// The generator for `seed` on ChaCha stream `stream` after `word_pos` 32-bit words (stream
    /// 0 is [`Noise::at`]'s; every stream of a seed is independent of the others).
    pub fn on_stream(seed: u64, stream: u64, word_pos: u128) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        rng.set_word_pos(word_pos);
        Self::from_rng(rng)
    }

    fn from_rng(rng: ChaCha8Rng) -> Self {
        Noise {
            rng,
            ahead: [(0.0, 0.0); AHEAD],
            next: AHEAD,
        }
    }

    /// The position in the stream of the next pair [32-bit words] (the pairs drawn ahead are
    /// not counted as taken).
    pub fn word_pos(&self) -> u128 {
        let unused = (AHEAD - self.next) as u128 * WORDS_PER_PAIR;
        self.rng.get_word_pos().wrapping_sub(unused) & WORD_POS_MASK
    }

    /// A uniform number in [0, 1) with 53 random bits.
    #[inline]
    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Two independent standard normal numbers (Box-Muller, `libm`). The sine and cosine
    /// come from one `libm::sincos`, which shares the argument reduction and the kernels of
    /// `libm::sin` and `libm::cos` and returns their bits (tested in this module).
    #[inline]
    pub fn pair(&mut self) -> (f64, f64) {
        if self.next == AHEAD {
            self.draw_ahead();
        }
        let p = self.ahead[self.next];
        self.next += 1;
        p
    }

    /// Draws the next `AHEAD` pairs.
    #[inline(never)]
    fn draw_ahead(&mut self) {
        let mut uniforms = [(0.0, 0.0); AHEAD];
        for u in &mut uniforms {
            let u1 = 1.0 - self.uniform(); // (0, 1]: ln is finite
            *u = (u1, self.uniform());
        }
        for (slot, (u1, u2)) in self.ahead.iter_mut().zip(uniforms) {
            let radius = libm::sqrt(-2.0 * libm::log(u1));
            let angle = 2.0 * std::f64::consts::PI * u2;
            let (sin, cos) = libm::sincos(angle);
            *slot = (radius * cos, radius * sin);
        }
        self.next = 0;
    }
}

impl PartialEq for Noise {
    /// The same stream at the same position (however many pairs each has drawn ahead).
    fn eq(&self, other: &Self) -> bool {
        self.rng.get_seed() == other.rng.get_seed()
            && self.rng.get_stream() == other.rng.get_stream()
            && self.word_pos() == other.word_pos()
    }
}

/// The ChaCha stream of the barometer's noise and drift (the sonar's and accelerometer's is 0).
pub const BARO_STREAM: u64 = 1;

/// The whole chain: sensors, delay line, estimator, and the noise generators.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensing {
    config: SensorConfig,
    noise: Noise,
    /// The barometer's generator (seed `config.seed`, stream [`BARO_STREAM`]).
    baro_noise: Noise,
    /// The barometer's drift at the next reading \[m\].
    drift: f64,
    /// The offset low-pass's gain per sample ([`SensorConfig`]'s `bias_gain`).
    bias_gain: f64,
    /// The `delay - 1` readings taken but not yet delivered, oldest first.
    line: VecDeque<Reading>,
    kalman: Kalman,
    out: SensingOutput,
}

/// Everything that changes while the chain runs (for FMU states).
#[derive(Debug, Clone, PartialEq)]
pub struct SensingState {
    /// The noise generator's position [32-bit words].
    pub noise_word_pos: u128,
    /// The barometer's noise generator's position (stream [`BARO_STREAM`]) [32-bit words].
    pub baro_word_pos: u128,
    /// The barometer's drift at the next reading \[m\].
    pub drift: f64,
    /// Readings in the delay line, oldest first (`delay - 1` of them).
    pub line: Vec<Reading>,
    /// The filter.
    pub kalman: Kalman,
    /// The last output (its `baro_bias` is the barometer's offset estimate the next update
    /// starts from).
    pub out: SensingOutput,
}

impl Sensing {
    /// The chain for a vehicle at altitude `z0` \[m\] with velocity `vz0` [m/s] and acceleration
    /// `az0` [m/s^2]: the samples before the first one are taken as that state held (exact for
    /// a vehicle at rest, as the tuning scenario starts), so the estimate starts there with
    /// P = 0 and the delay line holds exact readings of it (the barometer's with drift 0, so its
    /// offset estimate starts at the exact 0).
    pub fn new(config: SensorConfig, z0: f64, vz0: f64, az0: f64) -> Result<Self> {
        config.validate()?;
        for (name, x) in [("z0", z0), ("vz0", vz0), ("az0", az0)] {
            if !x.is_finite() {
                return Err(Error::range(name, x, "must be finite"));
            }
        }
        let first = Reading {
            z_sonar: z0.max(config.sonar_min),
            az_imu: az0,
            z_baro: z0,
        };
        let kalman = Kalman::at_rest(z0, vz0, az0);
        let mut line = VecDeque::with_capacity(config.delay);
        line.extend(std::iter::repeat_n(first, config.delay - 1));
        Ok(Sensing {
            config,
            noise: Noise::new(config.seed),
            baro_noise: Noise::on_stream(config.seed, BARO_STREAM, 0),
            drift: 0.0,
            bias_gain: config.bias_gain(),
            line,
            kalman,
            out: SensingOutput {
                z_sonar: first.z_sonar,
                az_imu: first.az_imu,
                z_est: z0,
                vz_est: vz0,
                z_baro: first.z_baro,
                baro_bias: 0.0,
                sonar_used: false,
                baro_used: false,
            },
        })
    }

    /// The parameters.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// The current output (after [`Sensing::new`]: the exact initial state).
    #[inline]
    pub fn output(&self) -> SensingOutput {
        self.out
    }

    /// The raw sensors sampling the true altitude `z` \[m\] and acceleration `az` [m/s^2]:
    /// noise added, then the sonar floored at `sonar_min`; the barometer reads with the current
    /// drift, which then takes its random-walk step.
    #[inline]
    pub fn read(&mut self, z: f64, az: f64) -> Reading {
        let c = &self.config;
        let (nz, na) = if c.noise { self.noise.pair() } else { (0.0, 0.0) };
        let (nb, nd) = if c.noise { self.baro_noise.pair() } else { (0.0, 0.0) };
        let z_baro = z + self.drift + c.baro_noise * nb;
        self.drift += c.baro_drift * libm::sqrt(c.sample_time) * nd;
        Reading {
            z_sonar: (z + c.sonar_noise * nz).max(c.sonar_min),
            az_imu: az + c.accel_noise * na,
            z_baro,
        }
    }

    /// One sample period: reads the plant's true `z` \[m\] and `az` [m/s^2] (at the start of the
    /// period), and returns the output at its end (see the module docs). A non-finite input
    /// is refused and leaves the chain unchanged.
    #[inline]
    pub fn step(&mut self, z: f64, az: f64) -> Result<SensingOutput> {
        if !z.is_finite() {
            return Err(Error::range("z", z, "must be finite m"));
        }
        if !az.is_finite() {
            return Err(Error::range("az", az, "must be finite m/s^2"));
        }
        let fresh = self.read(z, az);
        // With delay 1 (the default) the line is empty and the reading goes straight through.
        let r = if self.line.is_empty() {
            fresh
        } else {
            self.line.push_back(fresh);
            self.line.pop_front().unwrap_or(fresh)
        };
        let c = &self.config;
        let (ts, q) = (c.sample_time, c.process_noise);
        let mut bias = self.out.baro_bias;
        let (sonar_used, baro_used) = if r.z_sonar > c.sonar_min {
            let used = self
                .kalman
                .process(r.z_sonar, r.az_imu, ts, q, c.measurement_noise, c.outlier_max);
            if used {
                bias += self.bias_gain * (r.z_baro - self.kalman.x[0] - bias);
            }
            (used, false)
        } else {
            // The sonar reads its floor: not an altitude.
            let y = r.z_baro - bias;
            let used = self
                .kalman
                .process(y, r.az_imu, ts, q, c.baro_measurement_noise, c.baro_outlier_max);
            (false, used)
        };
        self.out = SensingOutput {
            z_sonar: r.z_sonar,
            az_imu: r.az_imu,
            z_est: self.kalman.x[0],
            vz_est: self.kalman.x[1],
            z_baro: r.z_baro,
            baro_bias: bias,
            sonar_used,
            baro_used,
        };
        Ok(self.out)
    }

    /// Everything that changes while the chain runs.
    pub fn state(&self) -> SensingState {
        SensingState {
            noise_word_pos: self.noise.word_pos(),
            baro_word_pos: self.baro_noise.word_pos(),
            drift: self.drift,
            line: self.line.iter().copied().collect(),
            kalman: self.kalman,
            out: self.out,
        }
    }

    /// The chain of `config` in `state` (from [`Sensing::state`]); refuses a state that does not
    /// fit the configuration (delay line length, non-finite numbers, the barometer's drift and
    /// offset estimate included).
    pub fn from_state(config: SensorConfig, state: SensingState) -> Result<Self> {
        config.validate()?;
        if state.line.len() != config.delay - 1 {
            return Err(Error::range(
                "delay line",
                state.line.len() as f64,
                format!("must hold delay - 1 = {} readings", config.delay - 1),
            ));
        }
        let k = &state.kalman;
        let o = &state.out;
        let numbers = state
            .line
            .iter()
            .flat_map(|r| [r.z_sonar, r.az_imu, r.z_baro])
            .chain(k.x.iter().copied())
            .chain(k.p.iter().copied())
            .chain([k.a_prev, o.z_sonar, o.az_imu, o.z_est, o.vz_est])
            .chain([o.z_baro, o.baro_bias, state.drift]);
        for x in numbers {
            if !x.is_finite() {
                return Err(Error::range("sensing state", x, "every number must be finite"));
            }
        }
        let mut line = VecDeque::with_capacity(config.delay);
        line.extend(state.line);
        Ok(Sensing {
            config,
            noise: Noise::at(config.seed, state.noise_word_pos),
            baro_noise: Noise::on_stream(config.seed, BARO_STREAM, state.baro_word_pos),
            drift: state.drift,
            bias_gain: config.bias_gain(),
            line,
            kalman: state.kalman,
            out: state.out,
        })
    }
}
