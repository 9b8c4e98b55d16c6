//! The per-thread pool: FMU instances are not `Send`, so each worker thread keeps its own
//! [`FmuBackend`] for each [`FmuSet`] it has evaluated with.

use super::backend::FmuBackend;
use super::loader::{FmuSet, SetInner};
use crate::error::{Error, Result};
use std::cell::RefCell;
use std::sync::{Arc, Weak};

/// A thread's backend for one set (held weakly: a dropped set's entry is dropped).
struct PoolEntry {
    set: Weak<SetInner>,
    backend: FmuBackend,
}

thread_local! {
    static POOL: RefCell<Vec<PoolEntry>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's instances for `set`, instantiating it on first use. A
/// backend whose run failed inside an FMU is dropped (the next run instantiates afresh);
/// entries of sets that no longer exist are dropped on the next call.
pub fn with_thread_backend<R>(set: &FmuSet, f: impl FnOnce(&mut FmuBackend) -> Result<R>) -> Result<R> {
    let key = Arc::as_ptr(&set.0);
    let taken = POOL.with(|p| {
        let mut p = p.borrow_mut();
        p.retain(|e| e.set.strong_count() > 0);
        p.iter()
            .position(|e| Weak::as_ptr(&e.set) == key)
            .map(|i| p.swap_remove(i).backend)
    });
    let mut backend = match taken {
        Some(b) => b,
        None => FmuBackend::new(set)?,
    };
    let r = f(&mut backend);
    if !matches!(r, Err(Error::Fmu { .. })) {
        POOL.with(|p| {
            p.borrow_mut().push(PoolEntry {
                set: Arc::downgrade(&set.0),
                backend,
            })
        });
    }
    r
}
