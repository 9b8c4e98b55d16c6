//! `modelDescription.xml` writers for FMI 2.0 and FMI 3.0, side by side, generated from the
//! model's variable table. The GUID / instantiationToken is a hash of the description
//! rendered with an empty token (see [`crate::token`]).

use std::fmt::Write as _;
use std::path::Path;

use crate::instance::LOG_CATEGORIES;
use crate::model::{check_table, Causality, Initial, Model, Value, VarType, Variable};
use crate::token::{fnv1a_128, format_guid};

/// The FMI major version of a description or an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

impl FmiVersion {
    /// `"2.0"` or `"3.0"`: the `fmiVersion` attribute and the directory name used by
    /// [`write_model_descriptions`].
    pub const fn as_str(self) -> &'static str {
        match self {
            FmiVersion::V2 => "2.0",
            FmiVersion::V3 => "3.0",
        }
    }
}

/// The model description of `M` for `version`, or the problems found in the variable table.
pub fn model_description<M: Model>(version: FmiVersion) -> Result<String, String> {
    check_table::<M>()?;
    let token = instantiation_token::<M>(version);
    Ok(render::<M>(version, &token))
}

/// The GUID (FMI 2.0) / instantiationToken (FMI 3.0) of `M`: a pure function of the rendered
/// description (with the token left empty), so it changes whenever the table changes.
pub fn instantiation_token<M: Model>(version: FmiVersion) -> String {
    format_guid(fnv1a_128(render::<M>(version, "").as_bytes()))
}

/// Writes `<dir>/2.0/<modelIdentifier>.xml` and `<dir>/3.0/<modelIdentifier>.xml`.
pub fn write_model_descriptions<M: Model>(dir: &Path) -> Result<(), String> {
    for version in [FmiVersion::V2, FmiVersion::V3] {
        let sub = dir.join(version.as_str());
        std::fs::create_dir_all(&sub).map_err(|e| format!("{}: {e}", sub.display()))?;
        let file = sub.join(format!("{}.xml", M::INFO.model_identifier));
        std::fs::write(&file, model_description::<M>(version)?).map_err(|e| format!("{}: {e}", file.display()))?;
    }
    Ok(())
}

/// For a model crate's test: compares the checked-in files under `dir` (layout as
/// [`write_model_descriptions`]) with freshly generated ones; with the environment variable
/// `FMI_SLAVE_UPDATE_XML=1` set it rewrites them instead.
pub fn check_model_descriptions<M: Model>(dir: &Path) -> Result<(), String> {
    if std::env::var_os("FMI_SLAVE_UPDATE_XML").is_some_and(|v| v == "1") {
        return write_model_descriptions::<M>(dir);
    }
    for version in [FmiVersion::V2, FmiVersion::V3] {
        let file = dir
            .join(version.as_str())
            .join(format!("{}.xml", M::INFO.model_identifier));
        let on_disk = std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
        if on_disk != model_description::<M>(version)? {
            return Err(format!(
                "{} is out of date; regenerate with FMI_SLAVE_UPDATE_XML=1",
                file.display()
            ));
        }
    }
    Ok(())
}

/// Escapes the five XML special characters for use in attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// A finite `f64` in shortest round-trip form (`{:?}` gives `1.0`, `1e-7`: valid xs:double).
fn real(v: f64) -> String {
    format!("{v:?}")
}

fn value_text(v: Value) -> String {
    match v {
        Value::Float64(x) => real(x),
        Value::Int32(i) | Value::Enumeration(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
    }
}

/// ` name="value"` with escaping.
fn attr(out: &mut String, name: &str, value: &str) {
    let _ = write!(out, " {name}=\"{}\"", escape(value));
}

/// The unit attribute of a variable: `unit="..."` on the FMI 2.0 `<Real>` child; in FMI 3.0
/// `declaredType="..."` naming the `<Float64Type>` that carries the unit (see [`unit_types`]),
/// as the Modelica Reference FMUs do (strict importers such as `fmi-schema` reject `unit` on
/// FMI 3.0 variables).
fn unit_attr(out: &mut String, v: &Variable, unit_types: &[(&str, String)]) {
    let Some(u) = v.unit else { return };
    match unit_types.iter().find(|(unit, _)| *unit == u) {
        Some((_, name)) => attr(out, "declaredType", name),
        None => attr(out, "unit", u),
    }
}

/// Attributes shared by the FMI 2.0 type child and the FMI 3.0 variable element:
/// declaredType, unit, min, max, start. `unit_types` is empty for FMI 2.0.
fn type_attrs<M: Model>(out: &mut String, v: &Variable, start: &M, version: FmiVersion, unit_types: &[(&str, String)]) {
    // FMI 2.0 enumerations are Integer with the items' range as min/max; FMI 3.0 names the type.
    let (min, max) = match (version, v.ty) {
        (FmiVersion::V2, VarType::Enumeration(_)) => v.bounds(),
        (FmiVersion::V3, VarType::Enumeration(e)) => {
            attr(out, "declaredType", e.name);
            (v.min, v.max)
        }
        _ => (v.min, v.max),
    };
    unit_attr(out, v, unit_types);
    let bound = |x: f64| match v.ty {
        VarType::Float64 => real(x),
        _ => (x as i64).to_string(),
    };
    if let Some(min) = min {
        attr(out, "min", &bound(min));
    }
    if let Some(max) = max {
        attr(out, "max", &bound(max));
    }
    if v.has_start() {
        attr(out, "start", &value_text(start.get(v.vr)));
    }
}

/// A readable type name for a unit: the quantity for common SI units, else the unit with
/// `/` spelled `_per_` and other characters outside `[A-Za-z0-9_]` replaced by `_`.
fn unit_type_name(unit: &str) -> String {
    let quantity = match unit {
        "1" => "Dimensionless",
        "s" => "Time",
        "m" => "Length",
        "kg" => "Mass",
        "N" => "Force",
        "J" => "Energy",
        "W" => "Power",
        "Pa" => "Pressure",
        "m/s" => "Velocity",
        "m/s2" => "Acceleration",
        "kg/s" => "MassFlowRate",
        "kg/m3" => "Density",
        "rad" => "Angle",
        "rad/s" => "AngularVelocity",
        "rad/s2" => "AngularAcceleration",
        "N.m" => "Torque",
        "Hz" => "Frequency",
        "K" => "Temperature",
        "A" => "Current",
        "V" => "Voltage",
        _ => "",
    };
    if !quantity.is_empty() {
        return quantity.to_string();
    }
    let mut name = String::from("Unit_");
    for c in unit.chars() {
        match c {
            '/' => name.push_str("_per_"),
            c if c.is_ascii_alphanumeric() || c == '_' => name.push(c),
            _ => name.push('_'),
        }
    }
    name
}

/// FMI 3.0 only: one `(unit, type name)` per distinct unit of the Float64 variables, sorted by
/// unit. Names come from [`unit_type_name`]; one that is already taken (by an enumeration type,
/// a variable or an earlier unit type) gets the first free suffix `_2`, `_3`, ...
fn unit_types<M: Model>() -> Vec<(&'static str, String)> {
    let mut units: Vec<&'static str> = M::VARIABLES
        .iter()
        .filter(|v| v.ty == VarType::Float64)
        .filter_map(|v| v.unit)
        .collect();
    units.sort_unstable();
    units.dedup();
    let mut taken: Vec<String> = M::VARIABLES
        .iter()
        .flat_map(|v| {
            let e = match v.ty {
                VarType::Enumeration(e) => Some(e.name.to_string()),
                _ => None,
            };
            [Some(v.name.to_string()), e]
        })
        .flatten()
        .collect();
    let mut out = Vec::with_capacity(units.len());
    for u in units {
        let base = unit_type_name(u);
        let mut name = base.clone();
        let mut n = 2;
        while taken.contains(&name) {
            name = format!("{base}_{n}");
            n += 1;
        }
        taken.push(name.clone());
        out.push((u, name));
    }
    out
}

/// Variables the model structure lists as initial unknowns (FMI 2.0 and 3.0 alike).
fn is_initial_unknown(v: &Variable) -> bool {
    match v.causality {
        Causality::CalculatedParameter => true,
        Causality::Output => matches!(v.effective_initial(), Some(Initial::Approx | Initial::Calculated)),
        _ => false,
    }
}

fn header<M: Model>(out: &mut String, version: FmiVersion, token: &str, unit_types: &[(&str, String)]) {
    let info = M::INFO;
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription");
    attr(out, "fmiVersion", version.as_str());
    attr(out, "modelName", info.model_name);
    attr(
        out,
        match version {
            FmiVersion::V2 => "guid",
            FmiVersion::V3 => "instantiationToken",
        },
        token,
    );
    attr(out, "description", info.description);
    attr(out, "generationTool", info.generation_tool);
    attr(out, "variableNamingConvention", "flat");
    if version == FmiVersion::V2 {
        attr(out, "numberOfEventIndicators", "0");
    }
    out.push_str(">\n");

    out.push_str("  <CoSimulation");
    attr(out, "modelIdentifier", info.model_identifier);
    let flags: &[(&str, &str)] = match version {
        FmiVersion::V2 => &[
            ("needsExecutionTool", "false"),
            ("canHandleVariableCommunicationStepSize", "true"),
            ("canInterpolateInputs", "false"),
            ("maxOutputDerivativeOrder", "0"),
            ("canRunAsynchronuously", "false"),
            ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canNotUseMemoryManagementFunctions", "true"),
            ("canGetAndSetFMUstate", "true"),
            ("canSerializeFMUstate", "true"),
            ("providesDirectionalDerivative", "false"),
        ],
        FmiVersion::V3 => &[
            ("needsExecutionTool", "false"),
            ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canGetAndSetFMUState", "true"),
            ("canSerializeFMUState", "true"),
            ("providesDirectionalDerivatives", "false"),
            ("providesAdjointDerivatives", "false"),
            ("providesPerElementDependencies", "false"),
            ("canHandleVariableCommunicationStepSize", "true"),
            ("maxOutputDerivativeOrder", "0"),
            ("providesIntermediateUpdate", "false"),
            ("mightReturnEarlyFromDoStep", "false"),
            ("canReturnEarlyAfterIntermediateUpdate", "false"),
            ("hasEventMode", "false"),
            ("providesEvaluateDiscreteStates", "false"),
        ],
    };
    for (name, value) in flags {
        attr(out, name, value);
    }
    out.push_str("/>\n");

    let mut units: Vec<&str> = M::VARIABLES.iter().filter_map(|v| v.unit).collect();
    units.sort_unstable();
    units.dedup();
    if !units.is_empty() {
        out.push_str("  <UnitDefinitions>\n");
        for u in units {
            out.push_str("    <Unit");
            attr(out, "name", u);
            out.push_str("/>\n");
        }
        out.push_str("  </UnitDefinitions>\n");
    }

    let mut enums = Vec::new();
    for v in M::VARIABLES.iter().filter(|_| version == FmiVersion::V3) {
        if let VarType::Enumeration(e) = v.ty {
            if !enums
                .iter()
                .any(|known: &&crate::model::EnumerationType| known.name == e.name)
            {
                enums.push(e);
            }
        }
    }
    if !enums.is_empty() || !unit_types.is_empty() {
        out.push_str("  <TypeDefinitions>\n");
        for (unit, name) in unit_types {
            out.push_str("    <Float64Type");
            attr(out, "name", name);
            attr(out, "unit", unit);
            out.push_str("/>\n");
        }
        // FMI 3.0 only: FMI 2.0 writes enumerations as Integer (see `render`).
        for e in enums {
            out.push_str("    <EnumerationType");
            attr(out, "name", e.name);
            attr(out, "description", e.description);
            out.push_str(">\n");
            for (i, item) in e.items.iter().enumerate() {
                out.push_str("      <Item");
                attr(out, "name", item.name);
                attr(out, "value", &(i + 1).to_string());
                attr(out, "description", item.description);
                out.push_str("/>\n");
            }
            out.push_str("    </EnumerationType>\n");
        }
        out.push_str("  </TypeDefinitions>\n");
    }

    out.push_str("  <LogCategories>\n");
    for (name, description) in LOG_CATEGORIES {
        out.push_str("    <Category");
        attr(out, "name", name);
        attr(out, "description", description);
        out.push_str("/>\n");
    }
    out.push_str("  </LogCategories>\n");

    let de = info.default_experiment;
    out.push_str("  <DefaultExperiment");
    attr(out, "startTime", &real(de.start_time));
    attr(out, "stopTime", &real(de.stop_time));
    attr(out, "stepSize", &real(de.step_size));
    out.push_str("/>\n");
}

/// Common variable attributes: name, valueReference, description, causality, variability,
/// initial (only when given explicitly; inputs and the independent variable never have one).
fn variable_attrs(out: &mut String, v: &Variable, version: FmiVersion) {
    attr(out, "name", v.name);
    attr(out, "valueReference", &v.vr.to_string());
    match (version, v.ty) {
        // FMI 2.0 writes enumerations as Integer (see `render`): the items go in the description.
        (FmiVersion::V2, VarType::Enumeration(e)) => {
            let items: Vec<String> = e
                .items
                .iter()
                .enumerate()
                .map(|(i, item)| format!("{} = {}", i + 1, item.name))
                .collect();
            let text = if v.description.is_empty() {
                items.join(", ")
            } else {
                format!("{} ({})", v.description, items.join(", "))
            };
            attr(out, "description", &text);
        }
        _ if !v.description.is_empty() => attr(out, "description", v.description),
        _ => {}
    }
    attr(out, "causality", v.causality.name());
    attr(out, "variability", v.variability.name());
    if let (Some(i), Some(_)) = (v.initial, v.effective_initial()) {
        attr(out, "initial", i.name());
    }
}

/// Renders the description with the given token (empty for hashing).
fn render<M: Model>(version: FmiVersion, token: &str) -> String {
    let unit_types = match version {
        FmiVersion::V2 => Vec::new(),
        FmiVersion::V3 => unit_types::<M>(),
    };
    let mut out = String::new();
    header::<M>(&mut out, version, token, &unit_types);
    let start = M::default();
    out.push_str("  <ModelVariables>\n");
    for (i, v) in M::VARIABLES.iter().enumerate() {
        match version {
            FmiVersion::V2 => {
                let _ = write!(out, "    <!-- index=\"{}\" -->\n    <ScalarVariable", i + 1);
                variable_attrs(&mut out, v, version);
                // FMI 2.0 enumerations are written as Integer with min/max: hosts built on the
                // FMI Library (libcosim, OpenModelica, PyFMI) ignore FMI 2.0 Enumeration
                // variables, and the value is accessed through fmi2Get/SetInteger either way.
                // FMI 3.0 keeps the EnumerationType, so hosts there show the items' names.
                let child = match v.ty {
                    VarType::Float64 => "Real",
                    VarType::Int32 | VarType::Enumeration(_) => "Integer",
                    VarType::Boolean => "Boolean",
                };
                let _ = write!(out, ">\n      <{child}");
                if v.causality != Causality::Independent {
                    type_attrs(&mut out, v, &start, version, &unit_types);
                } else {
                    unit_attr(&mut out, v, &unit_types);
                }
                out.push_str("/>\n    </ScalarVariable>\n");
            }
            FmiVersion::V3 => {
                let _ = write!(out, "    <{}", v.ty.name());
                variable_attrs(&mut out, v, version);
                if v.causality != Causality::Independent {
                    type_attrs(&mut out, v, &start, version, &unit_types);
                } else {
                    unit_attr(&mut out, v, &unit_types);
                }
                out.push_str("/>\n");
            }
        }
    }
    out.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let outputs: Vec<(usize, &Variable)> = M::VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .collect();
    let initial: Vec<(usize, &Variable)> = M::VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| is_initial_unknown(v))
        .collect();
    match version {
        FmiVersion::V2 => {
            for (element, list) in [("Outputs", &outputs), ("InitialUnknowns", &initial)] {
                if list.is_empty() {
                    continue;
                }
                let _ = writeln!(out, "    <{element}>");
                for (i, v) in list {
                    let _ = write!(out, "      <Unknown index=\"{}\"", i + 1);
                    if element == "Outputs" {
                        // FMI 2.0: the 1-based indices of the knowns (inputs) it depends on
                        let deps: Vec<String> = v
                            .dependencies
                            .iter()
                            .filter_map(|d| M::VARIABLES.iter().position(|w| w.vr == *d))
                            .map(|k| (k + 1).to_string())
                            .collect();
                        attr(&mut out, "dependencies", &deps.join(" "));
                    }
                    out.push_str("/>\n");
                }
                let _ = writeln!(out, "    </{element}>");
            }
        }
        FmiVersion::V3 => {
            for (element, list) in [("Output", &outputs), ("InitialUnknown", &initial)] {
                for (_, v) in list {
                    let _ = write!(out, "    <{element} valueReference=\"{}\"", v.vr);
                    if element == "Output" {
                        // FMI 3.0: the value references of the inputs it depends on
                        let deps: Vec<String> = v.dependencies.iter().map(u32::to_string).collect();
                        attr(&mut out, "dependencies", &deps.join(" "));
                    }
                    out.push_str("/>\n");
                }
            }
        }
    }
    out.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::{escape, unit_type_name};

    #[test]
    fn escapes_specials() {
        assert_eq!(escape(r#"a<b>&"c"'"#), "a&lt;b&gt;&amp;&quot;c&quot;&apos;");
    }

    #[test]
    fn unit_type_names() {
        assert_eq!(unit_type_name("m/s2"), "Acceleration");
        assert_eq!(unit_type_name("1"), "Dimensionless");
        assert_eq!(unit_type_name("kg.m2"), "Unit_kg_m2");
        assert_eq!(unit_type_name("W/m2"), "Unit_W_per_m2");
    }
}
