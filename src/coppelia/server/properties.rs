//! `sim.set<Type>Property` / `sim.get<Type>Property` / `sim.removeProperty` for signals (and
//! custom data), and the older `sim.setFloatSignal` family over the same store — see
//! [`super::signals`] for the semantics taken from CoppeliaSim.
//!
//! As CoppeliaSim's Lua functions do (`luaScriptFunctions.cpp`): the target is an integer, the
//! name a string, the value checked for its type; an options map `{noError = true}` after them
//! turns a failure into nil (getters) or nothing (setters, `removeProperty`). Errors read
//! `'<name>' property is unknown.`, `target does not exist.` as CoppeliaSim's do.

use super::args::Args;
use super::clients::WaitUntil;
use super::signals::{
    CUSTOM_DATA_PREFIX, Legacy, PropertyType, SIGNAL_PREFIX, SignalValue, StoreError, Target,
};
use super::state::TwinState;
use crate::coppelia::codec::{Value, int, text};
use crate::coppelia::consts;

/// The property and signal functions the twin serves.
pub const FUNCTIONS: &[&str] = &[
    "setBoolProperty",
    "getBoolProperty",
    "setIntProperty",
    "getIntProperty",
    "setLongProperty",
    "getLongProperty",
    "setFloatProperty",
    "getFloatProperty",
    "setStringProperty",
    "getStringProperty",
    "setBufferProperty",
    "getBufferProperty",
    "setIntArrayProperty",
    "getIntArrayProperty",
    "setFloatArrayProperty",
    "getFloatArrayProperty",
    "setProperty",
    "getProperty",
    "removeProperty",
    "setFloatSignal",
    "getFloatSignal",
    "clearFloatSignal",
    "setInt32Signal",
    "getInt32Signal",
    "clearInt32Signal",
    "setStringSignal",
    "getStringSignal",
    "clearStringSignal",
    "setBufferSignal",
    "getBufferSignal",
    "clearBufferSignal",
];

/// Runs property or signal function `name`; `None` if it is not one.
pub fn call(state: &mut TwinState, args: &Args, name: &str) -> Option<Result<Vec<Value>, String>> {
    let typed = |t: &str| {
        PROPERTY_TYPES
            .iter()
            .find(|(n, _)| *n == t)
            .map(|(_, p)| *p)
    };
    let result = if let Some(t) = name
        .strip_prefix("set")
        .and_then(|r| r.strip_suffix("Property"))
    {
        if t.is_empty() {
            set_any(state, args)
        } else {
            set(state, args, typed(t)?)
        }
    } else if let Some(t) = name
        .strip_prefix("get")
        .and_then(|r| r.strip_suffix("Property"))
    {
        get(
            state,
            args,
            if t.is_empty() { None } else { Some(typed(t)?) },
        )
    } else if name == "removeProperty" {
        remove(state, args)
    } else {
        legacy(state, args, name)?
    };
    Some(result)
}

const PROPERTY_TYPES: &[(&str, PropertyType)] = &[
    ("Bool", PropertyType::Bool),
    ("Int", PropertyType::Int),
    ("Long", PropertyType::Long),
    ("Float", PropertyType::Float),
    ("String", PropertyType::String),
    ("Buffer", PropertyType::Buffer),
    ("IntArray", PropertyType::IntArray),
    ("FloatArray", PropertyType::FloatArray),
];

/// The target at argument 0: the app, the scene or an object of the scene.
fn target(args: &Args, state: &TwinState) -> Result<Target, String> {
    target_at(args, 0, state)
}

/// The target at argument `i`.
pub(super) fn target_at(args: &Args, i: usize, state: &TwinState) -> Result<Target, String> {
    match args.int(i)? {
        consts::HANDLE_APP => Ok(Target::App),
        consts::HANDLE_SCENE => Ok(Target::Scene),
        h if state.model.by_handle(h).is_some() => Ok(Target::Object(h)),
        _ => Err(args.error("target does not exist.")),
    }
}

/// The property name at argument 1, if it is one the twin keeps.
fn property_name(args: &Args) -> Result<String, String> {
    let name = args.string(1)?;
    let rest = name
        .strip_prefix(SIGNAL_PREFIX)
        .or_else(|| name.strip_prefix(CUSTOM_DATA_PREFIX));
    match rest {
        Some(r) if !r.is_empty() => Ok(name),
        _ => Err(args.error(format!(
            "'{name}' property is unknown. (The odolab twin does not simulate this property; \
             it keeps signal.* and customData.* properties.)"
        ))),
    }
}

/// The value at `i`, read as a property of type `t`.
fn value_of(args: &Args, i: usize, t: PropertyType) -> Result<SignalValue, String> {
    Ok(match t {
        PropertyType::Bool => SignalValue::Bool(args.boolean(i)?),
        PropertyType::Int => SignalValue::Int(args.int32(i)?),
        PropertyType::Long => SignalValue::Long(args.int(i)?),
        PropertyType::Float => SignalValue::Float(args.number(i)?),
        PropertyType::String => SignalValue::String(args.string(i)?),
        PropertyType::Buffer => SignalValue::Buffer(args.bytes(i)?),
        PropertyType::IntArray => SignalValue::IntArray(args.int32s(i)?),
        PropertyType::FloatArray => SignalValue::FloatArray(args.numbers(i)?),
    })
}

/// The type a value sent to `sim.setProperty` without a type has.
fn infer(args: &Args, i: usize) -> Result<SignalValue, String> {
    let t = match args.present(i) {
        Some(Value::Bool(_)) => PropertyType::Bool,
        Some(Value::Integer(_)) => PropertyType::Long,
        Some(Value::Float(_)) => PropertyType::Float,
        Some(Value::Text(_)) => PropertyType::String,
        Some(Value::Bytes(_)) => PropertyType::Buffer,
        Some(Value::Array(_)) => PropertyType::FloatArray,
        _ => {
            return Err(args.wrong_type(
                i,
                "a boolean, a number, a string, a buffer or an array of numbers",
            ));
        }
    };
    value_of(args, i, t)
}

/// What `sim.waitForSignal` returns once its signal exists (None: not yet): the property's
/// value, or for a legacy name `getInt32Signal(n) or getFloatSignal(n) or getStringSignal(n)`.
pub(super) fn awaited_signal(state: &TwinState, until: &WaitUntil) -> Option<Value> {
    match until {
        // Lua's `if retVal then break end`: a signal that is `false` is waited past too.
        WaitUntil::Signal(target, property) => state
            .signals
            .get(*target, property)
            .map(to_wire)
            .filter(|v| *v != Value::Bool(false)),
        WaitUntil::LegacySignal(name) => {
            let s = &state.signals;
            s.legacy_int32(name)
                .map(|i| int(i64::from(i)))
                .or_else(|| s.legacy_float(name).map(Value::Float))
                .or_else(|| {
                    s.legacy_string(name).map(|b| match std::str::from_utf8(b) {
                        Ok(t) => text(t),
                        Err(_) => Value::Bytes(b.to_vec()),
                    })
                })
        }
        _ => None,
    }
}

fn to_wire(value: &SignalValue) -> Value {
    match value {
        SignalValue::Bool(b) => Value::Bool(*b),
        SignalValue::Int(i) => int(i64::from(*i)),
        SignalValue::Long(i) => int(*i),
        SignalValue::Float(x) => Value::Float(*x),
        SignalValue::String(s) => text(s),
        SignalValue::Buffer(b) => Value::Bytes(b.clone()),
        SignalValue::IntArray(v) => Value::Array(v.iter().map(|&i| int(i64::from(i))).collect()),
        SignalValue::FloatArray(v) => Value::Array(v.iter().map(|&x| Value::Float(x)).collect()),
    }
}

fn store(
    state: &mut TwinState,
    args: &Args,
    target: Target,
    name: &str,
    value: SignalValue,
) -> Result<(), String> {
    state
        .signals
        .set(target, name, value)
        .map_err(|StoreError::Full| {
            args.error(format!(
                "cannot set '{name}': the odolab twin keeps at most {} signals of {} MiB in \
                 all; remove some first (sim.removeProperty).",
                super::signals::MAX_SIGNALS,
                super::signals::MAX_SIGNAL_BYTES >> 20
            ))
        })
}

/// `sim.set<T>Property(target, name, value, options)`.
fn set(state: &mut TwinState, args: &Args, t: PropertyType) -> Result<Vec<Value>, String> {
    args.count(3, 4)?;
    let no_error = args.no_error(3);
    let result = (|| {
        let target = target(args, state)?;
        let name = property_name(args)?;
        let value = value_of(args, 2, t)?;
        store(state, args, target, &name, value)
    })();
    swallow(result, no_error)
}

/// `sim.setProperty(target, name, value, type)`: the type given, or the value's own.
fn set_any(state: &mut TwinState, args: &Args) -> Result<Vec<Value>, String> {
    args.count(3, 4)?;
    let target = target(args, state)?;
    let name = property_name(args)?;
    let value = match args.present(3) {
        None => infer(args, 2)?,
        Some(_) => {
            let code = args.int(3)?;
            let t = PROPERTY_TYPES
                .iter()
                .map(|(_, t)| *t)
                .find(|t| t.code() == code)
                .ok_or_else(|| {
                    args.error(format!(
                        "property type {code} is not one the odolab twin keeps (bool, int, \
                         long, float, string, buffer, intarray, floatarray)."
                    ))
                })?;
            value_of(args, 2, t)?
        }
    };
    store(state, args, target, &name, value)?;
    Ok(vec![])
}

/// `sim.get<T>Property(target, name, options)`, or `sim.getProperty` (`t` None: any type).
fn get(state: &TwinState, args: &Args, t: Option<PropertyType>) -> Result<Vec<Value>, String> {
    args.count(2, 3)?;
    let no_error = args.no_error(2);
    let result = (|| {
        let target = target(args, state)?;
        let name = property_name(args)?;
        match state.signals.get(target, &name) {
            None => Err(args.error(format!("'{name}' property is unknown."))),
            Some(v) if t.is_some_and(|t| t != v.property_type()) => Err(args.error(format!(
                "'{name}' property type mismatch (it holds a {} property).",
                v.property_type().name().to_lowercase()
            ))),
            Some(v) => Ok(to_wire(v)),
        }
    })();
    match result {
        Ok(v) => Ok(vec![v]),
        Err(_) if no_error => Ok(vec![Value::Null]),
        Err(e) => Err(e),
    }
}

/// `sim.removeProperty(target, name, options)`.
fn remove(state: &mut TwinState, args: &Args) -> Result<Vec<Value>, String> {
    args.count(2, 3)?;
    let no_error = args.no_error(2);
    let result = (|| {
        let target = target(args, state)?;
        let name = property_name(args)?;
        if state.signals.remove(target, &name) {
            Ok(())
        } else {
            Err(args.error(format!("'{name}' property is unknown.")))
        }
    })();
    swallow(result, no_error)
}

fn swallow(result: Result<(), String>, no_error: bool) -> Result<Vec<Value>, String> {
    match result {
        Ok(()) => Ok(vec![]),
        Err(_) if no_error => Ok(vec![]),
        Err(e) => Err(e),
    }
}

/// The older functions: `sim.setFloatSignal(name, v)`, `sim.getFloatSignal(name)` (nil when
/// there is none), `sim.clearFloatSignal(name)` (nothing when there is none), and the same
/// for Int32, String and Buffer (sim-1's buffer signals are its string signals).
fn legacy(state: &mut TwinState, args: &Args, name: &str) -> Option<Result<Vec<Value>, String>> {
    let (verb, rest) = ["set", "get", "clear"]
        .iter()
        .find_map(|v| name.strip_prefix(v).map(|r| (*v, r)))?;
    let (kind, as_buffer) = match rest.strip_suffix("Signal")? {
        "Float" => (Legacy::Float, false),
        "Int32" => (Legacy::Int32, false),
        "String" => (Legacy::String, false),
        "Buffer" => (Legacy::String, true),
        _ => return None,
    };
    Some((|| {
        let count = if verb == "set" { 2 } else { 1 };
        args.count(count, count)?;
        let property = kind.property(&args.string(0)?);
        match verb {
            "set" => {
                let value = match kind {
                    Legacy::Float => SignalValue::Float(args.number(1)?),
                    Legacy::Int32 => SignalValue::Int(args.int32(1)?),
                    Legacy::String => SignalValue::Buffer(args.bytes(1)?),
                };
                store(state, args, Target::Scene, &property, value)?;
                Ok(vec![])
            }
            "get" => Ok(vec![
                match (state.signals.get(Target::Scene, &property), kind) {
                    (Some(SignalValue::Float(x)), Legacy::Float) => Value::Float(*x),
                    (Some(SignalValue::Int(i)), Legacy::Int32) => int(i64::from(*i)),
                    // `string signalValue = sim.getStringSignal(…)`: the add-on sends it as
                    // text; bytes that are not UTF-8 go as a byte string (CoppeliaSim would
                    // send invalid text). `getBufferSignal` returns a buffer.
                    (Some(SignalValue::Buffer(b)), Legacy::String) => {
                        match (as_buffer, std::str::from_utf8(b)) {
                            (false, Ok(s)) => text(s),
                            _ => Value::Bytes(b.clone()),
                        }
                    }
                    _ => Value::Null,
                },
            ]),
            _ => {
                state.signals.remove(Target::Scene, &property);
                Ok(vec![])
            }
        }
    })())
}
