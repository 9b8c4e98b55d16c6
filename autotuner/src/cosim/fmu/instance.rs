//! One FMU instance of either FMI version: the get, set and step calls the loop makes, each
//! error naming the FMU, the call and the variable.

use super::contract::Var;
use crate::error::{Error, Result};
use fmi::traits::FmiInstance;
use std::fmt;

/// The instance of an FMI 2.0 or an FMI 3.0 archive.
pub(super) enum Inner {
    V2(Box<fmi::fmi2::instance::InstanceCS>),
    V3(Box<fmi::fmi3::instance::InstanceCS>),
}

/// One FMU instance of either version, with errors that name it.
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

    #[inline]
    pub(super) fn set_real(&mut self, var: Var, value: f64) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_real(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_float64(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {} (vr {}) = {value}", var.name, var.vr), e))
    }

    pub(super) fn set_int(&mut self, var: Var, value: i32) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_integer(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) if var.enumeration => i
                .set_int64(&[var.vr], &[i64::from(value)])
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_int32(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {} (vr {}) = {value}", var.name, var.vr), e))
    }

    pub(super) fn set_bool(&mut self, var: Var, value: bool) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i
                .set_boolean(&[var.vr], &[i32::from(value)])
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_boolean(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {} (vr {}) = {value}", var.name, var.vr), e))
    }

    #[inline]
    pub(super) fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_real(vrs, values).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_float64(vrs, values).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set value references {vrs:?}"), e))
    }

    #[inline]
    pub(super) fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.get_real(vrs, out).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.get_float64(vrs, out).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("get value references {vrs:?}"), e))
    }

    pub(super) fn get_bool(&mut self, var: Var) -> Result<bool> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => {
                let mut b = [0];
                i.get_boolean(&[var.vr], &mut b)
                    .map(|_| b[0] != 0)
                    .map_err(|e| e.to_string())
            }
            Inner::V3(i) => {
                let mut b = [false];
                i.get_boolean(&[var.vr], &mut b)
                    .map(|_| b[0])
                    .map_err(|e| e.to_string())
            }
        };
        r.map_err(|e| self.fail(&format!("get {} (vr {})", var.name, var.vr), e))
    }

    pub(super) fn reset(&mut self) -> Result<()> {
        let r = match &mut self.inner {
            Inner::V2(i) => FmiInstance::reset(&mut **i).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => FmiInstance::reset(&mut **i).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail("reset", e))
    }

    pub(super) fn initialize(&mut self, stop: Option<f64>) -> Result<()> {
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
    pub(super) fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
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
