//! FreeInstance frees the FMU states the host still holds (FMI 2.0 2.1.5: it "frees all the
//! allocated memory and other resources that have been allocated by the functions of the FMU
//! interface"): the bytes allocated on this thread by Instantiate -> GetFMUstate ->
//! FreeInstance all come back. A counting allocator (per thread, so that the test harness's
//! other threads do not disturb the count) measures it.

#[path = "../examples/falling_mass/model.rs"]
#[allow(dead_code)]
mod model;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr::{null, null_mut};

use fmi_slave::sys::fmi3::*;
use fmi_slave::{instantiation_token, FmiVersion};
use model::FallingMass;

fmi_slave::export_fmu!(FallingMass);
use __fmi_slave_exports::*;

struct Counting;

thread_local! {
    static NET: Cell<isize> = const { Cell::new(0) };
}

fn add(n: isize) {
    let _ = NET.try_with(|c| c.set(c.get() + n));
}

// SAFETY: forwards to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        add(layout.size() as isize);
        // SAFETY: the caller's contract is forwarded.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        add(-(layout.size() as isize));
        // SAFETY: the caller's contract is forwarded.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Net bytes allocated on this thread by instantiate, `states` GetFMUState calls (plus one
/// serialize/deserialize) and FreeInstance, without FreeFMUState.
fn cycle(token: &std::ffi::CStr, states: usize) -> isize {
    let before = NET.with(Cell::get);
    // SAFETY: the test calls the FMU as a host must, but never frees its FMU states.
    unsafe {
        let i = fmi3InstantiateCoSimulation(
            c"leak".as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            false,
            false,
            null(),
            0,
            null_mut(),
            None,
            None,
        );
        assert!(!i.is_null());
        let mut kept: Vec<fmi3FMUState> = vec![null_mut(); states + 1];
        for s in kept.iter_mut().take(states) {
            assert_eq!(fmi3GetFMUState(i, s), fmi3Status_fmi3OK);
        }
        if states > 0 {
            let mut size = 0;
            assert_eq!(fmi3SerializedFMUStateSize(i, kept[0], &mut size), fmi3Status_fmi3OK);
            let mut buf = vec![0u8; size];
            assert_eq!(
                fmi3SerializeFMUState(i, kept[0], buf.as_mut_ptr(), size),
                fmi3Status_fmi3OK
            );
            assert_eq!(
                fmi3DeserializeFMUState(i, buf.as_ptr(), size, &mut kept[states]),
                fmi3Status_fmi3OK
            );
        }
        fmi3FreeInstance(i);
        drop(kept);
    }
    NET.with(Cell::get) - before
}

#[test]
fn free_instance_frees_the_states_still_held() {
    let token = std::ffi::CString::new(instantiation_token::<FallingMass>(FmiVersion::V3)).unwrap();
    cycle(&token, 0); // warm-up (lazy statics of the standard library)
    assert_eq!(cycle(&token, 0), 0, "an instance alone leaks");
    assert_eq!(cycle(&token, 3), 0, "FMU states held at FreeInstance leak");
}
