//! The variable contracts of the four FMUs: each variable the loop uses is looked up by name in
//! a [`Description`] and checked for causality, type and unit against a [`Spec`]. One file per
//! FMU holds its specs and the value references the loop keeps (`plant`, `reference`, `sensing`,
//! `controller`); `vehicle` holds the vehicle parameters the plant and the reference share.

use super::description::{Description, VarKind};
use crate::error::{Error, Result};

pub(super) mod controller;
pub(super) mod plant;
pub(super) mod reference;
pub(super) mod sensing;
pub(super) mod vehicle;

/// A variable the loop uses: its value reference and type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Var {
    pub(super) vr: u32,
    pub(super) enumeration: bool,
    /// For error messages.
    pub(super) name: &'static str,
}

/// The expected shape of one variable.
pub(super) struct Spec {
    name: &'static str,
    causality: &'static str,
    kinds: &'static [VarKind],
    unit: Option<&'static str>,
}

pub(super) const REAL: &[VarKind] = &[VarKind::Real];
pub(super) const INT: &[VarKind] = &[VarKind::Integer, VarKind::Enumeration];
const BOOL: &[VarKind] = &[VarKind::Boolean];

pub(super) const fn spec(
    name: &'static str,
    causality: &'static str,
    kinds: &'static [VarKind],
    unit: Option<&'static str>,
) -> Spec {
    Spec {
        name,
        causality,
        kinds,
        unit,
    }
}

/// Units compare without spaces and `^` (`m/s^2` = `m/s2`).
fn same_unit(a: &str, b: &str) -> bool {
    let norm = |s: &str| {
        s.chars()
            .filter(|c| !c.is_whitespace() && *c != '^')
            .collect::<String>()
    };
    norm(a) == norm(b)
}

/// How a variable's unit is checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Units {
    /// Declared (on the variable or on its declared type) and equal to the spec's: our FMUs.
    Declared,
    /// Equal to the spec's when declared; an undeclared unit is taken to be the spec's (a
    /// user's plant: pythonfmu 0.7 cannot declare units).
    IfDeclared,
}

fn variable_error(fmu: &str, name: &str, problem: String) -> Error {
    Error::Variable {
        fmu: fmu.to_string(),
        name: name.to_string(),
        problem,
    }
}

fn missing(fmu: &str, name: &str) -> Error {
    variable_error(fmu, name, "missing from modelDescription.xml".into())
}

/// `s` as `desc` declares it, checked for causality, type and unit (`units`); None if `desc`
/// has no variable of that name. A unit taken on trust ([`Units::IfDeclared`]) adds the
/// variable's name to `unitless`.
fn find(
    desc: &Description,
    fmu: &str,
    s: &Spec,
    units: Units,
    unitless: &mut Vec<&'static str>,
) -> Result<Option<Var>> {
    let Some(v) = desc.variables.get(s.name) else {
        return Ok(None);
    };
    let err = |problem: String| variable_error(fmu, s.name, problem);
    if v.causality != s.causality {
        return Err(err(format!(
            "causality is '{}', expected '{}'",
            v.causality, s.causality
        )));
    }
    if !s.kinds.contains(&v.kind) {
        return Err(err(format!("type is {:?}, expected one of {:?}", v.kind, s.kinds)));
    }
    if let Some(u) = s.unit {
        match (&v.unit, units) {
            (Some(have), _) if same_unit(have, u) => {}
            (Some(have), _) => return Err(err(format!("unit is '{have}', expected '{u}'"))),
            (None, Units::Declared) => return Err(err(format!("has no unit, expected '{u}'"))),
            (None, Units::IfDeclared) => unitless.push(s.name),
        }
    }
    Ok(Some(Var {
        vr: v.vr,
        enumeration: v.kind == VarKind::Enumeration,
        name: s.name,
    }))
}

/// `s`, which must be there with its declared unit (our FMUs).
pub(super) fn lookup(desc: &Description, fmu: &str, s: &Spec) -> Result<Var> {
    find(desc, fmu, s, Units::Declared, &mut Vec::new())?.ok_or_else(|| missing(fmu, s.name))
}

/// [`lookup`] of every spec, in order.
fn lookup_all(desc: &Description, fmu: &str, specs: &[Spec]) -> Result<Vec<Var>> {
    specs.iter().map(|s| lookup(desc, fmu, s)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cosim::fmu::description::parse_description;
    use crate::cosim::fmu::description::tests::V2;

    #[test]
    fn mismatches_name_the_variable() {
        let d = parse_description(V2).expect("parses");
        let e = lookup(&d, "P", &spec("vz", "output", REAL, Some("m/s")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'vz'") && e.contains("missing"), "{e}");
        let e = lookup(&d, "P", &spec("z", "input", REAL, Some("m")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'z'") && e.contains("causality"), "{e}");
        let e = lookup(&d, "P", &spec("z", "output", REAL, Some("ft")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("unit is 'm'"), "{e}");
        let e = lookup(&d, "P", &spec("on_ground", "output", REAL, None))
            .unwrap_err()
            .to_string();
        assert!(e.contains("type"), "{e}");
        let e = lookup(&d, "P", &spec("x", "local", REAL, Some("m")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no unit"), "{e}");
    }
}
