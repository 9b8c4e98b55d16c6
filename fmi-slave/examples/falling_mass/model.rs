//! A falling mass with drag (an enumeration parameter), thrust input and a ground contact:
//! the model file a model crate writes — a variable table and a few lines of behaviour.

use fmi_slave::{
    Causality as C, DefaultExperiment, EnumItem, EnumerationType, Initial, Model, ModelInfo, StateError, StateReader,
    StateWriter, Value, VarType, Variability as V, Variable,
};

/// Drag law.
pub static DRAG: EnumerationType = EnumerationType {
    name: "DragLaw",
    description: "How air resistance depends on the speed",
    items: &[
        EnumItem {
            name: "none",
            description: "No drag",
        },
        EnumItem {
            name: "linear",
            description: "F = -k v",
        },
        EnumItem {
            name: "quadratic",
            description: "F = -k v |v|",
        },
    ],
};

pub const VR_H: u32 = 1;
pub const VR_V: u32 = 2;
pub const VR_G: u32 = 3;
pub const VR_MASS: u32 = 4;
pub const VR_DRAG: u32 = 5;
pub const VR_THRUST: u32 = 6;
pub const VR_STEPS: u32 = 7;
pub const VR_LANDED: u32 = 8;
pub const VR_WEIGHT: u32 = 9;
pub const VR_ENABLED: u32 = 10;
pub const VR_K: u32 = 11;

pub const VARIABLES: &[Variable] = &[
    Variable::time(0),
    Variable::new("h", VR_H, VarType::Float64, C::Output, V::Continuous)
        .initial(Initial::Exact)
        .unit("m")
        .description("Height <above> ground & \"sea\""),
    Variable::new("v", VR_V, VarType::Float64, C::Output, V::Continuous)
        .initial(Initial::Exact)
        .unit("m/s")
        .description("Vertical speed, up positive"),
    Variable::new("g", VR_G, VarType::Float64, C::Parameter, V::Fixed)
        .unit("m/s2")
        .min(0.0)
        .max(100.0)
        .description("Gravity"),
    Variable::new("mass", VR_MASS, VarType::Float64, C::Parameter, V::Tunable)
        .unit("kg")
        .min(0.1)
        .max(100.0)
        .description("Mass"),
    Variable::new("drag", VR_DRAG, VarType::Enumeration(&DRAG), C::Parameter, V::Fixed).description("Drag law"),
    Variable::new("thrust", VR_THRUST, VarType::Float64, C::Input, V::Continuous)
        .unit("N")
        .description("Upward thrust"),
    Variable::new("steps", VR_STEPS, VarType::Int32, C::Output, V::Discrete).description("Number of steps taken"),
    Variable::new("landed", VR_LANDED, VarType::Boolean, C::Output, V::Discrete).description("Touched the ground"),
    Variable::new("weight", VR_WEIGHT, VarType::Float64, C::CalculatedParameter, V::Fixed)
        .unit("N")
        .description("mass * g"),
    Variable::new("enabled", VR_ENABLED, VarType::Boolean, C::Parameter, V::Fixed)
        .description("Whether the mass moves at all"),
    Variable::new("k", VR_K, VarType::Float64, C::Parameter, V::Fixed)
        .unit("kg/s")
        .min(0.0)
        .description("Drag coefficient"),
];

/// The model state: a plain value.
#[derive(Debug, Clone, PartialEq)]
pub struct FallingMass {
    pub h: f64,
    pub v: f64,
    pub g: f64,
    pub mass: f64,
    pub drag: i32,
    pub thrust: f64,
    pub steps: i32,
    pub landed: bool,
    pub weight: f64,
    pub enabled: bool,
    pub k: f64,
}

impl Default for FallingMass {
    fn default() -> Self {
        FallingMass {
            h: 10.0,
            v: 0.0,
            g: 9.81,
            mass: 1.0,
            drag: 1,
            thrust: 0.0,
            steps: 0,
            landed: false,
            weight: 9.81,
            enabled: true,
            k: 0.1,
        }
    }
}

impl Model for FallingMass {
    const INFO: ModelInfo = ModelInfo {
        model_name: "FallingMass",
        model_identifier: "falling_mass",
        description: "A falling mass (fmi-slave test model)",
        generation_tool: "fmi-slave",
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 2.0,
            step_size: 0.01,
        },
    };
    const VARIABLES: &'static [Variable] = VARIABLES;

    fn get(&self, vr: u32) -> Value {
        match vr {
            VR_H => Value::Float64(self.h),
            VR_V => Value::Float64(self.v),
            VR_G => Value::Float64(self.g),
            VR_MASS => Value::Float64(self.mass),
            VR_DRAG => Value::Enumeration(self.drag),
            VR_THRUST => Value::Float64(self.thrust),
            VR_STEPS => Value::Int32(self.steps),
            VR_LANDED => Value::Boolean(self.landed),
            VR_WEIGHT => Value::Float64(self.weight),
            VR_ENABLED => Value::Boolean(self.enabled),
            _ => Value::Float64(self.k),
        }
    }

    fn set(&mut self, vr: u32, value: Value) {
        match (vr, value) {
            // outputs with initial = exact: settable before initialization ends
            (VR_H, Value::Float64(x)) => self.h = x,
            (VR_V, Value::Float64(x)) => self.v = x,
            (VR_G, Value::Float64(x)) => self.g = x,
            (VR_MASS, Value::Float64(x)) => self.mass = x,
            (VR_DRAG, Value::Enumeration(i)) => self.drag = i,
            (VR_THRUST, Value::Float64(x)) => self.thrust = x,
            (VR_ENABLED, Value::Boolean(b)) => self.enabled = b,
            (VR_K, Value::Float64(x)) => self.k = x,
            _ => {}
        }
    }

    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        if self.drag != 1 && self.k == 0.0 {
            return Err("drag law needs k > 0".into());
        }
        self.weight = self.mass * self.g;
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), String> {
        if self.thrust == 666.0 {
            panic!("the devil's thrust");
        }
        if self.thrust < 0.0 {
            return Err(format!("negative thrust {}", self.thrust));
        }
        if !self.enabled || self.landed {
            self.steps += 1;
            return Ok(());
        }
        let drag = match self.drag {
            2 => -self.k * self.v,
            3 => -self.k * self.v * self.v.abs(),
            _ => 0.0,
        };
        let a = (self.thrust + drag) / self.mass - self.g;
        let v = self.v + a * h;
        let height = self.h + v * h;
        // Legal but huge inputs and steps overflow: fail and keep the state, never store an
        // infinity (the fuzzer checks that every value read is finite).
        if !(v.is_finite() && height.is_finite()) {
            return Err(format!("the step overflows: v = {v}, h = {height}"));
        }
        self.steps += 1;
        self.v = v;
        self.h = height;
        if self.h <= 0.0 {
            self.h = 0.0;
            self.v = 0.0;
            self.landed = true;
        }
        Ok(())
    }

    fn save(&self, w: &mut StateWriter) {
        for x in [self.h, self.v, self.g, self.mass, self.thrust, self.weight, self.k] {
            w.f64(x);
        }
        w.i32(self.drag);
        w.i32(self.steps);
        w.bool(self.landed);
        w.bool(self.enabled);
    }

    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError> {
        let m = FallingMass {
            h: r.f64()?,
            v: r.f64()?,
            g: r.f64()?,
            mass: r.f64()?,
            thrust: r.f64()?,
            weight: r.f64()?,
            k: r.f64()?,
            drag: r.i32()?,
            steps: r.i32()?,
            landed: r.bool()?,
            enabled: r.bool()?,
        };
        if !(1..=3).contains(&m.drag) {
            return Err(StateError(format!("drag law {} out of range", m.drag)));
        }
        // The layer calls `load` only for initialized models: refuse what
        // `exit_initialization` refuses, as a real model does.
        if m.drag != 1 && m.k == 0.0 {
            return Err(StateError("drag law needs k > 0".into()));
        }
        Ok(m)
    }
}
