//! One FMU instance of either FMI version: the get, set and step calls the loop makes
//! ([`Calls`], which an isolated plant's proxy implements too), each error naming the FMU, the
//! call and the variable.

use super::contract::Var;
use crate::error::{Error, Result};
use fmi::traits::FmiInstance;
use std::fmt;

/// The calls the loop makes on an FMU instance: in this process ([`Instance`]) or in a plant
/// worker ([`super::isolated::Remote`]). Errors are [`Error::Fmu`] naming the FMU and the call.
pub(super) trait Calls {
    /// The FMU, for messages: model name and archive.
    fn label(&self) -> &str;
    fn set_real(&mut self, var: Var, value: f64) -> Result<()>;
    fn set_int(&mut self, var: Var, value: i32) -> Result<()>;
    fn set_bool(&mut self, var: Var, value: bool) -> Result<()>;
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<()>;
    /// `out.len()` values for `vrs`.
    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()>;
    fn get_bool(&mut self, var: Var) -> Result<bool>;
    fn reset(&mut self) -> Result<()>;
    /// Enters and exits initialisation mode (start time 0, stop time `stop`).
    fn initialize(&mut self, stop: Option<f64>) -> Result<()>;
    fn do_step(&mut self, t: f64, h: f64) -> Result<()>;
    /// Names the run the next calls belong to (scenario, noise seed, gains), for the report of
    /// a worker that dies or hangs in one of them. In-process calls need no such report.
    fn begin_run(&mut self, _run: &dyn Fn() -> String) {}
}

/// The instance of an FMI 2.0 or an FMI 3.0 archive.
pub(super) enum Inner {
    V2(Box<fmi::fmi2::instance::InstanceCS>),
    V3(Box<fmi::fmi3::instance::InstanceCS>),
}

/// One FMU instance of either version, in this process, with errors that name it.
pub(super) struct Instance {
    pub(super) inner: Inner,
    pub(super) label: String,
}

impl Instance {
    #[cold]
    fn fail(&self, call: &str, e: impl fmt::Display) -> Error {
        Error::Fmu {
            fmu: self.label.clone(),
            message: format!("{call}: {e}"),
        }
    }

    /// Sets one real by value reference; `name` is for the error message.
    #[inline]
    pub(super) fn set_real_named(&mut self, vr: u32, name: &str, value: f64) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_real(&[vr], &[value]).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_float64(&[vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {name} (vr {vr}) = {value}"), e))
    }

    /// Sets one integer (an Int64 enumeration on FMI 3.0 when `enumeration`).
    pub(super) fn set_int_named(&mut self, vr: u32, name: &str, enumeration: bool, value: i32) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_integer(&[vr], &[value]).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) if enumeration => i
                .set_int64(&[vr], &[i64::from(value)])
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_int32(&[vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {name} (vr {vr}) = {value}"), e))
    }

    pub(super) fn set_bool_named(&mut self, vr: u32, name: &str, value: bool) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i
                .set_boolean(&[vr], &[i32::from(value)])
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_boolean(&[vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {name} (vr {vr}) = {value}"), e))
    }

    pub(super) fn get_bool_named(&mut self, vr: u32, name: &str) -> Result<bool> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => {
                let mut b = [0];
                i.get_boolean(&[vr], &mut b)
                    .map(|_| b[0] != 0)
                    .map_err(|e| e.to_string())
            }
            Inner::V3(i) => {
                let mut b = [false];
                i.get_boolean(&[vr], &mut b).map(|_| b[0]).map_err(|e| e.to_string())
            }
        };
        r.map_err(|e| self.fail(&format!("get {name} (vr {vr})"), e))
    }
}

impl Calls for Instance {
    fn label(&self) -> &str {
        &self.label
    }

    #[inline]
    fn set_real(&mut self, var: Var, value: f64) -> Result<()> {
        self.set_real_named(var.vr, var.name, value)
    }

    fn set_int(&mut self, var: Var, value: i32) -> Result<()> {
        self.set_int_named(var.vr, var.name, var.enumeration, value)
    }

    fn set_bool(&mut self, var: Var, value: bool) -> Result<()> {
        self.set_bool_named(var.vr, var.name, value)
    }

    #[inline]
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_real(vrs, values).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_float64(vrs, values).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set value references {vrs:?}"), e))
    }

    #[inline]
    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.get_real(vrs, out).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.get_float64(vrs, out).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("get value references {vrs:?}"), e))
    }

    fn get_bool(&mut self, var: Var) -> Result<bool> {
        self.get_bool_named(var.vr, var.name)
    }

    fn reset(&mut self) -> Result<()> {
        let r = match &mut self.inner {
            Inner::V2(i) => FmiInstance::reset(&mut **i).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => FmiInstance::reset(&mut **i).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail("reset", e))
    }

    fn initialize(&mut self, stop: Option<f64>) -> Result<()> {
        let r = match &mut self.inner {
            Inner::V2(i) => FmiInstance::enter_initialization_mode(&mut **i, None, 0.0, stop)
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => FmiInstance::enter_initialization_mode(&mut **i, None, 0.0, stop)
                .map(drop)
                .map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail("enter initialization mode", e))?;
        let r = match &mut self.inner {
            Inner::V2(i) => FmiInstance::exit_initialization_mode(&mut **i)
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => FmiInstance::exit_initialization_mode(&mut **i)
                .map(drop)
                .map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail("exit initialization mode", e))
    }

    #[inline]
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        let r = match &mut self.inner {
            Inner::V2(i) => {
                use fmi::fmi2::instance::CoSimulation as _;
                i.do_step(t, h, true).map(drop).map_err(|e| e.to_string())
            }
            Inner::V3(i) => {
                use fmi::fmi3::CoSimulation as _;
                let (mut event, mut terminate, mut early) = (false, false, false);
                let mut last = t;
                match i.do_step(t, h, true, &mut event, &mut terminate, &mut early, &mut last) {
                    Ok(_) if terminate => Err(format!("the FMU asked to terminate at t = {last} s")),
                    Ok(_) if early => Err(format!("early return at t = {last} s (not requested)")),
                    Ok(_) => Ok(()),
                    Err(e) => Err(e.to_string()),
                }
            }
        };
        r.map_err(|e| self.fail(&format!("do step t = {t} s, h = {h} s"), e))
    }
}
