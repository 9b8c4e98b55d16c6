//! Value references to variables in O(1): an open-addressing hash table of a model's variable
//! table, computed at compile time (an associated `const` per model type), with each variable's
//! [`may_set`](crate::state::may_set) decision for every state tabulated beside it. Every get
//! and set looks up each of its value references here, so the per-step path neither scans
//! the table nor re-derives a variable's settability; the messages of a refused call are
//! still written by the full checks.

use std::marker::PhantomData;

use crate::model::{Model, Variable};
use crate::state::{settable_in, State, StateSet};

/// The most variables a model may declare ([`crate::check_table`] refuses more).
pub const MAX_VARIABLES: usize = 512;

/// Slots of the table: a power of two, at least twice [`MAX_VARIABLES`], so that the table is
/// at most half full and every probe sequence ends at an empty slot within a few steps.
const SLOTS: usize = 2 * MAX_VARIABLES;
const SLOT_BITS: u32 = SLOTS.trailing_zeros();
const EMPTY: u16 = u16::MAX;

/// One slot: a value reference, the index of its variable in `M::VARIABLES` (EMPTY: a free
/// slot) and the states in which the variable may be set.
#[derive(Debug, Clone, Copy)]
struct Slot {
    vr: u32,
    index: u16,
    settable: StateSet,
}

const FREE: Slot = Slot {
    vr: 0,
    index: EMPTY,
    settable: StateSet::EMPTY,
};

/// The first slot probed for `vr` (Fibonacci hashing: consecutive value references spread
/// over the table).
const fn home(vr: u32) -> usize {
    (vr.wrapping_mul(0x9E37_79B9) >> (32 - SLOT_BITS)) as usize
}

/// The states in which `var` may be set.
const fn settable(var: &Variable) -> StateSet {
    let mut set = StateSet::EMPTY;
    let mut i = 0;
    while i < State::ALL.len() {
        if settable_in(var, State::ALL[i]) {
            set = set.with(State::ALL[i]);
        }
        i += 1;
    }
    set
}

/// Builds the table of `vars`. A value reference listed twice keeps its first variable (as a
/// scan of the table would find it); past [`MAX_VARIABLES`] variables the rest is left out
/// (both are table errors [`crate::check_table`] reports, so no instance ever uses such a
/// table).
const fn build(vars: &[Variable]) -> [Slot; SLOTS] {
    let mut slots = [FREE; SLOTS];
    let mut i = 0;
    while i < vars.len() && i < MAX_VARIABLES {
        let vr = vars[i].vr;
        let mut s = home(vr);
        loop {
            if slots[s].index == EMPTY {
                slots[s] = Slot {
                    vr,
                    index: i as u16,
                    settable: settable(&vars[i]),
                };
                break;
            }
            if slots[s].vr == vr {
                break;
            }
            s = (s + 1) % SLOTS;
        }
        i += 1;
    }
    slots
}

/// The variable of `vars` with value reference `vr` in `table` (built from `vars`).
#[inline]
fn find_in(table: &[Slot; SLOTS], vars: &'static [Variable], vr: u32) -> Option<(&'static Variable, StateSet)> {
    let mut s = home(vr);
    loop {
        let slot = table[s];
        if slot.index == EMPTY {
            return None;
        }
        if slot.vr == vr {
            return Some((&vars[usize::from(slot.index)], slot.settable));
        }
        s = (s + 1) % SLOTS;
    }
}

/// The lookup table of model `M`.
pub struct Lookup<M>(PhantomData<M>);

impl<M: Model> Lookup<M> {
    const TABLE: &'static [Slot; SLOTS] = &build(M::VARIABLES);

    /// The variable with value reference `vr` and the states in which it may be set, if `M`
    /// declares it.
    #[inline]
    pub fn find(vr: u32) -> Option<(&'static Variable, StateSet)> {
        find_in(Self::TABLE, M::VARIABLES, vr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Causality, VarType, Variability};
    use crate::state::may_set;

    /// A table whose value references collide: `n` of them share one home slot, the next
    /// `n` the following slot (so probe runs overlap), plus sparse and extreme ones.
    fn colliding(n: usize) -> &'static [Variable] {
        let mut vrs: Vec<u32> = Vec::new();
        for target in [home(12345), (home(12345) + 1) % SLOTS] {
            vrs.extend((0..u32::MAX).filter(|&vr| home(vr) == target).take(n));
        }
        vrs.extend([0, u32::MAX, 4_000_000_000]);
        let names: Vec<&'static str> = (0..vrs.len()).map(|i| &*format!("v{i}").leak()).collect();
        let vars: Vec<Variable> = vrs
            .iter()
            .zip(names)
            .enumerate()
            .map(|(i, (&vr, name))| match i % 3 {
                0 => Variable::new(name, vr, VarType::Float64, Causality::Input, Variability::Continuous),
                1 => Variable::new(name, vr, VarType::Float64, Causality::Parameter, Variability::Tunable),
                _ => Variable::output(name, vr, "m", ""),
            })
            .collect();
        vars.leak()
    }

    #[test]
    fn finds_every_variable_and_nothing_else() {
        let vars = colliding(6);
        let table = build(vars);
        for v in vars {
            let (found, _) = find_in(&table, vars, v.vr).expect("declared");
            assert_eq!(found.name, v.name);
        }
        let declared: Vec<u32> = vars.iter().map(|v| v.vr).collect();
        for vr in (0..5000).chain([u32::MAX - 1, 4_000_000_001]) {
            if !declared.contains(&vr) {
                assert!(find_in(&table, vars, vr).is_none(), "vr {vr}");
            }
        }
    }

    #[test]
    fn a_repeated_value_reference_keeps_its_first_variable() {
        let mut vars = colliding(2).to_vec();
        let mut twin = vars[1];
        twin.name = "twin";
        vars.push(twin);
        let vars: &'static [Variable] = vars.leak();
        let (found, _) = find_in(&build(vars), vars, twin.vr).expect("declared");
        assert_eq!(found.name, vars[1].name);
    }

    /// A table one variable too large for the lookup (a const, as every model's table is:
    /// the lookup is built from it at compile time).
    #[allow(clippy::large_const_arrays)]
    const TOO_MANY: [Variable; MAX_VARIABLES + 1] = {
        let mut vars = [Variable::time(0); MAX_VARIABLES + 1];
        let mut i = 1;
        while i < vars.len() {
            vars[i] = Variable::output("y", i as u32, "m", "");
            i += 1;
        }
        vars
    };

    #[derive(Clone, Default)]
    struct TooMany;

    impl Model for TooMany {
        const INFO: crate::model::ModelInfo = crate::model::ModelInfo {
            model_name: "TooMany",
            model_identifier: "TooMany",
            description: "",
            generation_tool: "",
            default_experiment: crate::model::DefaultExperiment {
                start_time: 0.0,
                stop_time: 1.0,
                step_size: 0.1,
            },
        };
        const VARIABLES: &'static [Variable] = &TOO_MANY;
        fn get(&self, _: u32) -> crate::model::Value {
            crate::model::Value::Float64(0.0)
        }
        fn set(&mut self, _: u32, _: crate::model::Value) {}
        fn exit_initialization(&mut self, _: f64) -> Result<(), String> {
            Ok(())
        }
        fn do_step(&mut self, _: f64, _: f64) -> Result<(), String> {
            Ok(())
        }
        fn save(&self, _: &mut crate::serialize::StateWriter) {}
        fn load(_: &mut crate::serialize::StateReader<'_>) -> Result<Self, crate::serialize::StateError> {
            Ok(TooMany)
        }
    }

    #[test]
    fn a_table_too_large_for_the_lookup_is_refused() {
        let problems = crate::check_table::<TooMany>().unwrap_err();
        assert!(problems.contains("at most 512 are supported"), "{problems}");
        // The variables it could hold are still found (none is ever looked up: instantiate
        // refuses the table).
        assert_eq!(Lookup::<TooMany>::find(7).map(|(v, _)| v.vr), Some(7));
    }

    #[test]
    fn settable_states_are_may_set() {
        let vars = colliding(3);
        let table = build(vars);
        for v in vars {
            let (_, settable) = find_in(&table, vars, v.vr).expect("declared");
            for s in State::ALL {
                assert_eq!(settable.contains(s), may_set(v, s).is_ok(), "{} in {s}", v.name);
            }
        }
    }
}
