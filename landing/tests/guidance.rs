//! The landing guidance: seamless replanning, the estimators against independent
//! computations, closed-loop landings of vehicles the open-loop profiles crash, and bad input.

use landing::guidance::plan::{replan, shape_for, Outcome, Plan};
use landing::guidance::{
    Capability, CeilingConfig, Guidance, GuidanceConfig, GuidanceInputs, HoverConfig, HoverThrust, Notice, Phase,
    ThrustCeiling,
};
use landing::profiles::energy_optimal::{convex, EnergyOptimal};
use landing::{build, Descent, Plant, Profile, ProfileKind, ProfileOptions, Vehicle};

const H_START: f64 = 2.0;
const H_END: f64 = 0.5;
const T_START: f64 = 1.0;
const DT: f64 = 0.005;
const ACCEL_NOISE: f64 = 0.273;

fn nominal() -> Vehicle {
    Vehicle::rolling_spider()
}

/// The loop's limit: 92 % of T_max.
fn thrust_max() -> f64 {
    0.92 * nominal().thrust_max()
}

fn config(kind: ProfileKind) -> GuidanceConfig {
    GuidanceConfig::new(
        kind,
        Descent::new(H_START, H_END, T_START).expect("descent"),
        ProfileOptions::default(),
        nominal(),
        thrust_max(),
        ACCEL_NOISE,
    )
}

/// The capability of the nominal vehicle with the default reserve.
fn nominal_capability(reserve: f64) -> Capability {
    let v = nominal();
    Capability {
        mass: v.mass,
        g: v.g,
        thrust_min: v.thrust_min(),
        thrust_plan: reserve * thrust_max(),
        thrust_full: thrust_max(),
    }
}

/// The open-loop profile of `kind` for the vehicle `cap` plans with, from rest at height h.
fn open_loop(kind: ProfileKind, cap: &Capability) -> Box<dyn Profile> {
    let vehicle = cap.plan_vehicle(&nominal());
    build(
        kind,
        &vehicle,
        Descent::new(H_START - H_END, 0.0, 0.0).expect("descent"),
        ProfileOptions::default(),
    )
    .expect("profile")
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn from_rest_the_plan_is_the_open_loop_profile() {
    let cap = nominal_capability(0.8);
    let h = H_START - H_END;
    for kind in ProfileKind::ALL {
        let vehicle = cap.plan_vehicle(&nominal());
        let mut shape = shape_for(kind, &ProfileOptions::default(), &vehicle, h, 0.0).expect("shape");
        let (plan, outcome) = replan(&mut shape, &nominal(), &cap, (0.0, h, 0.0), None);
        assert_eq!(outcome, Outcome::Planned, "{kind}");
        let profile = open_loop(kind, &cap);
        assert!(
            close(plan.duration(), profile.duration(), 1e-9),
            "{kind}: {} vs {}",
            plan.duration(),
            profile.duration()
        );
        for i in 0..200 {
            let s = profile.duration() * i as f64 / 200.0;
            let (a, b) = (plan.at(s), profile.relative(s));
            assert!(close(a.z, b.z, 1e-9), "{kind} z at {s}: {} vs {}", a.z, b.z);
            assert!(close(a.vz, b.vz, 1e-8), "{kind} vz at {s}: {} vs {}", a.vz, b.vz);
            assert!(close(a.az, b.az, 1e-7), "{kind} az at {s}: {} vs {}", a.az, b.az);
        }
    }
}

#[test]
fn replanning_from_the_predicted_state_keeps_the_plan() {
    let cap = nominal_capability(0.8);
    let h = H_START - H_END;
    for kind in ProfileKind::ALL {
        let vehicle = cap.plan_vehicle(&nominal());
        let mut shape = shape_for(kind, &ProfileOptions::default(), &vehicle, h, 0.0).expect("shape");
        let (first, _) = replan(&mut shape, &nominal(), &cap, (0.0, h, 0.0), None);
        let mut plan = first.clone();
        let mut anchor = 0.0;
        // Replan every period from the state the current plan predicts, through most of it.
        let periods = (0.9 * first.duration() / DT) as usize;
        for _ in 0..periods {
            let next = anchor + DT;
            let k = plan.at(next - anchor);
            if k.z <= 1e-3 {
                break;
            }
            let (p, outcome) = replan(&mut shape, &nominal(), &cap, (next, k.z, k.vz), Some((&plan, DT)));
            assert_ne!(outcome, Outcome::Infeasible, "{kind} at {next}");
            plan = p;
            anchor = next;
        }
        // The plan flown after all those replannings is the first one, shifted.
        for i in 0..=50 {
            let s = (first.duration() - anchor) * i as f64 / 50.0;
            let (a, b) = (plan.at(s), first.at(anchor + s));
            assert!(
                (a.z - b.z).abs() < 1e-6,
                "{kind} z at {anchor} + {s}: {} vs {}",
                a.z,
                b.z
            );
            assert!(
                (a.vz - b.vz).abs() < 1e-5,
                "{kind} vz at {anchor} + {s}: {} vs {}",
                a.vz,
                b.vz
            );
        }
        assert!(
            (anchor + plan.duration() - first.duration()).abs() < 1e-6,
            "{kind}: lands at {} instead of {}",
            anchor + plan.duration(),
            first.duration()
        );
    }
}

#[test]
fn energy_optimal_from_a_moving_start_matches_the_conic_transcription() {
    let v = Vehicle {
        omega_max: nominal().omega_at_thrust(thrust_max()),
        ..nominal()
    };
    for (h, v0) in [(1.5, -1.0), (1.0, -2.0), (1.2, 0.5)] {
        let d = Descent::new(H_END + h, H_END, 0.0).expect("descent");
        let p = EnergyOptimal::from_state(&v, d, v0, None, None).expect("plan");
        assert_eq!(p.start_velocity(), v0);
        // It starts at the state and lands at rest.
        assert!((p.relative(0.0).z - h).abs() < 1e-12 && (p.relative(0.0).vz - v0).abs() < 1e-12);
        let end = p.relative(p.duration());
        assert!(end.z.abs() < 1e-8 && end.vz.abs() < 1e-8, "{end:?}");
        // Free time: the Hamiltonian is 0 and constant along the optimum.
        let scale = v.power_at_omega(v.hover_omega());
        for i in 0..=20 {
            let s = p.duration() * i as f64 / 20.0;
            assert!(p.hamiltonian(s).abs() < 1e-6 * scale, "H({s}) = {}", p.hamiltonian(s));
        }
        // The direct transcription (power cones, clarabel) at the same landing time is a
        // restriction: its energy is at or above the closed form's and converges to it with
        // the number of intervals (second order: the held thrust's error).
        let at = |n: usize, t: f64| convex::solve_fixed_from(&v, d, v0, t, 0.0, n).expect("clarabel").energy;
        let (coarse, fine) = (at(200, p.duration()), at(800, p.duration()));
        let (e_c, e_f) = ((coarse - p.energy()) / p.energy(), (fine - p.energy()) / p.energy());
        assert!(
            e_f > -1e-7 && e_f < 1e-6 && e_c > 2.0 * e_f,
            "h {h}, v0 {v0}: {e_c:e}, {e_f:e}"
        );
        // And the free landing time is the transcription's too: 3 % either side costs more.
        for t in [0.97 * p.duration(), 1.03 * p.duration()] {
            assert!(at(200, t) > coarse, "h {h}, v0 {v0}: t_f {t}");
        }
    }
}

#[test]
fn energy_optimal_at_rest_is_the_from_rest_solution() {
    let v = nominal();
    let d = Descent::new(2.0, 0.0, 0.0).expect("descent");
    let a = EnergyOptimal::from_state(&v, d, 0.0, None, None).expect("from state");
    let b = EnergyOptimal::new(&v, d, None, None).expect("new");
    assert_eq!(a.rotor_law(), b.rotor_law());
    assert_eq!(a.duration(), b.duration());
    // A cold start from a moving state and a warm one converge to the same plan.
    let moving = Descent::new(1.4, 0.0, 0.3).expect("descent");
    let k = b.relative(0.3);
    let cold = EnergyOptimal::from_state(&v, moving, k.vz, None, None).expect("cold");
    let warm = b.replan(&v, moving, k.vz, None, 0.3).expect("warm");
    let (c, w) = (cold.rotor_law(), warm.rotor_law());
    assert!(close(c.0, w.0, 1e-7) && close(c.1, w.1, 1e-7), "{c:?} vs {w:?}");
    assert!(close(cold.duration(), warm.duration(), 1e-9));
}

#[test]
fn energy_optimal_past_the_braking_curve_is_refused() {
    let v = nominal();
    let d = Descent::new(0.3, 0.0, 0.0).expect("descent");
    let e = EnergyOptimal::from_state(&v, d, -5.0, None, None).expect_err("cannot stop");
    assert!(e.to_string().contains("cannot slow"), "{e}");
    let e = EnergyOptimal::from_state(&v, d, f64::NAN, None, None).expect_err("NaN");
    assert!(e.to_string().contains("v0"), "{e}");
}

/// Synthetic hover: the true hover thrust `theta`, the applied thrust around it, accelerometer
/// noise from a fixed LCG (Box-Muller).
fn noise(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    let mut uniform = move || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    move || (-2.0 * uniform().ln()).sqrt() * (2.0 * std::f64::consts::PI * uniform()).cos()
}

#[test]
fn hover_estimate_converges_as_its_variance_says() {
    // True hover thrust 10 % above the prior (a payload), thrust commands jittering around it.
    let v = nominal();
    let cfg = HoverConfig::px4(v.hover_thrust(), v.thrust_max(), ACCEL_NOISE);
    let truth = 1.1 * v.hover_thrust();
    let mut errors = Vec::new();
    for seed in 1..=200 {
        let mut n = noise(seed);
        let mut est = HoverThrust::new(&cfg);
        for k in 0..200 {
            let thrust = truth * (1.0 + 0.02 * ((k as f64) * 0.3).sin());
            let a = v.g * (thrust / truth - 1.0) + ACCEL_NOISE * n();
            est.step(&cfg, v.g, DT, Some((a, thrust)));
        }
        errors.push((est.theta - truth, est.variance));
    }
    let mean = errors.iter().map(|e| e.0).sum::<f64>() / errors.len() as f64;
    let rms = (errors.iter().map(|e| e.0 * e.0).sum::<f64>() / errors.len() as f64).sqrt();
    let predicted = errors[0].1.sqrt();
    // The independent prediction: n samples of noise sigma_a through H = g/theta give
    // sigma_theta = sigma_a theta / (g sqrt n).
    let by_hand = ACCEL_NOISE * truth / (v.g * 200f64.sqrt());
    assert!(mean.abs() < 3.0 * by_hand / 200f64.sqrt() + 1e-4, "bias {mean}");
    assert!((rms / by_hand - 1.0).abs() < 0.25, "rms {rms} vs {by_hand}");
    assert!(
        (predicted / by_hand - 1.0).abs() < 0.1,
        "P says {predicted}, by hand {by_hand}"
    );
}

#[test]
fn hover_estimate_is_kept_in_its_range() {
    let v = nominal();
    let cfg = HoverConfig::px4(v.hover_thrust(), v.thrust_max(), ACCEL_NOISE);
    let mut est = HoverThrust::new(&cfg);
    let mut clamped = false;
    // Measurements of a vehicle twice as heavy: the estimate stops at prior + range.
    for _ in 0..400 {
        let thrust = v.hover_thrust();
        let a = v.g * (thrust / (2.0 * v.hover_thrust()) - 1.0);
        clamped |= est.step(&cfg, v.g, DT, Some((a, thrust))) == Some(landing::guidance::Fusion::Clamped);
    }
    assert!(clamped);
    assert_eq!(est.theta, cfg.prior + cfg.range);
}

/// The delivered thrust of rotors whose speed follows a first-order lag `tau`, capped at the
/// thrust `cap` (the plant's motor model).
fn motor(tau: f64, cap: f64) -> impl FnMut(f64) -> f64 {
    let v = nominal();
    let mut w = v.hover_omega();
    move |cmd: f64| {
        let target = v.omega_at_thrust(cmd.min(cap));
        w += if tau > 0.0 {
            (1.0 - (-DT / tau).exp()) * (target - w)
        } else {
            target - w
        };
        v.thrust_at_omega(w)
    }
}

#[test]
fn the_ceiling_is_learned_when_the_rotors_fall_short_and_not_for_slow_motors() {
    let v = nominal();
    let theta = v.hover_thrust();
    let cfg = CeilingConfig::new(thrust_max(), ACCEL_NOISE, v.thrust_at_omega(1.0));
    // A step of the command to the loop's limit: with a 30 ms lag (what tau_max allows for)
    // and no ceiling, the ceiling stays; with a battery that delivers 0.944 N it is learned.
    for (tau, cap, learned) in [
        (0.0, 10.0, false),
        (0.03, 10.0, false),
        (0.03, 0.944, true),
        (0.0, 0.944, true),
    ] {
        // From hover up to the limit, and from a stopped rotor (a minimum-time switch).
        for (start, seed) in [theta, 0.0].into_iter().flat_map(|s| (1..=20).map(move |k| (s, k))) {
            let mut n = noise(seed);
            let mut m = motor(tau, cap);
            let mut c = ThrustCeiling::new(&cfg, theta);
            let mut lowered = false;
            for k in 0..120 {
                let cmd = if k < 40 { start } else { thrust_max() };
                let delivered = m(cmd);
                let a = v.g * (delivered / theta - 1.0) + ACCEL_NOISE * n();
                lowered |= c.step(&cfg, DT, (cmd, a), theta, v.g, true);
            }
            assert_eq!(
                lowered, learned,
                "tau {tau}, cap {cap}, from {start}, seed {seed}: ceiling {}",
                c.ceiling
            );
            if learned {
                assert!(
                    (c.ceiling - cap).abs() < 0.02,
                    "tau {tau}, seed {seed}: {} vs {cap}",
                    c.ceiling
                );
            } else {
                assert!(c.ceiling > 0.99 * thrust_max(), "{}", c.ceiling);
            }
        }
    }
}

/// Flies `kind` with the guidance on `plant`, measured exactly but `delay` periods late, the
/// command = the guidance's feedforward + a PD on its reference (Kp, Kd), one period late.
fn fly(kind: ProfileKind, plant: Vehicle, reserve: f64) -> (Guidance, f64, f64, Vec<Notice>) {
    let mut cfg = config(kind);
    cfg.thrust_reserve = reserve;
    let mut g = Guidance::new(cfg).expect("guidance");
    let mut p = Plant::new(plant, H_START, 0.0).expect("plant");
    let (kp, kd) = (2.0, 0.5);
    let mut u = nominal().hover_thrust();
    let mut seen = p.output();
    let mut lowest = f64::INFINITY;
    let mut t = 0.0;
    let mut notices = Vec::new();
    for _ in 0..((T_START + 12.0) / DT) as usize {
        let out = g
            .step(
                t,
                DT,
                &GuidanceInputs {
                    z_est: seen.z,
                    vz_est: seen.vz,
                    az_meas: seen.az,
                    thrust_cmd: u,
                },
            )
            .expect("step");
        notices.extend(g.take_notices());
        seen = p.output();
        p.step(u, DT).expect("plant");
        let r = out.sample;
        u = (r.thrust_ff + kp * (r.z - seen.z) + kd * (r.vz - seen.vz)).clamp(0.0, thrust_max());
        lowest = lowest.min(p.state().z);
        t += DT;
    }
    (g, lowest, p.state().z, notices)
}

#[test]
fn guidance_lands_the_vehicles_the_open_loop_profiles_crash() {
    let weak = |dm: f64, dw: f64, tau: f64| Vehicle {
        mass: nominal().mass * (1.0 + dm),
        omega_max: nominal().omega_max * (1.0 - dw),
        tau_motor: tau,
        ..nominal()
    };
    let corners = [
        weak(0.0, 0.0, 0.0),
        weak(0.1, 0.0, 0.0),
        weak(0.0, 0.15, 0.0),
        weak(0.0, 0.0, 0.03),
        weak(0.1, 0.15, 0.03),
        weak(-0.1, 0.0, 0.03),
    ];
    for kind in ProfileKind::ALL {
        for plant in corners {
            let (g, lowest, end, notices) = fly(kind, plant, 0.7);
            let out = g.output();
            assert_eq!(out.phase, Phase::Landed, "{kind} {plant:?}");
            assert!(lowest > H_END - 0.02, "{kind} {plant:?}: down to {lowest}");
            assert!((end - H_END).abs() < 0.02, "{kind} {plant:?}: ends at {end}");
            assert_eq!(out.infeasible_periods, 0, "{kind} {plant:?}: {notices:?}");
            // It learned the weight within 1 %.
            let truth = plant.hover_thrust();
            assert!(
                (out.hover_thrust / truth - 1.0).abs() < 0.01,
                "{kind}: {} vs {truth}",
                out.hover_thrust
            );
        }
    }
}

#[test]
fn an_impossible_landing_is_reported_once_and_flown_at_full_braking() {
    // A vehicle so weak that the guidance cannot know in time: a reserve of 1 on a battery at
    // 75 % of the rotor speed, 10 % heavy: the minimum-time switch comes far too late.
    let plant = Vehicle {
        mass: nominal().mass * 1.1,
        omega_max: nominal().omega_max * 0.75,
        ..nominal()
    };
    let (g, lowest, _, notices) = fly(ProfileKind::MinimumTime, plant, 1.0);
    let out = g.output();
    assert!(out.infeasible_periods > 0, "{out:?}");
    assert!(lowest < H_END - 0.02, "it cannot land: {lowest}");
    let reported: Vec<_> = notices
        .iter()
        .filter(|n| matches!(n, Notice::Infeasible { .. }))
        .collect();
    assert_eq!(reported.len(), 1, "{notices:?}");
    assert!(out.sample.z.is_finite() && out.sample.thrust_ff.is_finite());
}

#[test]
fn bad_configurations_are_refused_naming_the_parameter() {
    let base = config(ProfileKind::EnergyOptimal);
    for (reserve, ok) in [
        (0.0, false),
        (-0.5, false),
        (1.0, true),
        (1.5, false),
        (f64::NAN, false),
    ] {
        let mut c = base.clone();
        c.thrust_reserve = reserve;
        match Guidance::new(c) {
            Ok(_) => assert!(ok, "reserve {reserve} accepted"),
            Err(e) => {
                assert!(!ok, "reserve {reserve}: {e}");
                assert!(e.to_string().contains("thrust_reserve"), "{e}");
            }
        }
    }
    let mut c = base.clone();
    c.delay = 5000;
    assert!(Guidance::new(c).expect_err("delay").to_string().contains("delay"));
    let mut c = base.clone();
    c.lead = -1.0;
    assert!(Guidance::new(c).expect_err("lead").to_string().contains("lead"));
    let mut c = base.clone();
    c.ceiling.thrust_max = 0.5 * nominal().hover_thrust();
    assert!(Guidance::new(c)
        .expect_err("thrust_max")
        .to_string()
        .contains("thrust_max"));
    assert!(Descent::new(0.4, 0.5, 0.0)
        .expect_err("h_end above h_start")
        .to_string()
        .contains("h_start"));
    let mut g = Guidance::new(base).expect("guidance");
    let bad = GuidanceInputs {
        z_est: f64::NAN,
        vz_est: 0.0,
        az_meas: 0.0,
        thrust_cmd: 0.6,
    };
    assert!(g.step(0.0, DT, &bad).expect_err("NaN").to_string().contains("z_est"));
    let good = GuidanceInputs { z_est: 2.0, ..bad };
    assert!(g.step(0.0, -DT, &good).is_err());
    assert!(g.step(0.0, DT, &good).is_ok());
}

#[test]
fn plans_never_produce_nan_from_any_state() {
    let cap = nominal_capability(0.75);
    for kind in ProfileKind::ALL {
        let vehicle = cap.plan_vehicle(&nominal());
        let base = shape_for(kind, &ProfileOptions::default(), &vehicle, 1.5, 0.0).expect("shape");
        for z in [1e-4, 0.01, 0.2, 1.0, 3.0, 50.0] {
            for v in [-30.0, -5.0, -1.0, -0.01, 0.0, 0.3, 4.0] {
                let mut shape = base;
                let (plan, outcome) = replan(&mut shape, &nominal(), &cap, (0.2, z, v), None);
                let d = plan.duration();
                assert!(d.is_finite() && d >= 0.0, "{kind} ({z}, {v}): {d} {outcome:?}");
                for i in 0..=10 {
                    let k = plan.at(d * i as f64 / 10.0);
                    assert!(
                        k.z.is_finite() && k.vz.is_finite() && k.az.is_finite(),
                        "{kind} ({z}, {v}) {k:?}"
                    );
                }
                if let (Plan::Braking(b), Outcome::Planned) = (&plan, outcome) {
                    assert!(
                        b.deceleration() <= cap.a_plan() * (1.0 + 1e-9),
                        "{kind}: hard braking reported as planned"
                    );
                }
            }
        }
    }
}

#[test]
fn a_restored_guidance_continues_bit_for_bit() {
    // Save mid-landing (every profile, a heavy and weak plant so that the estimators and the
    // braking law are all in play), restore, and fly both on: the same outputs, to the bit.
    let plant = Vehicle {
        mass: nominal().mass * 1.08,
        omega_max: nominal().omega_max * 0.9,
        ..nominal()
    };
    for kind in ProfileKind::ALL {
        let mut g = Guidance::new(config(kind)).expect("guidance");
        let mut p = Plant::new(plant, H_START, 0.0).expect("plant");
        let mut u = nominal().hover_thrust();
        let mut t = 0.0;
        let fly = |g: &mut Guidance, p: &mut Plant, u: &mut f64, t: &mut f64| {
            let seen = p.output();
            let out = g
                .step(
                    *t,
                    DT,
                    &GuidanceInputs {
                        z_est: seen.z,
                        vz_est: seen.vz,
                        az_meas: seen.az,
                        thrust_cmd: *u,
                    },
                )
                .expect("step");
            p.step(*u, DT).expect("plant");
            let r = out.sample;
            *u = (r.thrust_ff + 2.0 * (r.z - p.state().z) + 0.5 * (r.vz - p.state().vz)).clamp(0.0, thrust_max());
            *t += DT;
            out
        };
        for _ in 0..((T_START + 0.5) / DT) as usize {
            fly(&mut g, &mut p, &mut u, &mut t);
        }
        let numbers = g.to_numbers();
        let mut restored = Guidance::from_numbers(config(kind), &numbers).expect("restore");
        assert_eq!(restored.to_numbers().len(), numbers.len());
        let (mut p2, mut u2, mut t2) = (p.clone(), u, t);
        for _ in 0..400 {
            let a = fly(&mut g, &mut p, &mut u, &mut t);
            let b = fly(&mut restored, &mut p2, &mut u2, &mut t2);
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{kind}");
        }
        // Garbage is refused, never a panic.
        for cut in [0, 1, numbers.len() / 2, numbers.len() - 1] {
            assert!(Guidance::from_numbers(config(kind), &numbers[..cut]).is_err());
        }
        let mut bent = numbers.clone();
        bent[1] = f64::NAN;
        assert!(Guidance::from_numbers(config(kind), &bent).is_err());
        let mut longer = numbers.clone();
        longer.push(0.0);
        assert!(Guidance::from_numbers(config(kind), &longer).is_err());
    }
}
