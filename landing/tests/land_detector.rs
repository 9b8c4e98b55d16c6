//! The land detector in a closed loop of the plant, the sensing chain (sonar floor, barometer,
//! accelerometer with the touchdown's impact, noise) and the PID: it cuts the motors on the
//! ground within half a second of touchdown, and the tests try to make it cut in the air
//! (noise, a hover just above the floor, a slow final descent, a controller that asks for too
//! little thrust in the air). The plant's own touchdown record is the independent witness.

use landing::control::{Controller, ControllerOptions, Feedforward, Gains, Law, Pid, Reference};
use landing::land_detector::{LandDetector, LandDetectorConfig, Stage};
use landing::profiles::FinalDescent;
use landing::{Plant, Sample, Sensing, SensorConfig, Vehicle};

const DT: f64 = 0.005;

/// What a flight ended with.
#[derive(Debug, Clone, Copy)]
struct Flight {
    /// The motor cut: time \[s\], the plant's altitude \[m\], resting on the ground.
    cut: Option<(f64, f64, bool)>,
    /// The first touchdown: time \[s\], speed [m/s].
    touchdown: Option<(f64, f64)>,
    /// Periods the detector spent past `Flying` (ramping down or at zero command) with the
    /// plant above 2 cm: ground contacts it took in the air and then abandoned.
    air_contacts: usize,
}

/// Table 2's minimum-energy gains, derivative on the error, the reference's feedforward.
fn controller(v: &Vehicle, detector: LandDetectorConfig) -> Controller {
    let options = ControllerOptions {
        feedforward: Feedforward::Reference,
        ..ControllerOptions::default()
    };
    let hover = v.hover_thrust();
    Controller {
        law: Law::Pid(Pid::new(Gains::pd(6.467, 0.376), options, DT, hover, 0.92 * v.thrust_max()).unwrap()),
        detector: LandDetector::new(detector, hover, DT, 0.0).unwrap(),
    }
}

/// Flies `seconds` from rest at `z0` a plant of `mass` \[kg\] (the controller assumes the
/// Rolling Spider's): the reference is `reference(t, z_est)`, the controller sees the
/// estimate shifted by `bias` \[m\].
fn fly(z0: f64, seconds: f64, seed: u64, mass: f64, bias: f64, reference: impl FnMut(f64, f64) -> Reference) -> Flight {
    let plant = Vehicle {
        mass,
        ..Vehicle::rolling_spider()
    };
    fly_with(z0, seconds, seed, plant, |_| bias, reference)
}

/// [`fly`] with any plant vehicle and an estimate bias that changes in time, `bias(t)` \[m\].
fn fly_with(
    z0: f64,
    seconds: f64,
    seed: u64,
    plant_vehicle: Vehicle,
    bias: impl Fn(f64) -> f64,
    mut reference: impl FnMut(f64, f64) -> Reference,
) -> Flight {
    let nominal = Vehicle::rolling_spider();
    let mut plant = Plant::new(plant_vehicle, z0, 0.0).unwrap();
    let mut sensing = Sensing::new(
        SensorConfig {
            seed,
            ..SensorConfig::rolling_spider()
        },
        z0,
        0.0,
        0.0,
    )
    .unwrap();
    let mut c = controller(&nominal, LandDetectorConfig::default());
    let (mut u, mut t) = (nominal.hover_thrust(), 0.0);
    let mut flight = Flight {
        cut: None,
        touchdown: None,
        air_contacts: 0,
    };
    let mut est = sensing.output();
    while t < seconds {
        // A Jacobi exchange, as the co-simulation's: every part steps on the outputs at t.
        let before = plant.output();
        let r = reference(t, est.z_est);
        plant.step(u, DT).unwrap();
        let next = sensing.step(before.z, before.az).unwrap();
        u = c.update(t + DT, &r, est.z_est + bias(t), est.vz_est, est.az_imu);
        est = next;
        t += DT;
        let s = plant.state();
        if flight.touchdown.is_none() {
            flight.touchdown = s.touchdown_time.map(|td| (td, s.touchdown_speed));
        }
        if c.detector.stage() != Stage::Flying && s.z > 0.02 {
            flight.air_contacts += 1;
        }
        if flight.cut.is_none() && c.detector.landed() {
            flight.cut = Some((t, s.z, s.on_ground));
        }
    }
    flight
}

/// The reference of a final descent at `land_speed` from `from` \[m\], with the nominal
/// vehicle's hover thrust as its feedforward.
fn final_descent(land_speed: f64, from: f64) -> impl FnMut(f64, f64) -> Reference {
    final_descent_with(land_speed, from, Vehicle::rolling_spider().hover_thrust())
}

/// [`final_descent`] with the feedforward `hover` \[N\] (the hover thrust the guidance learned).
fn final_descent_with(land_speed: f64, from: f64, hover: f64) -> impl FnMut(f64, f64) -> Reference {
    let mut f = FinalDescent::new(land_speed, from).unwrap();
    move |t, z_est| {
        let held = Sample {
            z: from,
            vz: 0.0,
            az: 0.0,
            thrust_ff: hover,
            landed: true,
        };
        f.apply(t, held, Some(z_est), hover).into()
    }
}

#[test]
fn lands_and_cuts_on_the_ground_within_half_a_second_over_many_seeds() {
    // From a hover at the flare (0.1 m, below the sonar's floor) at the land speed, 100 seeds
    // and the scenario set's payload range.
    let mut worst = (0.0f64, 0.0f64);
    for seed in 0..100 {
        for mass in [0.0612, 0.068, 0.0748] {
            let f = fly(0.1, 3.0, seed, mass, 0.0, final_descent(0.15, 0.1));
            let (td, speed) = f.touchdown.expect("touches down");
            let (cut, z, on_ground) = f.cut.unwrap_or_else(|| panic!("seed {seed}, m {mass}: no cut: {f:?}"));
            assert!(on_ground && z == 0.0, "seed {seed}, m {mass}: cut in the air: {f:?}");
            worst = (worst.0.max(cut - td), worst.1.max(speed));
        }
    }
    assert!(worst.0 < 0.5, "cut {:.3} s after touchdown", worst.0);
    assert!(worst.1 < 0.3, "touchdown at {:.3} m/s", worst.1);
}

#[test]
fn a_hover_just_above_the_floor_is_not_a_landing() {
    // The reference descends (armed) but the controller believes the vehicle 2-5 cm lower
    // than it is: it holds the vehicle just above the ground, at about its weight.
    for seed in 0..50 {
        for bias in [-0.02, -0.05] {
            let f = fly(0.1, 3.0, seed, 0.068, bias, |t, _| Reference {
                z: (0.1 - 0.15 * t).max(-bias - 0.02),
                vz: -0.01,
                thrust_ff: Vehicle::rolling_spider().hover_thrust(),
            });
            if let Some((_, z, on_ground)) = f.cut {
                assert!(on_ground, "seed {seed}, bias {bias}: cut at {z} m: {f:?}");
            }
        }
    }
}

#[test]
fn a_slow_final_descent_is_cut_only_on_the_ground() {
    // 2 cm/s from 5 cm: slower than the detector's still threshold, so only the thrust and
    // the accelerometer tell the air from the ground. So slow a descent pushes so little into
    // the ground that some runs are not cut within 8 s: they must say so, not cut early.
    let mut cuts = 0;
    for seed in 0..50 {
        let f = fly(0.05, 8.0, seed, 0.0748, 0.0, final_descent(0.02, 0.05));
        if let Some((_, z, on_ground)) = f.cut {
            assert!(on_ground && z == 0.0, "seed {seed}: cut at {z} m: {f:?}");
            cuts += 1;
        }
    }
    assert!(cuts >= 25, "only {cuts} of 50 slow descents were cut");
}

#[test]
fn a_controller_asking_too_little_in_the_air_does_not_cut() {
    // The estimate 5 cm too high and a vehicle 10 % light (asking for the nominal weight is
    // too much, asking less is the risk): the command dips below the low-thrust threshold
    // in the air; the accelerometer's fall must end every ground contact before the cut.
    let mut provoked = 0;
    for seed in 0..50 {
        for (mass, bias) in [(0.0612, 0.05), (0.0748, 0.05), (0.068, 0.1)] {
            let f = fly(0.15, 3.0, seed, mass, bias, final_descent(0.15, 0.15));
            if let Some((_, z, on_ground)) = f.cut {
                assert!(on_ground, "seed {seed}, m {mass}, bias {bias}: cut at {z} m");
            }
            provoked += f.air_contacts;
        }
    }
    eprintln!("periods past Flying in the air: {provoked}");
}

#[test]
fn a_glitch_that_drops_the_command_in_the_air_does_not_cut() {
    // Hovering 5 cm up on a descending (armed) reference, the estimate jumps 3-8 cm high: the
    // controller asks for half its weight or less at once, as on the ground. With slow motors
    // (30 ms) the thrust and so the accelerometer follow late: the detector may take a ground
    // contact and start its ramp, and must abandon it when the fall shows, never cutting.
    let (mut provoked, mut cut_on_ground) = (0, 0);
    for seed in 0..40 {
        for tau in [0.0, 0.03] {
            for jump in [0.03, 0.08] {
                let plant = Vehicle {
                    tau_motor: tau,
                    ..Vehicle::rolling_spider()
                };
                let f = fly_with(
                    0.05,
                    2.0,
                    seed,
                    plant,
                    |t| if t >= 1.0 { jump } else { 0.0 },
                    |_, _| Reference {
                        z: 0.05,
                        vz: -1e-3,
                        thrust_ff: Vehicle::rolling_spider().hover_thrust(),
                    },
                );
                if let Some((_, z, on_ground)) = f.cut {
                    assert!(on_ground, "seed {seed}, tau {tau}, jump {jump}: cut at {z} m: {f:?}");
                    cut_on_ground += 1;
                }
                provoked += usize::from(f.air_contacts > 0);
            }
        }
    }
    // The accelerometer's filter sees the fall before the ground-contact hold is over, every
    // time (without it, half of these flights take a contact in the air; without it and the
    // velocity test, some are cut there).
    assert_eq!(provoked, 0, "flights that took a ground contact in the air");
    assert!(cut_on_ground > 0, "no glitch brought a vehicle down to be cut");
}

#[test]
fn a_vehicle_light_enough_to_descend_on_a_low_command_is_not_cut_in_the_air() {
    // 25 % lighter than the controller believes (below the scenario set's range): it descends
    // steadily on 0.75 of the nominal hover thrust, below low_thrust x m g, with nothing
    // accelerating. With the hover thrust the guidance learns as the reference's feedforward
    // the command is not low; with the nominal one only its speed tells the air from the
    // ground, and the ground contacts it takes in the air must end before a cut.
    let plant = Vehicle {
        mass: 0.051,
        ..Vehicle::rolling_spider()
    };
    let mut taken = 0;
    for seed in 0..40 {
        let learned = fly_with(
            0.3,
            4.0,
            seed,
            plant,
            |_| 0.0,
            final_descent_with(0.15, 0.3, plant.hover_thrust()),
        );
        assert_eq!(learned.air_contacts, 0, "seed {seed}: {learned:?}");
        let nominal = fly_with(0.3, 4.0, seed, plant, |_| 0.0, final_descent(0.15, 0.3));
        taken += nominal.air_contacts;
        for f in [learned, nominal] {
            let (_, z, on_ground) = f.cut.unwrap_or_else(|| panic!("seed {seed}: no cut: {f:?}"));
            assert!(on_ground, "seed {seed}: cut at {z} m: {f:?}");
        }
    }
    // Measured: 31 periods over the 40 flights (the velocity test ends them; without it, 2061).
    assert!(
        taken <= 100,
        "light vehicle, nominal hover thrust: {taken} periods past Flying in the air"
    );
}
