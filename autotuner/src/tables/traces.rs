//! Open-loop traces straight from `landing`: a profile sampled on a time grid, the plant
//! flown under a thrust table, and the sensing chain fed a table of true states. They are the native side of the FMU comparisons (fmpy and the
//! `fmi` importer must reproduce them) and a quick look for users.

use landing::{build, Descent, Plant, ProfileKind, ProfileOptions, Sensing, SensorConfig, Vehicle};
use std::fmt::Write as _;

/// A profile sampled at `t = k dt`, k = 0..=round(stop/dt), as CSV
/// (`t,z_ref,vz_ref,az_ref,thrust_ff,landed`).
pub fn reference_csv(
    vehicle: &Vehicle,
    kind: ProfileKind,
    descent: Descent,
    options: ProfileOptions,
    dt: f64,
    stop: f64,
) -> landing::Result<String> {
    let n = steps(dt, stop)?;
    let p = build(kind, vehicle, descent, options)?;
    let mut s = String::from("t,z_ref,vz_ref,az_ref,thrust_ff,landed\n");
    for k in 0..=n {
        let t = k as f64 * dt;
        let x = p.sample(t);
        let _ = writeln!(
            s,
            "{t:?},{:?},{:?},{:?},{:?},{}",
            x.z, x.vz, x.az, x.thrust_ff, x.landed as u8
        );
    }
    Ok(s)
}

/// The plant from (`z0`, `vz0`) under a thrust table: the command `thrust[k]` \[N\] is held over
/// [k dt, (k+1) dt]. CSV `t,z,vz,az,thrust,omega,power,energy,on_ground,touchdown_speed`, the
/// first row the initial state and one row after each step.
pub fn plant_csv(vehicle: &Vehicle, z0: f64, vz0: f64, thrust: &[f64], dt: f64) -> landing::Result<String> {
    check_dt(dt)?;
    let mut plant = Plant::new(*vehicle, z0, vz0)?;
    let mut s = String::from("t,z,vz,az,thrust,omega,power,energy,on_ground,touchdown_speed\n");
    let mut row = |t: f64, o: &landing::PlantOutput| {
        let _ = writeln!(
            s,
            "{t:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{},{:?}",
            o.z, o.vz, o.az, o.thrust, o.omega, o.power, o.energy, o.on_ground as u8, o.touchdown_speed
        );
    };
    row(0.0, &plant.output());
    for (k, &cmd) in thrust.iter().enumerate() {
        let o = plant.step(cmd, dt)?;
        row((k + 1) as f64 * dt, &o);
    }
    Ok(s)
}

/// The sensing chain of `config` started at the first row of `states` (z \[m\], vz [m/s], az
/// [m/s^2]) and stepped once per row (the row's z and az held over the sample). CSV
/// `t,z_sonar,az_imu,z_est,vz_est`, the first row the initial output and one row after each
/// step, at `t = k config.sample_time`.
pub fn sensing_csv(config: SensorConfig, states: &[[f64; 3]]) -> landing::Result<String> {
    let [z0, vz0, az0] = *states.first().ok_or(landing::Error::OutOfRange {
        name: "inputs",
        value: 0.0,
        allowed: "need at least one row".into(),
    })?;
    let mut chain = Sensing::new(config, z0, vz0, az0)?;
    let mut s = String::from("t,z_sonar,az_imu,z_est,vz_est\n");
    let mut row = |t: f64, o: &landing::SensingOutput| {
        let _ = writeln!(s, "{t:?},{:?},{:?},{:?},{:?}", o.z_sonar, o.az_imu, o.z_est, o.vz_est);
    };
    row(0.0, &chain.output());
    for (k, &[z, _, az]) in states.iter().enumerate() {
        let o = chain.step(z, az)?;
        row((k + 1) as f64 * config.sample_time, &o);
    }
    Ok(s)
}

/// Reads a table of true states for [`sensing_csv`]: `z,vz,az` per line; blank lines, `#`
/// comments and a non-numeric header line are skipped.
pub fn parse_state_table(text: &str) -> Result<Vec<[f64; 3]>, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
        match parsed {
            Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => out.push([v[0], v[1], v[2]]),
            Ok(v) if v.len() == 3 => return Err(format!("state table line {}: a value is not finite", i + 1)),
            Ok(v) => {
                return Err(format!(
                    "state table line {}: {} fields, expected 3 (z,vz,az)",
                    i + 1,
                    v.len()
                ))
            }
            Err(_) if out.is_empty() && i == 0 => {} // a header
            Err(_) => return Err(format!("state table line {}: '{line}' is not three numbers", i + 1)),
        }
    }
    if out.is_empty() {
        return Err("state table has no rows".into());
    }
    Ok(out)
}

/// Reads a thrust table: one value \[N\] per line (or the last comma-separated field of each
/// line); blank lines, `#` comments and a non-numeric header line are skipped.
pub fn parse_thrust_table(text: &str) -> Result<Vec<f64>, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let field = line.rsplit(',').next().unwrap_or(line).trim();
        match field.parse::<f64>() {
            Ok(v) if v.is_finite() => out.push(v),
            Ok(v) => return Err(format!("thrust table line {}: {v} is not finite", i + 1)),
            Err(_) if out.is_empty() && i == 0 => {} // a header
            Err(_) => return Err(format!("thrust table line {}: '{field}' is not a number", i + 1)),
        }
    }
    if out.is_empty() {
        return Err("thrust table has no values".into());
    }
    Ok(out)
}

fn check_dt(dt: f64) -> landing::Result<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(landing::Error::OutOfRange {
            name: "dt",
            value: dt,
            allowed: "must be finite and > 0 s".into(),
        })
    }
}

fn steps(dt: f64, stop: f64) -> landing::Result<usize> {
    check_dt(dt)?;
    if !(stop.is_finite() && stop >= 0.0 && stop / dt <= 1e7) {
        return Err(landing::Error::OutOfRange {
            name: "stop",
            value: stop,
            allowed: format!("must be finite, >= 0 s and at most 1e7 steps of dt = {dt} s"),
        });
    }
    Ok((stop / dt).round() as usize)
}
