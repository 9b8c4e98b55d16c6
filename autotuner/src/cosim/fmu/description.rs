//! What `modelDescription.xml` declares that the loop needs: the version, the model name, the
//! GUID or instantiation token, and each variable's value reference, causality, type and unit.

use std::collections::HashMap;

/// The value type of a variable.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VarKind {
    /// FMI 2.0 Real / FMI 3.0 Float64.
    Real,
    /// FMI 2.0 Integer / FMI 3.0 Int32.
    Integer,
    /// Boolean.
    Boolean,
    /// Enumeration.
    Enumeration,
    /// Anything else (named by its XML element).
    Other(String),
}

/// A model variable as `modelDescription.xml` declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct VarDesc {
    /// Value reference.
    pub vr: u32,
    /// Causality (`parameter`, `calculatedParameter`, `input`, `output`, `local`, ...).
    pub causality: String,
    /// Type.
    pub kind: VarKind,
    /// Unit (own or from the declared type).
    pub unit: Option<String>,
}

/// What `modelDescription.xml` says that the loop needs.
#[derive(Debug, Clone)]
pub struct Description {
    /// `2.0` or `3.0`.
    pub fmi_version: String,
    /// Model name.
    pub model_name: String,
    /// GUID (2.0) or instantiation token (3.0).
    pub guid: String,
    /// Variables by name.
    pub variables: HashMap<String, VarDesc>,
}

/// Parses the parts of a model description the loop needs (FMI 2.0 or 3.0).
pub fn parse_description(xml: &str) -> std::result::Result<Description, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("modelDescription.xml: {e}"))?;
    let root = doc.root_element();
    let fmi_version = root.attribute("fmiVersion").unwrap_or_default().to_string();
    let v3 = fmi_version.starts_with('3');
    let model_name = root.attribute("modelName").unwrap_or_default().to_string();
    let guid = root
        .attribute(if v3 { "instantiationToken" } else { "guid" })
        .unwrap_or_default()
        .to_string();
    // Units of declared types.
    let mut type_units: HashMap<String, String> = HashMap::new();
    for td in root.children().filter(|n| n.has_tag_name("TypeDefinitions")) {
        for t in td.children().filter(|n| n.is_element()) {
            let (name, unit) = if v3 {
                (t.attribute("name"), t.attribute("unit"))
            } else {
                let inner = t.children().find(|n| n.is_element());
                (t.attribute("name"), inner.and_then(|n| n.attribute("unit")))
            };
            if let (Some(n), Some(u)) = (name, unit) {
                type_units.insert(n.to_string(), u.to_string());
            }
        }
    }
    let mut variables = HashMap::new();
    let mv = root
        .children()
        .find(|n| n.has_tag_name("ModelVariables"))
        .ok_or("modelDescription.xml has no ModelVariables")?;
    for v in mv.children().filter(|n| n.is_element()) {
        let (attrs, tag) = if v3 {
            (v, v.tag_name().name().to_string())
        } else {
            if !v.has_tag_name("ScalarVariable") {
                continue;
            }
            match v.children().find(|n| n.is_element()) {
                Some(t) => (t, t.tag_name().name().to_string()),
                None => continue,
            }
        };
        let (Some(name), Some(vr)) = (v.attribute("name"), v.attribute("valueReference")) else {
            continue;
        };
        let Ok(vr) = vr.parse::<u32>() else {
            return Err(format!("variable '{name}' has a bad valueReference '{vr}'"));
        };
        let kind = match tag.as_str() {
            "Real" | "Float64" => VarKind::Real,
            "Integer" | "Int32" => VarKind::Integer,
            "Boolean" => VarKind::Boolean,
            "Enumeration" => VarKind::Enumeration,
            other => VarKind::Other(other.to_string()),
        };
        let unit = attrs
            .attribute("unit")
            .map(str::to_string)
            .or_else(|| attrs.attribute("declaredType").and_then(|t| type_units.get(t).cloned()));
        variables.insert(
            name.to_string(),
            VarDesc {
                vr,
                causality: v.attribute("causality").unwrap_or("local").to_string(),
                kind,
                unit,
            },
        );
    }
    Ok(Description {
        fmi_version,
        model_name,
        guid,
        variables,
    })
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::cosim::fmu::contract::{lookup, spec, INT, REAL};

    pub(in crate::cosim::fmu) const V2: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="QuadrotorPlant" guid="{abc}">
  <TypeDefinitions><SimpleType name="Length"><Real quantity="Length" unit="m"/></SimpleType></TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="z" valueReference="1" causality="output"><Real declaredType="Length"/></ScalarVariable>
    <ScalarVariable name="thrust_cmd" valueReference="2" causality="input"><Real unit="N" start="0"/></ScalarVariable>
    <ScalarVariable name="n_rotors" valueReference="3" causality="parameter" variability="fixed"><Integer start="4"/></ScalarVariable>
    <ScalarVariable name="on_ground" valueReference="4" causality="output"><Boolean/></ScalarVariable>
    <ScalarVariable name="x" valueReference="5"><Real/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

    const V3: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="3.0" modelName="LandingReference" instantiationToken="{tok}">
  <TypeDefinitions><Float64Type name="Velocity" unit="m/s"/></TypeDefinitions>
  <ModelVariables>
    <Float64 name="vz_ref" valueReference="7" causality="output" declaredType="Velocity"/>
    <Float64 name="az_ref" valueReference="8" causality="output" unit="m/s^2"/>
    <Enumeration name="profile" valueReference="9" causality="parameter" declaredType="Profiles" start="1"/>
    <Float32 name="f" valueReference="10" causality="output"/>
  </ModelVariables>
</fmiModelDescription>"#;

    #[test]
    fn parses_fmi2_descriptions() {
        let d = parse_description(V2).expect("parses");
        assert_eq!((d.fmi_version.as_str(), d.guid.as_str()), ("2.0", "{abc}"));
        let z = &d.variables["z"];
        assert_eq!(
            (z.vr, z.causality.as_str(), z.unit.as_deref()),
            (1, "output", Some("m"))
        );
        assert_eq!(d.variables["n_rotors"].kind, VarKind::Integer);
        assert_eq!(d.variables["on_ground"].kind, VarKind::Boolean);
        assert_eq!(d.variables["x"].causality, "local");
        let ok = lookup(&d, "P", &spec("thrust_cmd", "input", REAL, Some("N"))).expect("matches");
        assert_eq!(ok.vr, 2);
    }

    #[test]
    fn parses_fmi3_descriptions() {
        let d = parse_description(V3).expect("parses");
        assert_eq!((d.fmi_version.as_str(), d.guid.as_str()), ("3.0", "{tok}"));
        assert_eq!(d.variables["vz_ref"].unit.as_deref(), Some("m/s"));
        assert!(lookup(&d, "R", &spec("az_ref", "output", REAL, Some("m/s2"))).is_ok());
        let p = lookup(&d, "R", &spec("profile", "parameter", INT, None)).expect("enum");
        assert!(p.enumeration);
        assert_eq!(d.variables["f"].kind, VarKind::Other("Float32".into()));
    }
}
