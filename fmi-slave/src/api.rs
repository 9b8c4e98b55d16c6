//! The exported C functions of one model as a table of function pointers: what a host gets
//! from `dlsym`, for Rust code that calls an FMU linked into it (the C-API fuzzer does).
//! [`export_fmu!`](crate::export_fmu) implements [`Exports`] for the marker type
//! `__fmi_slave_exports::Fmu` of every model crate.

use crate::model::Model;
#[allow(unused_imports)]
use crate::sys::{fmi2::*, fmi3::*};

/// The function pointer type inside a header typedef: `fmi2DoStepTYPE` is
/// `Option<unsafe extern "C" fn(..) -> fmi2Status>`, and a field of [`Functions`] holds the
/// function itself.
pub trait Typedef {
    /// The function pointer type.
    type Fn: Copy;
}

impl<F: Copy> Typedef for Option<F> {
    type Fn = F;
}

crate::__fmi_slave_functions!(__fmi_slave_table);

/// The exported functions of one model.
///
/// # Safety
/// [`Exports::FUNCTIONS`] holds the functions `export_fmu!` exported for [`Exports::Model`]:
/// code given an `Exports` type calls them by the FMI rules and relies on them being one FMU's
/// functions (an instance one of them created is an instance the others accept). Only
/// `export_fmu!` implements it.
pub unsafe trait Exports {
    /// The model behind the functions.
    type Model: Model;
    /// The functions.
    const FUNCTIONS: Functions;
}
