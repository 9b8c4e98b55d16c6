//! Benchmarks: Algorithm A1 as printed against the closed form for the 91-altitude table, the
//! energy-optimal solve of exitInitializationMode, one plant step, and one period of the
//! replanning guidance (each profile over a whole landing, and its costliest replans). Run with
//! `cargo bench -p landing`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use landing::beta::{algorithm_a1, printed_heights, BetaTable, Family, Grid};
use landing::guidance::{Guidance, GuidanceConfig, GuidanceInputs};
use landing::profiles::EnergyOptimal;
use landing::{build, Descent, Plant, ProfileKind, ProfileOptions, Vehicle};

fn beta_table(c: &mut Criterion) {
    let v = Vehicle::rolling_spider();
    let mut g = c.benchmark_group("beta_table_91_altitudes");
    g.sample_size(10);
    for family in [Family::FalseZero, Family::SpeedPenalty] {
        let grid = Grid::printed(family, 0.01).unwrap();
        g.bench_function(format!("a1_printed_ts_0.01_{}", family.as_str()), |b| {
            b.iter(|| algorithm_a1(&v, family, black_box(&grid)).unwrap())
        });
        g.bench_function(format!("closed_form_{}", family.as_str()), |b| {
            b.iter(|| BetaTable::closed_form(&v, family, black_box(&printed_heights())).unwrap())
        });
    }
    g.finish();
}

/// What the LandingReference FMU computes at exitInitializationMode for `energy_optimal`:
/// `landing::build`, i.e. the Pontryagin solve (free time, a given time, a touchdown speed).
fn energy_optimal_solve(c: &mut Criterion) {
    let v = Vehicle::rolling_spider();
    let d = Descent::landing(2.0).unwrap();
    let mut g = c.benchmark_group("energy_optimal_exit_initialization");
    for (name, t_land, v_touchdown) in [
        ("free_time", None, None),
        ("t_land_1.5", Some(1.5), None),
        ("v_touchdown_0.3", None, Some(0.3)),
    ] {
        let options = ProfileOptions {
            t_land,
            v_touchdown,
            ..ProfileOptions::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| build(ProfileKind::EnergyOptimal, &v, black_box(d), options).unwrap())
        });
    }
    g.finish();
}

fn plant_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant_step");
    for tau in [0.0, 0.02] {
        let v = Vehicle {
            tau_motor: tau,
            ..Vehicle::rolling_spider()
        };
        // High up, and restarted before it comes near the ground: this measures the flight step.
        let start = Plant::new(v, 1000.0, 0.0).unwrap();
        let mut p = start.clone();
        let mut k = 0u32;
        g.bench_function(format!("tau_{tau}"), |b| {
            b.iter(|| {
                // Alternate around hover so the vehicle stays airborne.
                k = k.wrapping_add(1);
                if p.state().z < 500.0 {
                    p = start.clone();
                }
                let thrust = v.hover_thrust() * if k.is_multiple_of(2) { 0.9 } else { 1.1 };
                black_box(p.step(black_box(thrust), 0.005).unwrap())
            })
        });
    }
    g.finish();
}

/// The inputs of a guided landing of `kind` (2 m -> 0.5 m from t = 1 s) on a plant 8 % heavy
/// with 10 % battery sag, with a PD on the reference: what one guidance sees, period by period.
fn recorded_landing(kind: ProfileKind) -> (GuidanceConfig, Vec<(f64, GuidanceInputs)>) {
    let nominal = Vehicle::rolling_spider();
    let limit = 0.92 * nominal.thrust_max();
    let cfg = GuidanceConfig::new(
        kind,
        Descent::new(2.0, 0.5, 1.0).unwrap(),
        ProfileOptions::default(),
        nominal,
        limit,
        0.273,
    );
    let plant = Vehicle {
        mass: nominal.mass * 1.08,
        omega_max: nominal.omega_max * 0.9,
        ..nominal
    };
    let mut g = Guidance::new(cfg.clone()).unwrap();
    let mut p = Plant::new(plant, 2.0, 0.0).unwrap();
    let (dt, mut t, mut u) = (0.005, 0.0, nominal.hover_thrust());
    let mut inputs = Vec::new();
    while g.output().phase != landing::guidance::Phase::Landed && t < 20.0 {
        let o = p.output();
        let input = GuidanceInputs {
            z_est: o.z,
            vz_est: o.vz,
            az_meas: o.az,
            thrust_cmd: u,
        };
        inputs.push((t, input));
        let r = g.step(t, dt, &input).unwrap().sample;
        p.step(u, dt).unwrap();
        let s = p.state();
        u = (r.thrust_ff + 2.0 * (r.z - s.z) + 0.5 * (r.vz - s.vz)).clamp(0.0, limit);
        t += dt;
    }
    (cfg, inputs)
}

/// One period of the replanning guidance, averaged over a whole landing of each profile (the
/// descent's periods only), and the costliest single replan: the energy-optimal cold start from
/// a moving state (a restored or disturbed guidance without its last plan).
fn guidance_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("guidance_period");
    for kind in ProfileKind::ALL {
        let (cfg, inputs) = recorded_landing(kind);
        let descent_from = inputs.iter().position(|(t, _)| *t >= 0.99).unwrap_or(0);
        // The guidance just before the descent, then every descending period in turn.
        let mut before = Guidance::new(cfg).unwrap();
        for (t, input) in &inputs[..descent_from] {
            before.step(*t, 0.005, input).unwrap();
        }
        let descent = &inputs[descent_from..];
        g.bench_function(format!("{kind}_per_landing_of_{}_periods", descent.len()), |b| {
            b.iter(|| {
                let mut guidance = before.clone();
                for (t, input) in descent {
                    black_box(guidance.step(*t, 0.005, black_box(input)).unwrap());
                }
            })
        });
    }
    let v = Vehicle {
        omega_max: Vehicle::rolling_spider().omega_at_thrust(0.7 * 0.92 * Vehicle::rolling_spider().thrust_max()),
        ..Vehicle::rolling_spider()
    };
    let d = Descent::new(1.4, 0.5, 0.0).unwrap();
    g.bench_function("energy_optimal_cold_start_from_a_moving_state", |b| {
        b.iter(|| EnergyOptimal::from_state(&v, black_box(d), black_box(-1.5), None, None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, beta_table, energy_optimal_solve, plant_step, guidance_step);
criterion_main!(benches);
