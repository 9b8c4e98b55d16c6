//! SSP 1.0 export: the closed loop of a scenario with given gains as a System Structure
//! Package that any SSP host can run.
//!
//! The archive holds `SystemStructure.ssd` and the four FMI 2.0 FMUs under `resources/`. The
//! SSD declares the components (`reference`, `controller`, `plant`, `sensing`; no sensing in
//! the ideal loop), their connectors with units, every connection of [`crate::sim`]'s loop, the
//! start values of [`crate::starts`] as one inline parameter set per component (the tuned gains
//! and the scenario: vehicle, profile, sensor noise and seed, thrust limit), and the default
//! experiment (start 0, stop at the tuner's horizon; the 5 ms step as an OSP
//! `FixedStepAlgorithm` annotation, which libcosim reads; SSP 1.0 itself has no step size).
//!
//! A host that applies the parameter sets and exchanges values Jacobi-style at the step runs
//! the tuner's loop: libcosim does exactly that (its initialisation exchange included).
//! fmpy 0.3's `simulate_ssp` does not apply the SSD's parameter bindings itself (pass them as
//! its `parameter_set`) and starts every connector at 0, so over its first step every input is
//! 0; `autotuner simulate --initial-inputs zero` reproduces that run.

use crate::bundle::escape;
use crate::error::{Error, Result};
use crate::fmu::{FmuPaths, FmuSet, Part};
use crate::scenario::{GuidanceMode, Scenario, SensingMode};
use crate::starts::{starts, Assignment, Start};
use landing::control::Gains;
use std::fmt::Write as _;
use std::io::Write as _;
use zip::write::SimpleFileOptions;

/// The default experiment's step \[s\] and stop time \[s\] of `s` for a profile of `duration` \[s\].
pub fn experiment(s: &Scenario, duration: f64) -> (f64, f64) {
    let steps = crate::sim::step_count(s, duration);
    (s.dt, steps as f64 * s.dt)
}

/// A component of the system: its name in the SSD, its archive, its connectors (name, kind,
/// unit).
struct Component {
    name: &'static str,
    file: &'static str,
    connectors: &'static [(&'static str, &'static str, &'static str)],
}

const REFERENCE: Component = Component {
    name: "reference",
    file: crate::fmu::REFERENCE_FILE,
    connectors: &[
        ("z_ref", "output", "m"),
        ("vz_ref", "output", "m/s"),
        ("az_ref", "output", "m/s2"),
        ("thrust_ff", "output", "N"),
    ],
};

/// The reference with the replanning guidance's inputs.
const GUIDED_REFERENCE: Component = Component {
    name: "reference",
    file: crate::fmu::REFERENCE_FILE,
    connectors: &[
        ("z_ref", "output", "m"),
        ("vz_ref", "output", "m/s"),
        ("az_ref", "output", "m/s2"),
        ("thrust_ff", "output", "N"),
        ("z_est", "input", "m"),
        ("vz_est", "input", "m/s"),
        ("az_meas", "input", "m/s2"),
        ("thrust_cmd", "input", "N"),
    ],
};

const CONTROLLER: Component = Component {
    name: "controller",
    file: crate::fmu::CONTROLLER_FILE,
    connectors: &[
        ("z_ref", "input", "m"),
        ("vz_ref", "input", "m/s"),
        ("thrust_ff", "input", "N"),
        ("z", "input", "m"),
        ("vz", "input", "m/s"),
        ("az_meas", "input", "m/s2"),
        ("thrust_cmd", "output", "N"),
        ("landed_time", "output", "s"),
    ],
};

const PLANT: Component = Component {
    name: "plant",
    file: crate::fmu::PLANT_FILE,
    connectors: &[
        ("thrust_cmd", "input", "N"),
        ("z", "output", "m"),
        ("vz", "output", "m/s"),
        ("az", "output", "m/s2"),
        ("thrust", "output", "N"),
        ("energy", "output", "J"),
        ("touchdown_speed", "output", "m/s"),
    ],
};

const SENSING: Component = Component {
    name: "sensing",
    file: crate::fmu::SENSING_FILE,
    connectors: &[
        ("z", "input", "m"),
        ("vz", "input", "m/s"),
        ("az", "input", "m/s2"),
        ("z_sonar", "output", "m"),
        ("az_imu", "output", "m/s2"),
        ("z_est", "output", "m"),
        ("vz_est", "output", "m/s"),
    ],
};

/// Connections (start element, start connector, end element, end connector) of both loops.
const COMMON: [(&str, &str, &str, &str); 4] = [
    ("reference", "z_ref", "controller", "z_ref"),
    ("reference", "vz_ref", "controller", "vz_ref"),
    ("reference", "thrust_ff", "controller", "thrust_ff"),
    ("controller", "thrust_cmd", "plant", "thrust_cmd"),
];

/// The realistic loop's measurement path: plant -> sensing -> controller (the accelerometer
/// to the land detector).
const REALISTIC: [(&str, &str, &str, &str); 6] = [
    ("plant", "z", "sensing", "z"),
    ("plant", "vz", "sensing", "vz"),
    ("plant", "az", "sensing", "az"),
    ("sensing", "z_est", "controller", "z"),
    ("sensing", "vz_est", "controller", "vz"),
    ("sensing", "az_imu", "controller", "az_meas"),
];

/// The ideal loop's: the plant's exact state to the controller.
const IDEAL: [(&str, &str, &str, &str); 3] = [
    ("plant", "z", "controller", "z"),
    ("plant", "vz", "controller", "vz"),
    ("plant", "az", "controller", "az_meas"),
];

/// The replanning guidance's inputs in the realistic loop: the estimate, the accelerometer,
/// the command.
const GUIDED_REALISTIC: [(&str, &str, &str, &str); 4] = [
    ("sensing", "z_est", "reference", "z_est"),
    ("sensing", "vz_est", "reference", "vz_est"),
    ("sensing", "az_imu", "reference", "az_meas"),
    ("controller", "thrust_cmd", "reference", "thrust_cmd"),
];

/// The same in the ideal loop: the plant's exact state.
const GUIDED_IDEAL: [(&str, &str, &str, &str); 4] = [
    ("plant", "z", "reference", "z_est"),
    ("plant", "vz", "reference", "vz_est"),
    ("plant", "az", "reference", "az_meas"),
    ("controller", "thrust_cmd", "reference", "thrust_cmd"),
];

/// The units the connectors use, with their SI base-unit exponents (kg, m, s).
const UNITS: [(&str, i32, i32, i32); 6] = [
    ("m", 0, 1, 0),
    ("m/s", 0, 1, -1),
    ("m/s2", 0, 1, -2),
    ("N", 1, 1, -2),
    ("J", 1, 2, -2),
    ("s", 0, 0, 1),
];

/// A real in the shortest form that reads back to the same bits.
fn real(x: f64) -> String {
    format!("{x:?}")
}

fn parameter_set(out: &mut String, set_name: &str, values: &[Assignment]) {
    let _ = writeln!(out, "        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>");
    let _ = writeln!(out, "            <ssd:ParameterValues>");
    let _ = writeln!(
        out,
        "              <ssv:ParameterSet version=\"1.0\" name=\"{}\">\n                <ssv:Parameters>",
        escape(set_name)
    );
    for (name, value) in values {
        let v = match value {
            Start::Real(x) => format!("<ssv:Real value=\"{}\"/>", real(*x)),
            Start::Integer(n) => format!("<ssv:Integer value=\"{n}\"/>"),
            Start::Boolean(b) => format!("<ssv:Boolean value=\"{b}\"/>"),
        };
        let _ = writeln!(
            out,
            "                  <ssv:Parameter name=\"{}\">{v}</ssv:Parameter>",
            escape(name)
        );
    }
    let _ = writeln!(
        out,
        "                </ssv:Parameters>\n              </ssv:ParameterSet>\n            </ssd:ParameterValues>"
    );
    let _ = writeln!(
        out,
        "          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>"
    );
}

/// `SystemStructure.ssd` for `s` with `gains` (the scenario's first noise seed), the profile
/// lasting `duration` \[s\], with the plant's connectors and start values of the variables
/// `plant_has` names.
/// Errors for a loop SSP connections cannot express (the ideal loop's `measurement_delay` > 0).
pub fn system_structure(
    s: &Scenario,
    gains: &Gains,
    duration: f64,
    plant_has: impl Fn(&str) -> bool,
) -> Result<String> {
    s.validate()?;
    gains.validate()?;
    if s.sensing == SensingMode::Ideal && s.measurement_delay > 0 {
        return Err(Error::invalid(
            "measurement_delay",
            s.measurement_delay,
            "must be 0 for an SSP: a delay line is not a connection (the realistic loop's sensor delay is the \
             AltitudeSensing FMU's `delay`)",
        ));
    }
    let mut st = starts(s, gains, s.sensor.seed)?;
    st.plant.retain(|(name, _)| plant_has(name));
    let guided = s.guidance == GuidanceMode::Replan;
    let reference = if guided { &GUIDED_REFERENCE } else { &REFERENCE };
    let mut parts: Vec<(&Component, &[Assignment])> = vec![
        (reference, &st.reference),
        (&CONTROLLER, &st.controller),
        (&PLANT, &st.plant),
    ];
    if let Some(sensing) = &st.sensing {
        parts.push((&SENSING, sensing));
    }
    let name = format!("landing_{}", s.profile);
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<ssd:SystemStructureDescription version=\"1.0\" name=\"{name}\" generationTool=\"autotuner {}\"\n  \
         xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\"\n  \
         xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\"\n  \
         xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\"\n  \
         xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\">",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        out,
        "  <ssd:System name=\"landing\" description=\"{}\">\n    <ssd:Elements>",
        escape(&format!(
            "{} landing from {} m to {} m, Kp = {}, Ki = {}, Kd = {}, {} loop",
            s.profile,
            s.h_start,
            s.h_end,
            gains.kp,
            gains.ki,
            gains.kd,
            s.sensing.as_str()
        ))
    );
    for (c, values) in &parts {
        let _ = writeln!(
            out,
            "      <ssd:Component name=\"{}\" source=\"resources/{}\" type=\"application/x-fmu-sharedlibrary\">",
            c.name, c.file
        );
        out.push_str("        <ssd:Connectors>\n");
        // A plant that is not ours has only the outputs it declares (thrust and energy are
        // optional, and connected to nothing): a connector must name a variable of its FMU.
        let has = |n: &str| c.name != PLANT.name || plant_has(n);
        for (n, kind, unit) in c.connectors.iter().filter(|(n, _, _)| has(n)) {
            let _ = writeln!(
                out,
                "          <ssd:Connector name=\"{n}\" kind=\"{kind}\"><ssc:Real unit=\"{}\"/></ssd:Connector>",
                escape(unit)
            );
        }
        out.push_str("        </ssd:Connectors>\n");
        parameter_set(&mut out, &format!("{}_{}", c.name, s.profile), values);
        out.push_str("      </ssd:Component>\n");
    }
    out.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    let (measurement, guidance): (&[_], &[_]) = match s.sensing {
        SensingMode::Realistic => (&REALISTIC, &GUIDED_REALISTIC),
        SensingMode::Ideal => (&IDEAL, &GUIDED_IDEAL),
    };
    let guidance = if guided { guidance } else { &[] };
    for (a, ac, b, bc) in COMMON.iter().chain(measurement).chain(guidance) {
        let _ = writeln!(
            out,
            "      <ssd:Connection startElement=\"{a}\" startConnector=\"{ac}\" endElement=\"{b}\" endConnector=\"{bc}\"/>"
        );
    }
    out.push_str("    </ssd:Connections>\n  </ssd:System>\n  <ssd:Units>\n");
    for (u, kg, m, sec) in UNITS {
        let _ = writeln!(
            out,
            "    <ssc:Unit name=\"{}\"><ssc:BaseUnit kg=\"{kg}\" m=\"{m}\" s=\"{sec}\"/></ssc:Unit>",
            escape(u)
        );
    }
    let (step, stop) = experiment(s, duration);
    let _ = writeln!(
        out,
        "  </ssd:Units>\n  <ssd:DefaultExperiment startTime=\"0.0\" stopTime=\"{}\">\n    <ssd:Annotations>\n      \
         <ssc:Annotation type=\"com.opensimulationplatform\">\n        <osp:Algorithm><osp:FixedStepAlgorithm \
         baseStepSize=\"{}\"/></osp:Algorithm>\n      </ssc:Annotation>\n    </ssd:Annotations>\n  \
         </ssd:DefaultExperiment>\n</ssd:SystemStructureDescription>",
        real(stop),
        real(step)
    );
    Ok(out)
}

/// The FMUs of `fmus`, loaded and checked, if an SSP 1.0 package can carry them (FMI 2.0).
pub fn packable(fmus: &FmuPaths) -> Result<FmuSet> {
    let set = FmuSet::load(fmus)?;
    if let Some(i) = set.info().iter().find(|i| !i.fmi_version.starts_with("2.")) {
        return Err(Error::Fmu {
            fmu: i.path.clone(),
            message: format!("is FMI {}: an SSP 1.0 package carries FMI 2.0 FMUs", i.fmi_version),
        });
    }
    Ok(set)
}

/// The `.ssp` archive for `s` with `gains`: the SSD and the FMI 2.0 FMUs of `fmus` (checked
/// against the variable contract first), as bytes. A plant that is not ours gets the start
/// values of the variables it declares (the scenario must not need the others: see
/// [`FmuSet::check_scenario`]).
pub fn archive(s: &Scenario, gains: &Gains, fmus: &FmuPaths) -> Result<Vec<u8>> {
    let set = packable(fmus)?;
    set.check_scenario(s)?;
    let duration = s.duration()?;
    let ssd = system_structure(s, gains, duration, |name| set.declares(Part::Plant, name))?;
    let mut files: Vec<(String, Vec<u8>)> = vec![("SystemStructure.ssd".into(), ssd.into_bytes())];
    let mut components = vec![
        (crate::fmu::REFERENCE_FILE, &fmus.reference),
        (crate::fmu::CONTROLLER_FILE, &fmus.controller),
        (crate::fmu::PLANT_FILE, &fmus.plant),
    ];
    if s.sensing == SensingMode::Realistic {
        components.push((crate::fmu::SENSING_FILE, &fmus.sensing));
    }
    for (name, path) in components {
        let bytes = std::fs::read(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        files.push((format!("resources/{name}"), bytes));
    }
    let mut buf = std::io::Cursor::new(Vec::new());
    let r = (|| -> zip::result::ZipResult<()> {
        let mut zip = zip::ZipWriter::new(&mut buf);
        let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        for (name, bytes) in &files {
            zip.start_file(name.as_str(), options)?;
            zip.write_all(bytes)?;
        }
        zip.finish()?;
        Ok(())
    })();
    r.map_err(|e| Error::Fmu {
        fmu: "SSP archive".into(),
        message: format!("writing the zip: {e}"),
    })?;
    Ok(buf.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use landing::ProfileKind;

    const SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
    const SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

    fn parsed(s: &Scenario) -> (String, f64) {
        let duration = s.build_profile().expect("profile").duration();
        (
            system_structure(s, &Gains::pd(0.853, 0.374), duration, |_| true).expect("ssd"),
            duration,
        )
    }

    #[test]
    fn every_input_is_connected_once_from_an_output() {
        for s in [
            Scenario::paper(ProfileKind::MinimumEnergy),
            Scenario::ideal(ProfileKind::MinimumTime),
        ] {
            let (xml, _) = parsed(&s);
            let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
            let kind = |element: &str, connector: &str| {
                doc.descendants()
                    .find(|n| n.has_tag_name((SSD, "Component")) && n.attribute("name") == Some(element))
                    .and_then(|c| {
                        c.descendants()
                            .find(|n| n.has_tag_name((SSD, "Connector")) && n.attribute("name") == Some(connector))
                    })
                    .and_then(|n| n.attribute("kind"))
                    .map(str::to_string)
            };
            let mut ends = Vec::new();
            for c in doc.descendants().filter(|n| n.has_tag_name((SSD, "Connection"))) {
                let a = |k| c.attribute(k).expect("attribute");
                assert_eq!(kind(a("startElement"), a("startConnector")).as_deref(), Some("output"));
                assert_eq!(kind(a("endElement"), a("endConnector")).as_deref(), Some("input"));
                ends.push((a("endElement").to_string(), a("endConnector").to_string()));
            }
            let inputs: Vec<(String, String)> = doc
                .descendants()
                .filter(|n| n.has_tag_name((SSD, "Connector")) && n.attribute("kind") == Some("input"))
                .map(|n| {
                    let component = n
                        .ancestors()
                        .find(|a| a.has_tag_name((SSD, "Component")))
                        .expect("component");
                    (
                        component.attribute("name").expect("name").to_string(),
                        n.attribute("name").expect("name").to_string(),
                    )
                })
                .collect();
            let mut sorted = ends.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), ends.len(), "an input connected twice");
            let mut want = inputs;
            want.sort();
            assert_eq!(sorted, want, "{}", s.sensing.as_str());
        }
    }

    #[test]
    fn start_values_read_back_to_the_same_bits() {
        let s = Scenario::paper(ProfileKind::EnergyOptimal);
        let (xml, duration) = parsed(&s);
        let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
        let st = starts(&s, &Gains::pd(0.853, 0.374), s.sensor.seed).expect("starts");
        let sensing = st.sensing.expect("realistic");
        for (component, values) in [
            ("plant", &st.plant),
            ("reference", &st.reference),
            ("controller", &st.controller),
            ("sensing", &sensing),
        ] {
            let c = doc
                .descendants()
                .find(|n| n.has_tag_name((SSD, "Component")) && n.attribute("name") == Some(component))
                .expect("component");
            let written: Vec<(String, String)> = c
                .descendants()
                .filter(|n| n.has_tag_name((SSV, "Parameter")))
                .map(|p| {
                    let v = p.first_element_child().expect("value");
                    (
                        p.attribute("name").expect("name").to_string(),
                        format!("{}={}", v.tag_name().name(), v.attribute("value").expect("value")),
                    )
                })
                .collect();
            assert_eq!(written.len(), values.len(), "{component}");
            for ((name, text), (want_name, want)) in written.iter().zip(values.iter()) {
                assert_eq!(name, want_name);
                let (ty, v) = text.split_once('=').expect("typed");
                let same = match want {
                    Start::Real(x) => ty == "Real" && v.parse::<f64>().expect("real").to_bits() == x.to_bits(),
                    Start::Integer(n) => ty == "Integer" && v.parse::<i32>().expect("integer") == *n,
                    Start::Boolean(b) => ty == "Boolean" && v.parse::<bool>().expect("boolean") == *b,
                };
                assert!(same, "{component}.{name}: {text} vs {want:?}");
            }
        }
        let e = doc
            .descendants()
            .find(|n| n.has_tag_name((SSD, "DefaultExperiment")))
            .expect("experiment");
        let stop: f64 = e.attribute("stopTime").expect("stop").parse().expect("number");
        assert_eq!(stop, crate::sim::step_count(&s, duration) as f64 * s.dt);
    }

    #[test]
    fn a_plant_without_the_optional_outputs_gets_no_connectors_for_them() {
        let s = Scenario::paper(ProfileKind::MinimumEnergy);
        let duration = s.build_profile().expect("profile").duration();
        let lacks = |n: &str| n != "thrust" && n != "energy" && n != "touchdown_speed";
        let xml = system_structure(&s, &Gains::pd(0.853, 0.374), duration, lacks).expect("ssd");
        let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
        let connectors = |element: &str| -> Vec<String> {
            doc.descendants()
                .find(|n| n.has_tag_name((SSD, "Component")) && n.attribute("name") == Some(element))
                .expect("component")
                .descendants()
                .filter(|n| n.has_tag_name((SSD, "Connector")))
                .map(|n| n.attribute("name").expect("name").to_string())
                .collect()
        };
        assert_eq!(connectors("plant"), ["thrust_cmd", "z", "vz", "az"]);
        // The other components keep theirs (the controller's thrust_cmd output included).
        assert!(connectors("controller").contains(&"thrust_cmd".to_string()));
        assert_eq!(connectors("sensing").len(), SENSING.connectors.len());
    }

    #[test]
    fn a_delay_line_is_refused() {
        let s = Scenario {
            measurement_delay: 2,
            ..Scenario::ideal(ProfileKind::MinimumEnergy)
        };
        let e = system_structure(&s, &Gains::pd(1.0, 0.5), 2.0, |_| true)
            .expect_err("refused")
            .to_string();
        assert!(e.contains("measurement_delay"), "{e}");
    }
}
