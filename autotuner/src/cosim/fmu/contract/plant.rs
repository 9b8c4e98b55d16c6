//! The plant contract (the doc comment on [`PLANT_THRUST_CMD`]): what any plant FMU must have to
//! be tuned, what is optional and what the tuner does without it.

use super::vehicle::VehicleVars;
use super::{find, missing, spec, Spec, Units, Var, BOOL, REAL};
use crate::cosim::fmu::description::Description;
use crate::error::Result;

/// The plant contract: what an FMU must have to be tuned as the plant (ours, QuadrotorPlant,
/// has all of it; docs/guide.md, "Bring your own plant", has the same table). FMI 2.0 or 3.0, any
/// model name. Types: Real = FMI 2.0 Real / FMI 3.0 Float64; Integer = Integer / Int32 (or an
/// enumeration). A unit is checked when the variable (or its declared type) declares one; an
/// undeclared unit is taken to be the contract's, with a note (pythonfmu 0.7 declares none).
/// Variables beyond the contract are left alone.
///
/// | name | causality | type | unit | | without it |
/// |---|---|---|---|---|---|
/// | `thrust_cmd` | input | Real | N | required | - |
/// | `z` | output | Real | m | required | - |
/// | `vz` | output | Real | m/s | required | - |
/// | `az` | output | Real | m/s2 | required | - |
/// | `z0` | parameter | Real | m | required | - |
/// | `thrust` | output | Real | N | optional | the trace's actual thrust is NaN |
/// | `omega` | output | Real | rad/s | optional | NaN (not used by the tuner) |
/// | `power` | output | Real | W | optional | NaN (not used by the tuner) |
/// | `energy` | output | Real | J | optional | rotor energy reported as NaN |
/// | `touchdown_speed` | output | Real | m/s | optional, with `on_ground` | touchdown speed not reported |
/// | `on_ground` | output | Boolean | | optional, with `touchdown_speed` | touchdown speed not reported |
/// | `vz0` | parameter | Real | m/s | optional | the plant must start at rest |
/// | vehicle: `m` kg, `g` m/s2, `Ct`, `Cq`, `rho` kg/m3, `r` m, `omega_max` rad/s, `omega_min` rad/s, `n_rotors` (Integer), `eta`, `tau_motor` s | parameter | Real | | optional, each | taken to be the Rolling Spider's; a run that needs another value is refused |
///
/// Each run sets the vehicle parameters the plant has to the scenario's plant vehicle, `z0` to
/// the start altitude, `vz0` (if present) to 0 and `thrust_cmd` to the hover thrust, then
/// initialises. Each period it sets `thrust_cmd`, steps and reads `z`, `vz`, `az`; the other
/// outputs are read only for a trace, in a period ending near the ground (`z <= 1 mm`, where
/// a touchdown leaves the plant) and at the end of a run
/// ([`crate::sim::Backend::plant_output`]). The robust scenario sets change `m`, `omega_max`
/// and `tau_motor`, and `--tau-motor` changes `tau_motor`: with a plant that lacks one of those
/// they are refused before any run ([`FmuSet::check_scenario`](crate::fmu::FmuSet::check_scenario)).
const PLANT_THRUST_CMD: Spec = spec("thrust_cmd", "input", REAL, Some("N"));
/// The start altitude (see [`PLANT_THRUST_CMD`] for the contract).
const PLANT_Z0: Spec = spec("z0", "parameter", REAL, Some("m"));
/// The start velocity (optional).
const PLANT_VZ0: Spec = spec("vz0", "parameter", REAL, Some("m/s"));
/// The real outputs in the order of `PlantOutput`'s fields: the first [`REQUIRED_OUTPUTS`] are
/// required, the others optional ([`WITHOUT_OUTPUT`]).
const PLANT_OUTPUTS: [Spec; 8] = [
    spec("z", "output", REAL, Some("m")),
    spec("vz", "output", REAL, Some("m/s")),
    spec("az", "output", REAL, Some("m/s2")),
    spec("thrust", "output", REAL, Some("N")),
    spec("omega", "output", REAL, Some("rad/s")),
    spec("power", "output", REAL, Some("W")),
    spec("energy", "output", REAL, Some("J")),
    spec("touchdown_speed", "output", REAL, Some("m/s")),
];
/// `z`, `vz`, `az`.
pub(in crate::cosim::fmu) const REQUIRED_OUTPUTS: usize = 3;
/// What the tuner does without each optional output of [`PLANT_OUTPUTS`].
const WITHOUT_OUTPUT: [&str; 5] = [
    "the trace's actual thrust is NaN",
    "omega is NaN (the tuner does not use it)",
    "power is NaN (the tuner does not use it)",
    "the rotor energy is reported as NaN",
    "the touchdown speed is not reported",
];
/// Index of `touchdown_speed` in [`PLANT_OUTPUTS`] (read only together with `on_ground`).
const TOUCHDOWN: usize = 7;
/// Resting on the ground (optional, read only together with `touchdown_speed`).
const PLANT_ON_GROUND: Spec = spec("on_ground", "output", BOOL, None);

/// The contract's variables as one plant has them.
#[derive(Debug, Clone, Copy)]
pub(in crate::cosim::fmu) struct PlantVars {
    pub(in crate::cosim::fmu) thrust_cmd: Var,
    /// Value references of the real outputs the plant has, in the order of [`PLANT_OUTPUTS`]
    /// (`z`, `vz`, `az` first): one get call per step; the first `n_reals` are used.
    pub(in crate::cosim::fmu) reals: [u32; 8],
    /// The [`PLANT_OUTPUTS`] index of each entry of `reals`.
    pub(in crate::cosim::fmu) slots: [usize; 8],
    pub(in crate::cosim::fmu) n_reals: usize,
    /// With `touchdown_speed` in `reals`; None if either is missing.
    pub(in crate::cosim::fmu) on_ground: Option<Var>,
    pub(in crate::cosim::fmu) vehicle: VehicleVars,
}

impl PlantVars {
    /// The contract's variables in a plant's description: the required ones must be there,
    /// every one present must have the contract's causality, type and (when declared) unit.
    /// Also returns notes for the user on what the plant lacks and what follows.
    pub(in crate::cosim::fmu) fn map(desc: &Description, fmu: &str) -> Result<(Self, Vec<String>)> {
        let mut unitless = Vec::new();
        let mut get = |s: &Spec| find(desc, fmu, s, Units::IfDeclared, &mut unitless);
        let thrust_cmd = get(&PLANT_THRUST_CMD)?.ok_or_else(|| missing(fmu, PLANT_THRUST_CMD.name))?;
        let mut outputs = [None; 8];
        for (out, s) in outputs.iter_mut().zip(&PLANT_OUTPUTS) {
            *out = get(s)?;
        }
        if let Some(s) = PLANT_OUTPUTS[..REQUIRED_OUTPUTS]
            .iter()
            .zip(&outputs)
            .find_map(|(s, o)| o.is_none().then_some(s))
        {
            return Err(missing(fmu, s.name));
        }
        get(&PLANT_Z0)?.ok_or_else(|| missing(fmu, PLANT_Z0.name))?;
        let vz0 = get(&PLANT_VZ0)?;
        let mut on_ground = get(&PLANT_ON_GROUND)?;
        let vehicle = VehicleVars::map(&mut get)?;
        let mut notes = Vec::new();
        if on_ground.is_some() != outputs[TOUCHDOWN].is_some() {
            notes.push(
                "'on_ground' and 'touchdown_speed' are read only together: the touchdown speed is not \
                 reported"
                    .to_string(),
            );
            on_ground = None;
            outputs[TOUCHDOWN] = None;
        }
        let mut pv = PlantVars {
            thrust_cmd,
            reals: [0; 8],
            slots: [0; 8],
            n_reals: 0,
            on_ground,
            vehicle,
        };
        for (i, out) in outputs.iter().enumerate() {
            if let Some(v) = out {
                pv.reals[pv.n_reals] = v.vr;
                pv.slots[pv.n_reals] = i;
                pv.n_reals += 1;
            }
        }
        if !unitless.is_empty() {
            notes.push(format!(
                "no unit declared on {}: taken to be the plant contract's (docs/guide.md, \"Bring your own plant\")",
                unitless.join(", ")
            ));
        }
        for ((s, out), without) in PLANT_OUTPUTS[REQUIRED_OUTPUTS..]
            .iter()
            .zip(&outputs[REQUIRED_OUTPUTS..])
            .zip(WITHOUT_OUTPUT)
        {
            if out.is_none() {
                notes.push(format!("no output '{}': {without}", s.name));
            }
        }
        if vz0.is_none() {
            notes.push("no parameter 'vz0': the plant must start at rest".into());
        }
        let absent = pv.vehicle.absent();
        if !absent.is_empty() {
            notes.push(format!(
                "no parameter {}: taken to be the Rolling Spider's; a run that needs another value is refused",
                absent.join(", ")
            ));
        }
        Ok((pv, notes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cosim::fmu::description::parse_description;

    /// A plant description with `vars` (name, causality, XML type element).
    fn plant_xml(vars: &[(&str, &str, &str)]) -> String {
        let body: String = vars
            .iter()
            .enumerate()
            .map(|(i, (name, causality, ty))| {
                format!(
                    r#"<ScalarVariable name="{name}" valueReference="{i}" causality="{causality}">{ty}</ScalarVariable>"#
                )
            })
            .collect();
        format!(
            r#"<fmiModelDescription fmiVersion="2.0" modelName="Own" guid="g"><ModelVariables>{body}</ModelVariables></fmiModelDescription>"#
        )
    }

    /// The contract's required variables; `z` without a unit (as pythonfmu writes them).
    const MINIMAL: [(&str, &str, &str); 5] = [
        ("thrust_cmd", "input", r#"<Real unit="N"/>"#),
        ("z", "output", "<Real/>"),
        ("vz", "output", r#"<Real unit="m/s"/>"#),
        ("az", "output", r#"<Real unit="m/s2"/>"#),
        ("z0", "parameter", r#"<Real unit="m"/>"#),
    ];

    #[test]
    fn plant_contract_needs_only_the_required_variables() {
        let mut vars = MINIMAL.to_vec();
        vars.push(("energy", "output", r#"<Real unit="J"/>"#));
        vars.push(("m", "parameter", r#"<Real unit="kg"/>"#));
        vars.push(("on_ground", "output", "<Boolean/>"));
        let d = parse_description(&plant_xml(&vars)).expect("parses");
        let (pv, notes) = PlantVars::map(&d, "Own").expect("meets the contract");
        // z, vz, az and energy in one call, energy into PlantOutput's energy slot.
        assert_eq!(&pv.reals[..pv.n_reals], &[1, 2, 3, 5]);
        assert_eq!(&pv.slots[..pv.n_reals], &[0, 1, 2, 6]);
        assert_eq!(pv.on_ground, None, "on_ground alone is not read");
        assert_eq!(pv.vehicle.absent().len(), 10);
        let all = notes.join("\n");
        for words in [
            "no unit declared on z:",
            "no output 'thrust'",
            "only together",
            "no parameter 'vz0'",
            "no parameter g, Ct",
        ] {
            assert!(all.contains(words), "{words:?} not in:\n{all}");
        }
        assert!(!all.contains("'energy'"), "{all}");
    }

    #[test]
    fn plant_contract_refusals_name_the_variable() {
        for (i, (name, _, _)) in MINIMAL.iter().enumerate() {
            let mut vars = MINIMAL.to_vec();
            vars.remove(i);
            let d = parse_description(&plant_xml(&vars)).expect("parses");
            let e = PlantVars::map(&d, "Own").unwrap_err().to_string();
            assert!(e.contains(&format!("'{name}'")) && e.contains("missing"), "{e}");
        }
        // Optional variables are checked when present: unit, causality, type.
        for (var, words) in [
            (("energy", "output", r#"<Real unit="kWh"/>"#), "unit is 'kWh'"),
            (("vz0", "input", r#"<Real unit="m/s"/>"#), "causality"),
            (("n_rotors", "parameter", "<Real/>"), "type"),
        ] {
            let mut vars = MINIMAL.to_vec();
            vars.push(var);
            let d = parse_description(&plant_xml(&vars)).expect("parses");
            let e = PlantVars::map(&d, "Own").unwrap_err().to_string();
            assert!(e.contains(&format!("'{}'", var.0)) && e.contains(words), "{e}");
        }
    }

    #[test]
    fn a_run_needing_a_parameter_the_plant_lacks_is_refused() {
        let mut vars = MINIMAL.to_vec();
        vars.push(("m", "parameter", r#"<Real unit="kg"/>"#));
        let d = parse_description(&plant_xml(&vars)).expect("parses");
        let (pv, _) = PlantVars::map(&d, "Own").expect("meets the contract");
        let nominal = landing::Vehicle::rolling_spider();
        pv.vehicle
            .check("Own", &nominal)
            .expect("the nominal vehicle needs nothing");
        let heavier = landing::Vehicle { mass: 0.075, ..nominal };
        pv.vehicle.check("Own", &heavier).expect("m is a parameter");
        let lagging = landing::Vehicle {
            tau_motor: 0.02,
            ..nominal
        };
        let e = pv.vehicle.check("Own", &lagging).unwrap_err().to_string();
        assert!(
            e.contains("'tau_motor'") && e.contains("tau_motor = 0.02 s") && e.contains("Rolling Spider's 0 s"),
            "{e}"
        );
    }
}
