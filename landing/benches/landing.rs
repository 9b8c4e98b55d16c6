//! Benchmarks: Algorithm A1 as printed against the closed form for the 91-altitude table, the
//! energy-optimal solve of exitInitializationMode, and
//! one plant step. Run with `cargo bench -p landing`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use landing::beta::{algorithm_a1, printed_heights, BetaTable, Family, Grid};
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

criterion_group!(benches, beta_table, energy_optimal_solve, plant_step);
criterion_main!(benches);
