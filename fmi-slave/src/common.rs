//! Entry-point bodies shared by the FMI 2.0 and FMI 3.0 APIs: they turn raw pointers into
//! slices (with NULL checks that are logged) and call the [`Instance`] methods through the
//! dispatcher [`call`]. `fmi2.rs` and `fmi3.rs` pass their own [`Rule`] and C types.
//!
//! # Safety (all functions)
//! Pointers are NULL or valid for the element counts passed; the instance pointer is NULL or
//! a live instance of this library for model `M`; FMU state pointers are NULL or were
//! returned by this library for `M` and not freed. These are the FMI calling rules.

use std::ffi::{c_char, c_void, CStr};

use crate::instance::{call, error, Access, Entry, Instance, Outcome, Snapshot, Status};
use crate::model::Model;
use crate::state::{Rule, State};

/// A read-only slice from a C array; `n == 0` accepts NULL.
///
/// # Safety
/// `p` is NULL or valid for `n` reads.
#[inline]
pub unsafe fn input<'a, T>(p: *const T, n: usize, what: &str) -> Outcome<&'a [T]> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err(error(format!("{what} is NULL")))
    } else {
        // SAFETY: non-NULL and valid for `n` elements by the caller's contract.
        Ok(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// A writable slice from a C array; `n == 0` accepts NULL.
///
/// # Safety
/// `p` is NULL or valid for `n` writes and not aliased.
#[inline]
pub unsafe fn output<'a, T>(p: *mut T, n: usize, what: &str) -> Outcome<&'a mut [T]> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        Err(error(format!("{what} is NULL")))
    } else {
        // SAFETY: non-NULL, valid and unaliased for `n` elements by the caller's contract.
        Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// A single output value.
///
/// # Safety
/// `p` is NULL or valid for one write.
#[inline]
pub unsafe fn out_one<'a, T>(p: *mut T, what: &str) -> Outcome<&'a mut T> {
    // SAFETY: `as_mut` only dereferences a non-NULL pointer, valid by contract.
    unsafe { p.as_mut() }.ok_or_else(|| error(format!("{what} is NULL")))
}

/// A C string argument, `None` for NULL.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string valid for the call.
pub unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a CStr> {
    // SAFETY: non-NULL pointers are NUL-terminated strings by contract.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) })
}

/// Checks that nValues equals nValueReferences (all our variables are scalars).
#[inline]
fn scalar_count(nvr: usize, n_values: usize) -> Outcome {
    if nvr == n_values {
        Ok(())
    } else {
        Err(error(format!(
            "nValues ({n_values}) must equal nValueReferences ({nvr}): all variables are scalars"
        )))
    }
}

/// Call with no arguments besides the instance.
///
/// # Safety
/// See the module documentation.
#[inline]
pub unsafe fn simple<M: Model>(c: *mut c_void, rule: &Rule, body: impl FnOnce(&mut Instance<M>) -> Outcome) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        call(
            c,
            Entry {
                rule,
                args: format_args!(""),
            },
            body,
        )
    }
}

/// A function the FMU does not provide (the model description says so): Error.
///
/// # Safety
/// See the module documentation.
pub unsafe fn unsupported<M: Model>(c: *mut c_void, rule: &Rule, why: &str) -> Status {
    // SAFETY: forwarded contract.
    unsafe { simple::<M>(c, rule, |_| Err(error(format!("not supported: {why}")))) }
}

/// fmi*SetDebugLogging.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_debug_logging<M: Model>(
    c: *mut c_void,
    rule: &Rule,
    on: bool,
    n: usize,
    categories: *const *const c_char,
) -> Status {
    let args = format_args!("loggingOn={on}, nCategories={n}");
    // SAFETY: forwarded contract; `categories` holds `n` strings.
    unsafe {
        call(c, Entry { rule, args }, |inst: &mut Instance<M>| {
            let names = input(categories, n, "categories")?
                .iter()
                .map(|&p| c_str(p).ok_or_else(|| error("a category name is NULL")))
                .collect::<Outcome<Vec<_>>>()?;
            inst.set_debug_logging(on, &names)
        })
    }
}

/// Get of values through accessor `A`.
///
/// # Safety
/// See the module documentation.
#[inline]
pub unsafe fn get<M: Model, A: Access>(
    c: *mut c_void,
    rule: &Rule,
    vr: *const u32,
    nvr: usize,
    values: *mut A::C,
    n_values: usize,
) -> Status {
    let args = format_args!("nvr={nvr}");
    // SAFETY: forwarded contract; `vr` holds `nvr` and `values` `n_values` elements.
    unsafe {
        call(c, Entry { rule, args }, |inst: &mut Instance<M>| {
            scalar_count(nvr, n_values)?;
            let vrs = input(vr, nvr, "vr[]")?;
            let out = output(values, nvr, "value[]")?;
            inst.get::<A>(vrs, out)
        })
    }
}

/// Set of values through accessor `A`.
///
/// # Safety
/// See the module documentation.
#[inline]
pub unsafe fn set<M: Model, A: Access>(
    c: *mut c_void,
    rule: &Rule,
    vr: *const u32,
    nvr: usize,
    values: *const A::C,
    n_values: usize,
) -> Status {
    let args = format_args!("nvr={nvr}");
    // SAFETY: forwarded contract.
    unsafe {
        call(c, Entry { rule, args }, |inst: &mut Instance<M>| {
            scalar_count(nvr, n_values)?;
            let vrs = input(vr, nvr, "vr[]")?;
            let vals = input(values, nvr, "value[]")?;
            inst.set::<A>(vrs, vals)
        })
    }
}

/// Get/Set of a type the model has no variables of: Error for the first value reference.
///
/// # Safety
/// See the module documentation.
pub unsafe fn no_such_type<M: Model>(c: *mut c_void, rule: &Rule, vr: *const u32, nvr: usize, ty: &str) -> Status {
    let args = format_args!("nvr={nvr}");
    // SAFETY: forwarded contract.
    unsafe {
        call(c, Entry { rule, args }, |_: &mut Instance<M>| {
            crate::instance::reject_type::<M>(input(vr, nvr, "vr[]")?, ty)
        })
    }
}

/// getFMUState: a new FMU state, or overwrite the one `*state` points to (which must be one
/// of this instance's live states).
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_fmu_state<M: Model>(c: *mut c_void, rule: &Rule, state: *mut *mut c_void) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        simple(c, rule, |inst: &mut Instance<M>| {
            let slot = out_one(state, "FMUstate")?;
            let snap = inst.snapshot();
            if slot.is_null() {
                *slot = inst.new_fmu_state(snap);
            } else {
                let existing = inst.checked_fmu_state(*slot)?;
                // SAFETY: a live state of this instance (checked), a separate allocation.
                *existing = snap;
            }
            Ok(())
        })
    }
}

/// The snapshot behind an FMU state pointer, if it is one of `inst`'s live states.
fn snapshot_ref<'a, M: Model>(inst: &Instance<M>, p: *mut c_void) -> Outcome<&'a Snapshot<M>> {
    let p = inst.checked_fmu_state(p)?;
    // SAFETY: a live state of this instance (checked just now); it is a separate allocation
    // that stays alive until freeFMUState / freeInstance, neither of which can run during
    // the current call.
    Ok(unsafe { &*p })
}

/// setFMUState.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_fmu_state<M: Model>(c: *mut c_void, rule: &Rule, state: *mut c_void) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        simple(c, rule, |inst: &mut Instance<M>| {
            let snap = snapshot_ref(inst, state)?;
            inst.restore(snap);
            Ok(())
        })
    }
}

/// freeFMUState: frees `*state` and sets it to NULL. A NULL `state` or `*state` is ignored
/// (FMI 2.0 2.1.8, FMI 3.0 "Getting and Setting the Complete FMU State": "If a null pointer is provided, the call is ignored");
/// a pointer that is not one of this instance's live states is refused untouched.
///
/// # Safety
/// See the module documentation.
pub unsafe fn free_fmu_state<M: Model>(c: *mut c_void, rule: &Rule, state: *mut *mut c_void) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        simple(c, rule, |inst: &mut Instance<M>| {
            // SAFETY: `state` is NULL or valid for reads and writes (caller contract).
            let Some(slot) = state.as_mut() else {
                return Ok(());
            };
            inst.free_fmu_state(*slot)?;
            *slot = std::ptr::null_mut();
            Ok(())
        })
    }
}

/// serializedFMUStateSize.
///
/// # Safety
/// See the module documentation.
pub unsafe fn serialized_size<M: Model>(c: *mut c_void, rule: &Rule, state: *mut c_void, size: *mut usize) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        simple(c, rule, |inst: &mut Instance<M>| {
            let snap = snapshot_ref(inst, state)?;
            *out_one(size, "size")? = inst.serialize(snap).len();
            Ok(())
        })
    }
}

/// serializeFMUState into a caller buffer of `size` bytes.
///
/// # Safety
/// See the module documentation.
pub unsafe fn serialize<M: Model, B: Copy>(
    c: *mut c_void,
    rule: &Rule,
    state: *mut c_void,
    buffer: *mut B,
    size: usize,
    from_byte: fn(u8) -> B,
) -> Status {
    let args = format_args!("size={size}");
    // SAFETY: forwarded contract; `buffer` is valid for `size` bytes.
    unsafe {
        call(c, Entry { rule, args }, |inst: &mut Instance<M>| {
            let bytes = inst.serialize(snapshot_ref(inst, state)?);
            if buffer.is_null() {
                return Err(error("serializedState is NULL"));
            }
            if size < bytes.len() {
                return Err(error(format!(
                    "buffer of {size} bytes is too small, {} needed",
                    bytes.len()
                )));
            }
            for (dst, &b) in output(buffer, bytes.len(), "serializedState")?.iter_mut().zip(&bytes) {
                *dst = from_byte(b);
            }
            Ok(())
        })
    }
}

/// deSerializeFMUState: validates the bytes and returns a new (or overwrites the existing)
/// snapshot in `*state`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn deserialize<M: Model, B: Copy>(
    c: *mut c_void,
    rule: &Rule,
    buffer: *const B,
    size: usize,
    state: *mut *mut c_void,
    to_byte: fn(B) -> u8,
) -> Status {
    let args = format_args!("size={size}");
    // SAFETY: forwarded contract.
    unsafe {
        call(c, Entry { rule, args }, |inst: &mut Instance<M>| {
            if buffer.is_null() {
                return Err(error("serializedState is NULL"));
            }
            let bytes: Vec<u8> = input(buffer, size, "serializedState")?
                .iter()
                .map(|&b| to_byte(b))
                .collect();
            let slot = out_one(state, "FMUstate")?;
            let snap = inst.deserialize(&bytes).map_err(|e| error(e.to_string()))?;
            // The FMUstate argument is output-only here (unlike in get-FMU-state): whatever it
            // holds may be uninitialised, so it is never read, and a fresh state is returned.
            *slot = inst.new_fmu_state(snap);
            Ok(())
        })
    }
}

/// terminate.
///
/// # Safety
/// See the module documentation.
pub unsafe fn terminate<M: Model>(c: *mut c_void, rule: &Rule) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        simple(c, rule, |inst: &mut Instance<M>| {
            inst.enter(State::Terminated);
            Ok(())
        })
    }
}

/// reset.
///
/// # Safety
/// See the module documentation.
pub unsafe fn reset<M: Model>(c: *mut c_void, rule: &Rule) -> Status {
    // SAFETY: forwarded contract.
    unsafe {
        simple(c, rule, |inst: &mut Instance<M>| {
            inst.reset();
            Ok(())
        })
    }
}

/// exitInitializationMode.
///
/// # Safety
/// See the module documentation.
pub unsafe fn exit_initialization_mode<M: Model>(c: *mut c_void, rule: &Rule) -> Status {
    // SAFETY: forwarded contract.
    unsafe { simple(c, rule, |inst: &mut Instance<M>| inst.exit_initialization()) }
}
