//! Model description generation: well-formed, complete, token changes with the table,
//! and (when python3 with fmpy is installed) `fmpy validate` finds no problems.

#[path = "../examples/falling_mass/model.rs"]
#[allow(dead_code)]
mod model;

use fmi_slave::{
    check_table, instantiation_token, model_description, write_model_descriptions, Causality, FmiVersion, Model,
    StateError, StateReader, StateWriter, Value, VarType, Variability, Variable,
};
use model::FallingMass;

fn parse(xml: &str) -> roxmltree::Document<'_> {
    roxmltree::Document::parse(xml).expect("well-formed XML")
}

#[test]
fn fmi2_description_contents() {
    let xml = model_description::<FallingMass>(FmiVersion::V2).unwrap();
    let doc = parse(&xml);
    let root = doc.root_element();
    assert_eq!(root.attribute("fmiVersion"), Some("2.0"));
    assert_eq!(
        root.attribute("guid").unwrap(),
        instantiation_token::<FallingMass>(FmiVersion::V2)
    );
    let cs = root.children().find(|n| n.has_tag_name("CoSimulation")).unwrap();
    for (a, v) in [
        ("modelIdentifier", "falling_mass"),
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("providesDirectionalDerivative", "false"),
        ("needsExecutionTool", "false"),
    ] {
        assert_eq!(cs.attribute(a), Some(v), "{a}");
    }
    let vars: Vec<_> = doc.descendants().filter(|n| n.has_tag_name("ScalarVariable")).collect();
    assert_eq!(vars.len(), FallingMass::VARIABLES.len());
    let h = vars.iter().find(|n| n.attribute("name") == Some("h")).unwrap();
    assert_eq!(h.attribute("description"), Some("Height <above> ground & \"sea\""));
    let real = h.children().find(|n| n.has_tag_name("Real")).unwrap();
    assert_eq!(real.attribute("start"), Some("10.0"));
    assert_eq!(real.attribute("unit"), Some("m"));
    let drag = vars.iter().find(|n| n.attribute("name") == Some("drag")).unwrap();
    // FMI 2.0: an Integer with the items' range and the items in the description (hosts on the
    // FMI Library ignore FMI 2.0 Enumeration variables); no enumeration type definition.
    let e = drag.children().find(|n| n.has_tag_name("Integer")).unwrap();
    assert_eq!(e.attribute("declaredType"), None);
    assert_eq!(e.attribute("start"), Some("1"));
    assert_eq!((e.attribute("min"), e.attribute("max")), (Some("1"), Some("3")));
    let d = drag.attribute("description").unwrap();
    assert!(d.contains("1 = ") && d.contains("3 = "), "{d}");
    assert_eq!(doc.descendants().filter(|n| n.has_tag_name("Item")).count(), 0);
    assert_eq!(doc.descendants().filter(|n| n.has_tag_name("Enumeration")).count(), 0);
    let units: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Unit"))
        .map(|n| n.attribute("name").unwrap())
        .collect();
    assert_eq!(units, ["N", "kg", "kg/s", "m", "m/s", "m/s2", "s"]);
    // Outputs h v steps landed (indices 2 3 8 9); initial unknowns: steps, landed, weight.
    let idx = |section: &str| -> Vec<String> {
        doc.descendants()
            .find(|n| n.has_tag_name(section))
            .unwrap()
            .children()
            .filter(|n| n.is_element())
            .map(|n| n.attribute("index").unwrap().to_string())
            .collect()
    };
    assert_eq!(idx("Outputs"), ["2", "3", "8", "9"]);
    // computed in doStep: no output depends on an input directly (no dependencies attribute
    // would mean "depends on every known", an algebraic loop for a strict host)
    let outputs = doc.descendants().find(|n| n.has_tag_name("Outputs")).unwrap();
    assert!(outputs
        .children()
        .filter(|n| n.is_element())
        .all(|n| n.attribute("dependencies") == Some("")));
    assert_eq!(idx("InitialUnknowns"), ["8", "9", "10"]);
    let weight = vars.iter().find(|n| n.attribute("name") == Some("weight")).unwrap();
    assert!(weight
        .children()
        .find(|n| n.has_tag_name("Real"))
        .unwrap()
        .attribute("start")
        .is_none());
    let cats: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Category"))
        .filter_map(|n| n.attribute("name"))
        .collect();
    assert_eq!(
        cats,
        [
            "logEvents",
            "logStatusDiscard",
            "logStatusError",
            "logStatusFatal",
            "logCalls",
            "logModel"
        ]
    );
}

#[test]
fn fmi3_description_contents() {
    let xml = model_description::<FallingMass>(FmiVersion::V3).unwrap();
    let doc = parse(&xml);
    let root = doc.root_element();
    assert_eq!(root.attribute("fmiVersion"), Some("3.0"));
    assert_eq!(
        root.attribute("instantiationToken").unwrap(),
        instantiation_token::<FallingMass>(FmiVersion::V3)
    );
    let cs = root.children().find(|n| n.has_tag_name("CoSimulation")).unwrap();
    for (a, v) in [
        ("canGetAndSetFMUState", "true"),
        ("canSerializeFMUState", "true"),
        ("providesDirectionalDerivatives", "false"),
        ("providesAdjointDerivatives", "false"),
        ("canReturnEarlyAfterIntermediateUpdate", "false"),
        ("hasEventMode", "false"),
    ] {
        assert_eq!(cs.attribute(a), Some(v), "{a}");
    }
    let time = doc.descendants().find(|n| n.attribute("name") == Some("time")).unwrap();
    assert_eq!(time.tag_name().name(), "Float64");
    assert_eq!(time.attribute("causality"), Some("independent"));
    assert!(time.attribute("start").is_none());
    assert_eq!(time.attribute("declaredType"), Some("Time"));
    // Units live on one Float64Type per unit; Float64 variables reference it by declaredType
    // and carry no unit attribute of their own.
    let types: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Float64Type"))
        .map(|n| (n.attribute("name").unwrap(), n.attribute("unit").unwrap()))
        .collect();
    assert_eq!(
        types,
        [
            ("Force", "N"),
            ("Mass", "kg"),
            ("MassFlowRate", "kg/s"),
            ("Length", "m"),
            ("Velocity", "m/s"),
            ("Acceleration", "m/s2"),
            ("Time", "s"),
        ]
    );
    let units: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Unit"))
        .map(|n| n.attribute("name").unwrap())
        .collect();
    assert_eq!(units, ["N", "kg", "kg/s", "m", "m/s", "m/s2", "s"]);
    assert!(doc
        .descendants()
        .filter(|n| n.has_tag_name("Float64"))
        .all(|n| n.attribute("unit").is_none()));
    let h = doc.descendants().find(|n| n.attribute("name") == Some("h")).unwrap();
    assert_eq!(h.attribute("declaredType"), Some("Length"));
    assert_eq!(h.attribute("start"), Some("10.0"));
    let drag = doc.descendants().find(|n| n.attribute("name") == Some("drag")).unwrap();
    assert_eq!(drag.tag_name().name(), "Enumeration");
    assert!(doc.descendants().any(|n| n.has_tag_name("EnumerationType")));
    let outputs: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Output"))
        .map(|n| n.attribute("valueReference").unwrap())
        .collect();
    assert_eq!(outputs, ["1", "2", "7", "8"]);
    assert!(doc
        .descendants()
        .filter(|n| n.has_tag_name("Output"))
        .all(|n| n.attribute("dependencies") == Some("")));
    let initial: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("InitialUnknown"))
        .map(|n| n.attribute("valueReference").unwrap())
        .collect();
    assert_eq!(initial, ["7", "8", "9"]);
}

/// The same model with one variable changed.
#[derive(Clone, Default)]
struct Renamed(FallingMass);

const RENAMED: &[Variable] = &{
    let mut v = [Variable::time(0); 12];
    let mut i = 0;
    while i < 12 {
        v[i] = model::VARIABLES[i];
        i += 1;
    }
    v[3] = v[3].max(50.0);
    v
};

impl Model for Renamed {
    const INFO: fmi_slave::ModelInfo = FallingMass::INFO;
    const VARIABLES: &'static [Variable] = RENAMED;
    fn get(&self, vr: u32) -> Value {
        self.0.get(vr)
    }
    fn set(&mut self, vr: u32, value: Value) {
        self.0.set(vr, value)
    }
    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        self.0.exit_initialization(start_time)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        self.0.do_step(t, h)
    }
    fn save(&self, w: &mut StateWriter) {
        self.0.save(w)
    }
    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError> {
        FallingMass::load(r).map(Renamed)
    }
}

#[test]
fn token_is_a_pure_function_of_the_table() {
    for v in [FmiVersion::V2, FmiVersion::V3] {
        let a = instantiation_token::<FallingMass>(v);
        assert_eq!(a, instantiation_token::<FallingMass>(v));
        assert_eq!(a.len(), 38);
        assert!(a.starts_with('{') && a.ends_with('}'));
        assert_ne!(a, instantiation_token::<Renamed>(v));
    }
    assert_ne!(
        instantiation_token::<FallingMass>(FmiVersion::V2),
        instantiation_token::<FallingMass>(FmiVersion::V3)
    );
}

#[derive(Clone, Default)]
struct Broken;

const BROKEN: &[Variable] = &[
    Variable::new("x", 1, VarType::Int32, Causality::Output, Variability::Continuous).depends_on(&[1]),
    Variable::new("x", 1, VarType::Boolean, Causality::Parameter, Variability::Fixed)
        .min(0.0)
        .depends_on(&[1]),
];

impl Model for Broken {
    const INFO: fmi_slave::ModelInfo = FallingMass::INFO;
    const VARIABLES: &'static [Variable] = BROKEN;
    fn get(&self, _: u32) -> Value {
        Value::Float64(f64::NAN)
    }
    fn set(&mut self, _: u32, _: Value) {}
    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        Ok(())
    }
    fn do_step(&mut self, _: f64, _: f64) -> Result<(), String> {
        Ok(())
    }
    fn save(&self, _: &mut StateWriter) {}
    fn load(_: &mut StateReader<'_>) -> Result<Self, StateError> {
        Ok(Broken)
    }
}

#[test]
fn table_check_reports_every_problem() {
    check_table::<FallingMass>().unwrap();
    let problems = check_table::<Broken>().unwrap_err();
    for expected in [
        "duplicate name",
        "value reference also used",
        "only Float64 variables can be continuous",
        "Boolean variables have no min/max",
        "start value",
        "exactly one independent variable",
        "dependency vr 1 is not an input of the model",
        "only outputs declare dependencies",
    ] {
        assert!(problems.contains(expected), "{expected} missing in:\n{problems}");
    }
    assert!(model_description::<Broken>(FmiVersion::V2).is_err());
}

/// Unit type names that clash with a variable, an enumeration type or each other.
#[derive(Clone, Default)]
struct Clashing;

static LENGTH_ENUM: fmi_slave::EnumerationType = fmi_slave::EnumerationType {
    name: "Length",
    description: "An enumeration type named like a quantity",
    items: &[fmi_slave::EnumItem {
        name: "short",
        description: "Short",
    }],
};

const CLASHING: &[Variable] = &[
    Variable::time(0),
    Variable::new("Time", 1, VarType::Float64, Causality::Output, Variability::Continuous).unit("s"),
    Variable::new("x", 2, VarType::Float64, Causality::Output, Variability::Continuous).unit("m"),
    Variable::new(
        "kind",
        3,
        VarType::Enumeration(&LENGTH_ENUM),
        Causality::Parameter,
        Variability::Fixed,
    ),
    Variable::new("q", 4, VarType::Float64, Causality::Output, Variability::Continuous).unit("kg.m2"),
    Variable::new(
        "Unit_kg_m2",
        5,
        VarType::Float64,
        Causality::Output,
        Variability::Continuous,
    )
    .unit("kg/m2"),
];

impl Model for Clashing {
    const INFO: fmi_slave::ModelInfo = FallingMass::INFO;
    const VARIABLES: &'static [Variable] = CLASHING;
    fn get(&self, vr: u32) -> Value {
        if vr == 3 {
            Value::Enumeration(1)
        } else {
            Value::Float64(0.0)
        }
    }
    fn set(&mut self, _: u32, _: Value) {}
    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        Ok(())
    }
    fn do_step(&mut self, _: f64, _: f64) -> Result<(), String> {
        Ok(())
    }
    fn save(&self, _: &mut StateWriter) {}
    fn load(_: &mut StateReader<'_>) -> Result<Self, StateError> {
        Ok(Clashing)
    }
}

#[test]
fn fmi3_unit_type_names_are_unique() {
    let xml = model_description::<Clashing>(FmiVersion::V3).unwrap();
    let doc = parse(&xml);
    let types: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Float64Type"))
        .map(|n| (n.attribute("name").unwrap(), n.attribute("unit").unwrap()))
        .collect();
    assert_eq!(
        types,
        [
            ("Unit_kg_m2_2", "kg.m2"),
            ("Unit_kg_per_m2", "kg/m2"),
            ("Length_2", "m"),
            ("Time_2", "s")
        ]
    );
    let declared = |name: &str| {
        doc.descendants()
            .find(|n| n.attribute("name") == Some(name) && n.has_attribute("valueReference"))
            .unwrap()
            .attribute("declaredType")
    };
    assert_eq!(declared("time"), Some("Time_2"));
    assert_eq!(declared("Time"), Some("Time_2"));
    assert_eq!(declared("x"), Some("Length_2"));
    assert_eq!(declared("kind"), Some("Length"));
    assert_eq!(declared("q"), Some("Unit_kg_m2_2"));
    // FMI 2.0 keeps the unit on the Real element and defines no Real types.
    let xml2 = model_description::<Clashing>(FmiVersion::V2).unwrap();
    assert!(!xml2.contains("declaredType=\"Time"));
    assert!(xml2.contains("<Real unit=\"s\"/>"));
}

/// A model with one direct-feedthrough output, declared in the table.
#[derive(Clone, Default)]
struct Feedthrough;

const FEEDTHROUGH: &[Variable] = &[
    Variable::time(0),
    Variable::new("u", 1, VarType::Float64, Causality::Input, Variability::Continuous),
    Variable::new("y", 2, VarType::Float64, Causality::Output, Variability::Continuous).depends_on(&[1]),
    Variable::new("z", 3, VarType::Float64, Causality::Output, Variability::Continuous),
];

impl Model for Feedthrough {
    const INFO: fmi_slave::ModelInfo = fmi_slave::ModelInfo {
        model_identifier: "feedthrough",
        ..FallingMass::INFO
    };
    const VARIABLES: &'static [Variable] = FEEDTHROUGH;
    fn get(&self, _: u32) -> Value {
        Value::Float64(0.0)
    }
    fn set(&mut self, _: u32, _: Value) {}
    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        Ok(())
    }
    fn do_step(&mut self, _: f64, _: f64) -> Result<(), String> {
        Ok(())
    }
    fn save(&self, _: &mut StateWriter) {}
    fn load(_: &mut StateReader<'_>) -> Result<Self, StateError> {
        Ok(Feedthrough)
    }
}

#[test]
fn declared_feedthrough_becomes_dependencies() {
    check_table::<Feedthrough>().unwrap();
    let xml2 = model_description::<Feedthrough>(FmiVersion::V2).unwrap();
    // FMI 2.0: 1-based indices (u is the second variable)
    assert!(xml2.contains("<Unknown index=\"3\" dependencies=\"2\"/>"), "{xml2}");
    assert!(xml2.contains("<Unknown index=\"4\" dependencies=\"\"/>"), "{xml2}");
    let xml3 = model_description::<Feedthrough>(FmiVersion::V3).unwrap();
    // FMI 3.0: value references
    assert!(
        xml3.contains("<Output valueReference=\"2\" dependencies=\"1\"/>"),
        "{xml3}"
    );
    assert!(
        xml3.contains("<Output valueReference=\"3\" dependencies=\"\"/>"),
        "{xml3}"
    );
}

/// fmpy's schema and consistency checks. `FMPY_PYTHON` names a Python with fmpy (the test
/// command sets it to the project's venv, and then the check is required); without it the
/// test looks for fmpy in `python3`. When there is none it fails under CI (`CI` set to anything
/// but empty, `0` or `false`, or `REQUIRE_FMU_TESTS=1`), and otherwise says `SKIPPED` on the
/// terminal (stderr written directly: the test harness captures only `eprintln!`) and passes.
#[test]
fn written_files_pass_fmpy_validate() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("md");
    write_model_descriptions::<FallingMass>(&dir).unwrap();
    write_model_descriptions::<Feedthrough>(&dir).unwrap();
    let required = std::env::var_os("FMPY_PYTHON");
    let python = required.clone().unwrap_or_else(|| "python3".into());
    let has_fmpy = std::process::Command::new(&python)
        .args(["-c", "import fmpy"])
        .status()
        .is_ok_and(|s| s.success());
    if !has_fmpy {
        assert!(required.is_none(), "FMPY_PYTHON={python:?} has no fmpy");
        let set = |name: &str| std::env::var(name).is_ok_and(|v| !matches!(v.trim(), "" | "0" | "false"));
        assert!(
            !(set("CI") || set("REQUIRE_FMU_TESTS")),
            "no fmpy in {python:?} (set FMPY_PYTHON), and CI=1 / REQUIRE_FMU_TESTS=1 requires the fmpy validation"
        );
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED written_files_pass_fmpy_validate: fmpy is not installed in {python:?} (set FMPY_PYTHON)"
        );
        return;
    }
    for (v, id) in [
        ("2.0", "falling_mass"),
        ("3.0", "falling_mass"),
        ("2.0", "feedthrough"),
        ("3.0", "feedthrough"),
    ] {
        let fmu = dir.join(format!("fmu{v}{id}"));
        std::fs::create_dir_all(&fmu).unwrap();
        std::fs::copy(dir.join(v).join(format!("{id}.xml")), fmu.join("modelDescription.xml")).unwrap();
        let out = std::process::Command::new(&python)
            .args([
                "-c",
                "import sys; from fmpy.validation import validate_fmu; p = validate_fmu(sys.argv[1]); print('\\n'.join(p)); sys.exit(1 if p else 0)",
            ])
            .arg(&fmu)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "fmpy validate {v}: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
