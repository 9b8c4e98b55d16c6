//! AltitudeSensing: the Rolling Spider's altitude sensing chain of [`landing::sensing`] (sonar
//! with its 0.44 m floor, z accelerometer, barometer, sensor delay, the support package's Kalman
//! filter on [z, vz], which fuses the bias-corrected barometer while the sonar reads its floor)
//! behind the FMI layer.
//!
//! Inputs are the plant's true `z`, `vz`, `az`. One doStep is one sample: it reads the inputs
//! held over the step (their values at its start) and its outputs at the end are what the
//! controller can use then: the readings `delay` samples old and the estimate after them. The
//! step size must equal `sample_time`. The inputs at exitInitializationMode are the initial
//! state the estimator starts from (their start values match QuadrotorPlant's `z0 = 2`).

use fmi_slave::{
    Causality as C, DefaultExperiment, Model, ModelInfo, StateError, StateReader, StateWriter, Value, VarType,
    Variability as V, Variable,
};
use landing::sensing::{Kalman, Reading, SensingState};
use landing::{Sensing, SensingOutput, SensorConfig};

/// Value references.
pub mod vr {
    /// True altitude \[m\] (input).
    pub const Z: u32 = 1;
    /// True vertical velocity [m/s] (input).
    pub const VZ: u32 = 2;
    /// True vertical acceleration [m/s2] (input).
    pub const AZ: u32 = 3;
    /// Delayed sonar reading \[m\].
    pub const Z_SONAR: u32 = 4;
    /// Delayed accelerometer reading [m/s2].
    pub const AZ_IMU: u32 = 5;
    /// Estimated altitude \[m\].
    pub const Z_EST: u32 = 6;
    /// Estimated vertical velocity [m/s].
    pub const VZ_EST: u32 = 7;
    /// Delayed barometer reading \[m\].
    pub const Z_BARO: u32 = 8;
    /// Estimate of the barometer's offset \[m\].
    pub const BARO_BIAS: u32 = 9;
    /// Whether the sample's sonar reading was fused (Boolean).
    pub const SONAR_USED: u32 = 10;
    /// Whether the sample's barometer reading was fused (Boolean).
    pub const BARO_USED: u32 = 11;
    /// Sample time \[s\].
    pub const SAMPLE_TIME: u32 = 20;
    /// Sonar noise standard deviation \[m\].
    pub const SONAR_NOISE: u32 = 21;
    /// Lowest sonar reading \[m\].
    pub const SONAR_MIN: u32 = 22;
    /// Accelerometer noise standard deviation per sample [m/s2].
    pub const ACCEL_NOISE: u32 = 23;
    /// Sensor delay \[samples\].
    pub const DELAY: u32 = 24;
    /// Kalman process noise Q.
    pub const KF_Q: u32 = 25;
    /// Kalman measurement noise R.
    pub const KF_R: u32 = 26;
    /// Outlier gate \[m\].
    pub const OUTLIER_MAX: u32 = 27;
    /// Noise seed.
    pub const SEED: u32 = 28;
    /// Noise on/off.
    pub const NOISE: u32 = 29;
    /// Barometer white noise standard deviation per sample \[m\].
    pub const BARO_NOISE: u32 = 30;
    /// Barometer drift (random walk) intensity \[m/sqrt(s)\].
    pub const BARO_DRIFT: u32 = 31;
    /// Kalman measurement noise R of the barometer \[m^2\].
    pub const BARO_KF_R: u32 = 32;
    /// Time constant of the barometer offset estimate \[s\].
    pub const BARO_BIAS_TIME: u32 = 33;
    /// Outlier gate of the barometer \[m\].
    pub const BARO_OUTLIER_MAX: u32 = 34;
}

const TABLE: [Variable; 27] = [
    Variable::time(0),
    Variable::input("z", vr::Z, "m", "True altitude (from QuadrotorPlant)"),
    Variable::input(
        "vz",
        vr::VZ,
        "m/s",
        "True vertical velocity (from QuadrotorPlant; initial state only)",
    ),
    Variable::input("az", vr::AZ, "m/s2", "True vertical acceleration (from QuadrotorPlant)"),
    Variable::discrete_output(
        "z_sonar",
        vr::Z_SONAR,
        "m",
        "Sonar reading, delay samples old (noise, floored at sonar_min)",
    ),
    Variable::discrete_output("az_imu", vr::AZ_IMU, "m/s2", "Accelerometer reading, delay samples old"),
    Variable::discrete_output("z_est", vr::Z_EST, "m", "Kalman estimate of the altitude"),
    Variable::discrete_output("vz_est", vr::VZ_EST, "m/s", "Kalman estimate of the vertical velocity"),
    Variable::discrete_output(
        "z_baro",
        vr::Z_BARO,
        "m",
        "Barometer reading, delay samples old (noise and drift)",
    ),
    Variable::discrete_output(
        "baro_bias",
        vr::BARO_BIAS,
        "m",
        "Estimate of the barometer's offset (learnt while the sonar is fused, subtracted when the barometer is)",
    ),
    Variable::new("sonar_used", vr::SONAR_USED, VarType::Boolean, C::Output, V::Discrete)
        .description("The sample's sonar reading was fused (above its floor and within the gate)"),
    Variable::new("baro_used", vr::BARO_USED, VarType::Boolean, C::Output, V::Discrete)
        .description("The sample's barometer reading was fused (the sonar on its floor, the barometer within its gate)"),
    Variable::parameter(
        "sample_time",
        vr::SAMPLE_TIME,
        "s",
        1e-6,
        1.0,
        "Sample period of sensors and estimator; every step must be this long (Parrot: 0.005 s)",
    ),
    Variable::parameter(
        "sonar_noise",
        vr::SONAR_NOISE,
        "m",
        0.0,
        10.0,
        "Standard deviation of the sonar noise (our choice, 0.02 m: no source gives one)",
    ),
    Variable::parameter(
        "sonar_min",
        vr::SONAR_MIN,
        "m",
        0.0,
        100.0,
        "Lowest sonar reading (Sensors.altSensorMin = 0.44 m)",
    ),
    Variable::parameter(
        "accel_noise",
        vr::ACCEL_NOISE,
        "m/s2",
        0.0,
        100.0,
        "Standard deviation of the z accelerometer noise per sample (sensorsVars.m: 0.273 m/s2 at 200 Hz)",
    ),
    Variable::new("delay", vr::DELAY, VarType::Int32, C::Parameter, V::Fixed)
        .min(1.0)
        .max(1000.0)
        .description("Sensor delay in samples (Sensors.sensorDelay = 1)"),
    Variable::parameter(
        "kf_q",
        vr::KF_Q,
        "m2/s2",
        0.0,
        1e3,
        "Kalman process noise on the velocity (Estimator.alt.kf.Q = 0.0005)",
    ),
    Variable::parameter(
        "kf_r",
        vr::KF_R,
        "m2",
        1e-12,
        1e3,
        "Kalman measurement noise of the sonar (Estimator.alt.kf.R = 0.1)",
    ),
    Variable::parameter(
        "outlier_max",
        vr::OUTLIER_MAX,
        "m",
        1e-9,
        1e3,
        "Sonar readings further than this from the prediction are rejected (deltaSonarToCurrentMax = 0.3 m)",
    ),
    Variable::new("seed", vr::SEED, VarType::Int32, C::Parameter, V::Fixed)
        .min(0.0)
        .max(2_147_483_647.0)
        .description("Seed of the noise (ChaCha8): the same seed gives the same noise everywhere"),
    Variable::new("noise", vr::NOISE, VarType::Boolean, C::Parameter, V::Fixed)
        .description("Noise on (true) or exact readings (false)"),
    Variable::parameter(
        "baro_noise",
        vr::BARO_NOISE,
        "m",
        0.0,
        100.0,
        "Standard deviation of the barometer's white noise per sample (stand-in 0.23 m: MS5611 0.027 mbar at about 8.4 m/hPa)",
    ),
    Variable::parameter(
        "baro_drift",
        vr::BARO_DRIFT,
        "m/s(1/2)",
        0.0,
        10.0,
        "Intensity of the barometer's random-walk drift in m/sqrt(s) (our choice, 0.01)",
    ),
    Variable::parameter(
        "baro_kf_r",
        vr::BARO_KF_R,
        "m2",
        1e-12,
        1e3,
        "Kalman measurement noise of the bias-corrected barometer (50 m2, chosen by measurement: docs/landing.md)",
    ),
    Variable::parameter(
        "baro_bias_time",
        vr::BARO_BIAS_TIME,
        "s",
        1e-9,
        1e4,
        "Time constant of the low-pass estimating the barometer's offset while the sonar is fused (our choice, 1.5 s)",
    ),
    Variable::parameter(
        "baro_outlier_max",
        vr::BARO_OUTLIER_MAX,
        "m",
        1e-9,
        1e3,
        "Barometer readings further than this from the prediction are rejected (our choice, 1 m)",
    ),
];

/// The FMU's model: the parameters, the inputs, and the chain once initialised.
#[derive(Debug, Clone)]
pub struct AltitudeSensing {
    config: SensorConfig,
    /// Inputs z \[m\], vz [m/s], az [m/s2].
    input: [f64; 3],
    chain: Sensing,
}

impl Default for AltitudeSensing {
    fn default() -> Self {
        let config = SensorConfig::rolling_spider();
        let input = [2.0, 0.0, 0.0];
        let chain =
            Sensing::new(config, input[0], input[1], input[2]).expect("the Rolling Spider's chain at 2 m is valid");
        AltitudeSensing { config, input, chain }
    }
}

impl Model for AltitudeSensing {
    const INFO: ModelInfo = ModelInfo {
        model_name: "AltitudeSensing",
        model_identifier: "AltitudeSensing",
        description: "Altitude sensing of a Parrot Rolling Spider: sonar (noise, 0.44 m floor), z accelerometer, \
                      one-sample sensor delay and the support package's Kalman filter on [z, vz]",
        generation_tool: concat!("fmu-sensing ", env!("CARGO_PKG_VERSION"), " (fmi-slave)"),
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 5.0,
            step_size: 0.005,
        },
    };
    const VARIABLES: &'static [Variable] = &TABLE;

    #[inline]
    fn get(&self, vr: u32) -> Value {
        let c = &self.config;
        let out = self.chain.output();
        let x = match vr {
            vr::Z => self.input[0],
            vr::VZ => self.input[1],
            vr::AZ => self.input[2],
            vr::Z_SONAR => out.z_sonar,
            vr::AZ_IMU => out.az_imu,
            vr::Z_EST => out.z_est,
            vr::VZ_EST => out.vz_est,
            vr::Z_BARO => out.z_baro,
            vr::BARO_BIAS => out.baro_bias,
            vr::SONAR_USED => return Value::Boolean(out.sonar_used),
            vr::BARO_USED => return Value::Boolean(out.baro_used),
            vr::SAMPLE_TIME => c.sample_time,
            vr::SONAR_NOISE => c.sonar_noise,
            vr::SONAR_MIN => c.sonar_min,
            vr::ACCEL_NOISE => c.accel_noise,
            // The table bounds delay to 1..=1000 and seed to 0..=i32::MAX (load checks both).
            vr::DELAY => return Value::Int32(i32::try_from(c.delay).unwrap_or(i32::MAX)),
            vr::KF_Q => c.process_noise,
            vr::KF_R => c.measurement_noise,
            vr::OUTLIER_MAX => c.outlier_max,
            vr::SEED => return Value::Int32(i32::try_from(c.seed).unwrap_or(i32::MAX)),
            vr::NOISE => return Value::Boolean(c.noise),
            vr::BARO_NOISE => c.baro_noise,
            vr::BARO_DRIFT => c.baro_drift,
            vr::BARO_KF_R => c.baro_measurement_noise,
            vr::BARO_BIAS_TIME => c.baro_bias_time,
            vr::BARO_OUTLIER_MAX => c.baro_outlier_max,
            _ => f64::NAN,
        };
        Value::Float64(x)
    }

    #[inline]
    fn set(&mut self, vr: u32, value: Value) {
        let c = &mut self.config;
        match (vr, value) {
            (vr::Z, Value::Float64(x)) => self.input[0] = x,
            (vr::VZ, Value::Float64(x)) => self.input[1] = x,
            (vr::AZ, Value::Float64(x)) => self.input[2] = x,
            (vr::SAMPLE_TIME, Value::Float64(x)) => c.sample_time = x,
            (vr::SONAR_NOISE, Value::Float64(x)) => c.sonar_noise = x,
            (vr::SONAR_MIN, Value::Float64(x)) => c.sonar_min = x,
            (vr::ACCEL_NOISE, Value::Float64(x)) => c.accel_noise = x,
            (vr::DELAY, Value::Int32(n)) => c.delay = usize::try_from(n).unwrap_or(1),
            (vr::KF_Q, Value::Float64(x)) => c.process_noise = x,
            (vr::KF_R, Value::Float64(x)) => c.measurement_noise = x,
            (vr::OUTLIER_MAX, Value::Float64(x)) => c.outlier_max = x,
            (vr::SEED, Value::Int32(n)) => c.seed = u64::try_from(n).unwrap_or(0),
            (vr::NOISE, Value::Boolean(b)) => c.noise = b,
            (vr::BARO_NOISE, Value::Float64(x)) => c.baro_noise = x,
            (vr::BARO_DRIFT, Value::Float64(x)) => c.baro_drift = x,
            (vr::BARO_KF_R, Value::Float64(x)) => c.baro_measurement_noise = x,
            (vr::BARO_BIAS_TIME, Value::Float64(x)) => c.baro_bias_time = x,
            (vr::BARO_OUTLIER_MAX, Value::Float64(x)) => c.baro_outlier_max = x,
            _ => {}
        }
    }

    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        let [z, vz, az] = self.input;
        self.chain = Sensing::new(self.config, z, vz, az).map_err(|e| e.to_string())?;
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), String> {
        let ts = self.config.sample_time;
        if (h - ts).abs() > 1e-9 * ts {
            return Err(format!(
                "step size h = {h} s differs from sample_time = {ts} s: the sensing chain samples once per step"
            ));
        }
        self.chain
            .step(self.input[0], self.input[2])
            .map(drop)
            .map_err(|e| e.to_string())
    }

    fn save(&self, w: &mut StateWriter) {
        let c = &self.config;
        for x in [c.sample_time, c.sonar_noise, c.sonar_min, c.accel_noise] {
            w.f64(x);
        }
        w.u64(c.delay as u64);
        for x in [c.process_noise, c.measurement_noise, c.outlier_max] {
            w.f64(x);
        }
        for x in [
            c.baro_noise,
            c.baro_drift,
            c.baro_measurement_noise,
            c.baro_bias_time,
            c.baro_outlier_max,
        ] {
            w.f64(x);
        }
        w.bool(c.noise);
        w.u64(c.seed);
        for x in self.input {
            w.f64(x);
        }
        let s = self.chain.state();
        for pos in [s.noise_word_pos, s.baro_word_pos] {
            w.u64(pos as u64);
            w.u64((pos >> 64) as u64);
        }
        w.f64(s.drift);
        for r in &s.line {
            w.f64(r.z_sonar);
            w.f64(r.az_imu);
            w.f64(r.z_baro);
        }
        let (x, p, a_prev) = s.kalman.parts();
        for v in x.into_iter().chain(p).chain([a_prev]) {
            w.f64(v);
        }
        let o = &s.out;
        for x in [o.z_sonar, o.az_imu, o.z_est, o.vz_est, o.z_baro, o.baro_bias] {
            w.f64(x);
        }
        w.bool(o.sonar_used);
        w.bool(o.baro_used);
    }

    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError> {
        let [sample_time, sonar_noise, sonar_min, accel_noise] = [(); 4].map(|()| r.f64());
        let delay = r.u64()?;
        let [process_noise, measurement_noise, outlier_max] = [(); 3].map(|()| r.f64());
        let [baro_noise, baro_drift, baro_measurement_noise, baro_bias_time, baro_outlier_max] =
            [(); 5].map(|()| r.f64());
        let config = SensorConfig {
            sample_time: sample_time?,
            sonar_noise: sonar_noise?,
            sonar_min: sonar_min?,
            accel_noise: accel_noise?,
            // The range is checked with the rest by `validate` below.
            delay: usize::try_from(delay).map_err(|_| StateError(format!("delay {delay} is out of range")))?,
            process_noise: process_noise?,
            measurement_noise: measurement_noise?,
            outlier_max: outlier_max?,
            baro_noise: baro_noise?,
            baro_drift: baro_drift?,
            baro_measurement_noise: baro_measurement_noise?,
            baro_bias_time: baro_bias_time?,
            baro_outlier_max: baro_outlier_max?,
            noise: r.bool()?,
            seed: r.u64()?,
        };
        if config.seed > i32::MAX as u64 {
            return Err(StateError(format!("seed {} is out of range", config.seed)));
        }
        config.validate().map_err(|e| StateError(e.to_string()))?;
        let [z, vz, az] = [(); 3].map(|()| r.f64());
        let input = [z?, vz?, az?];
        let [lo, hi, baro_lo, baro_hi] = [(); 4].map(|()| r.u64().map(u128::from));
        let drift = r.f64()?;
        let mut line = Vec::with_capacity(config.delay - 1);
        for _ in 1..config.delay {
            line.push(Reading {
                z_sonar: r.f64()?,
                az_imu: r.f64()?,
                z_baro: r.f64()?,
            });
        }
        let [x0, x1, p00, p01, p10, p11, a_prev] = [(); 7].map(|()| r.f64());
        let kalman = Kalman::from_parts([x0?, x1?], [p00?, p01?, p10?, p11?], a_prev?);
        let [zs, ai, ze, ve, zb, bb] = [(); 6].map(|()| r.f64());
        let state = SensingState {
            noise_word_pos: lo? | (hi? << 64),
            baro_word_pos: baro_lo? | (baro_hi? << 64),
            drift,
            line,
            kalman,
            out: SensingOutput {
                z_sonar: zs?,
                az_imu: ai?,
                z_est: ze?,
                vz_est: ve?,
                z_baro: zb?,
                baro_bias: bb?,
                sonar_used: r.bool()?,
                baro_used: r.bool()?,
            },
        };
        let chain = Sensing::from_state(config, state).map_err(|e| StateError(e.to_string()))?;
        Ok(AltitudeSensing { config, input, chain })
    }
}
