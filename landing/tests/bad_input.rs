//! Property tests: no input, however wild, makes a public constructor or a step panic; and
//! whatever is accepted gives finite samples.

use landing::{build, Descent, Plant, ProfileKind, ProfileOptions, Vehicle};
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
                    prop_assert!(out.z >= 0.0 || out.z.is_nan(), "z {}", out.z);
                }
            }
        }
    }
}
