//! Signals: the volatile, typed values programs exchange through CoppeliaSim — the twin's copy
//! of the store CoppeliaSim 4.x keeps behind both forms of the API.
//!
//! Followed from CoppeliaSim's own sources (CoppeliaRobotics/coppeliaSimLib at c7b6447,
//! `simInternal.cpp`, `simInternal-old.cpp`, `customData.cpp`) and manual (`properties.htm`):
//! - A signal is a property named `signal.<name>` of a target: the application
//!   (`sim.handle_app`), the scene (`sim.handle_scene`) or a scene object (its handle). Each
//!   target has its own signals.
//! - A signal has one type: setting `signal.x` with another type replaces the old value
//!   ("make sure that same-name data of other types is cleared beforehand"); reading it with
//!   another type's getter fails, unless `noError` asks for nil instead.
//! - The older functions are the same store under fixed names: `sim.setFloatSignal("x", v)` is a
//!   float property `signal.FLEGACY.x` of the scene, `setInt32Signal` an int `signal.ILEGACY.x`,
//!   `setStringSignal` a buffer `signal.SLEGACY.x`; so a legacy float signal can also be read as
//!   `sim.getFloatProperty(sim.handle_scene, "signal.FLEGACY.x")`, and `signal.x` set through a
//!   property is *not* the legacy signal `x`.
//! - "If the script state that created/modified a signal is destroyed, then that signal is
//!   automatically removed" (manual). A remote client's calls run in the ZMQ remote API add-on's
//!   script, which lives as long as CoppeliaSim (it is not a simulation script): signals set by
//!   clients survive the simulation's stop and are seen by every client, until they are removed
//!   or the server goes away. The twin keeps them the same way: [`Signals`] lives in the twin's
//!   state, shared by all clients, untouched by start and stop.
//!
//! `customData.<name>` properties (persistent in CoppeliaSim, saved with the scene) are kept in the
//! same store: within one twin session they behave alike.

use std::collections::BTreeMap;

/// The most signals the twin keeps at once (each costs memory until removed; a program needs a
/// handful).
pub const MAX_SIGNALS: usize = 4096;

/// Whose property a signal is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Target {
    /// `sim.handle_app` (-13).
    App,
    /// `sim.handle_scene` (-12).
    Scene,
    /// A scene object, by handle.
    Object(i64),
}

/// A property's type, as the `set<Type>Property` / `get<Type>Property` functions name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PropertyType {
    Bool,
    Int,
    Long,
    Float,
    String,
    Buffer,
    IntArray,
    FloatArray,
}

impl PropertyType {
    /// The word in the function names (`Float` in `sim.getFloatProperty`).
    pub fn name(self) -> &'static str {
        match self {
            PropertyType::Bool => "Bool",
            PropertyType::Int => "Int",
            PropertyType::Long => "Long",
            PropertyType::Float => "Float",
            PropertyType::String => "String",
            PropertyType::Buffer => "Buffer",
            PropertyType::IntArray => "IntArray",
            PropertyType::FloatArray => "FloatArray",
        }
    }

    /// `sim.propertytype_*` (simConst.h).
    pub fn code(self) -> i64 {
        match self {
            PropertyType::Bool => 0,
            PropertyType::Int => 1,
            PropertyType::Long => 2,
            PropertyType::Float => 3,
            PropertyType::String => 4,
            PropertyType::Buffer => 5,
            PropertyType::IntArray => 13,
            PropertyType::FloatArray => 14,
        }
    }
}

/// A signal's value.
#[derive(Debug, Clone, PartialEq)]
pub enum SignalValue {
    Bool(bool),
    /// 32 bits in CoppeliaSim (`setIntProperty`, `setInt32Signal`).
    Int(i32),
    Long(i64),
    Float(f64),
    String(String),
    /// Raw bytes (`setBufferProperty`, and what `setStringSignal` stores).
    Buffer(Vec<u8>),
    IntArray(Vec<i32>),
    FloatArray(Vec<f64>),
}

impl SignalValue {
    pub fn property_type(&self) -> PropertyType {
        match self {
            SignalValue::Bool(_) => PropertyType::Bool,
            SignalValue::Int(_) => PropertyType::Int,
            SignalValue::Long(_) => PropertyType::Long,
            SignalValue::Float(_) => PropertyType::Float,
            SignalValue::String(_) => PropertyType::String,
            SignalValue::Buffer(_) => PropertyType::Buffer,
            SignalValue::IntArray(_) => PropertyType::IntArray,
            SignalValue::FloatArray(_) => PropertyType::FloatArray,
        }
    }

    pub fn as_f64(&self) -> Option<f64> {
        match self {
            SignalValue::Float(x) => Some(*x),
            _ => None,
        }
    }

    pub fn as_f64_slice(&self) -> Option<&[f64]> {
        match self {
            SignalValue::FloatArray(xs) => Some(xs),
            _ => None,
        }
    }

    /// Bytes the value keeps in memory (for the store's bound).
    fn size(&self) -> usize {
        match self {
            SignalValue::String(s) => s.len(),
            SignalValue::Buffer(b) => b.len(),
            SignalValue::IntArray(v) => v.len() * 4,
            SignalValue::FloatArray(v) => v.len() * 8,
            _ => 8,
        }
    }
}

/// The prefix of every signal property.
pub const SIGNAL_PREFIX: &str = "signal.";
/// The prefix of custom data properties (kept in the same store).
pub const CUSTOM_DATA_PREFIX: &str = "customData.";

/// Where the legacy functions keep their signals (`sim.setFloatSignal("x")` is
/// `signal.FLEGACY.x` of the scene).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legacy {
    Float,
    Int32,
    String,
}

impl Legacy {
    /// The full property name of legacy signal `name`.
    pub fn property(self, name: &str) -> String {
        let tag = match self {
            Legacy::Float => "FLEGACY.",
            Legacy::Int32 => "ILEGACY.",
            Legacy::String => "SLEGACY.",
        };
        format!("{SIGNAL_PREFIX}{tag}{name}")
    }
}

/// Why a property could not be set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StoreError {
    /// [`MAX_SIGNALS`] are kept already, or their values hold [`MAX_SIGNAL_BYTES`].
    Full,
}

/// The most bytes all values together may hold.
pub const MAX_SIGNAL_BYTES: usize = 64 << 20;

/// All signals (and custom data) of the twin, by target and full property name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Signals {
    map: BTreeMap<(Target, String), SignalValue>,
    bytes: usize,
}

impl Signals {
    /// A property by target and full name (`signal.odolab.pose`).
    pub fn get(&self, target: Target, name: &str) -> Option<&SignalValue> {
        self.map.get(&(target, name.to_owned()))
    }

    /// A signal of the scene by its name without the prefix: `scene("odolab.pose")` is what
    /// `sim.setFloatArrayProperty(sim.handle_scene, "signal.odolab.pose", …)` set.
    pub fn scene(&self, name: &str) -> Option<&SignalValue> {
        self.get(Target::Scene, &format!("{SIGNAL_PREFIX}{name}"))
    }

    /// A legacy float signal (`sim.setFloatSignal(name, v)`).
    pub fn legacy_float(&self, name: &str) -> Option<f64> {
        self.get(Target::Scene, &Legacy::Float.property(name))
            .and_then(SignalValue::as_f64)
    }

    /// A legacy int32 signal (`sim.setInt32Signal(name, v)`).
    pub fn legacy_int32(&self, name: &str) -> Option<i32> {
        match self.get(Target::Scene, &Legacy::Int32.property(name)) {
            Some(SignalValue::Int(i)) => Some(*i),
            _ => None,
        }
    }

    /// A legacy string signal (`sim.setStringSignal(name, v)`), as bytes.
    pub fn legacy_string(&self, name: &str) -> Option<&[u8]> {
        match self.get(Target::Scene, &Legacy::String.property(name)) {
            Some(SignalValue::Buffer(b)) => Some(b),
            _ => None,
        }
    }

    /// Sets (creates or replaces, whatever its old type) a property.
    pub fn set(
        &mut self,
        target: Target,
        name: &str,
        value: SignalValue,
    ) -> Result<(), StoreError> {
        let key = (target, name.to_owned());
        let old = self.map.get(&key).map_or(0, |v| v.size() + name.len());
        let new = value.size() + name.len();
        if (old == 0 && self.map.len() >= MAX_SIGNALS) || self.bytes - old + new > MAX_SIGNAL_BYTES
        {
            return Err(StoreError::Full);
        }
        self.bytes = self.bytes - old + new;
        self.map.insert(key, value);
        Ok(())
    }

    /// Removes a property; returns whether it existed.
    pub fn remove(&mut self, target: Target, name: &str) -> bool {
        match self.map.remove(&(target, name.to_owned())) {
            Some(v) => {
                self.bytes -= v.size() + name.len();
                true
            }
            None => false,
        }
    }

    /// Every property, in a stable order.
    pub fn iter(&self) -> impl Iterator<Item = (Target, &str, &SignalValue)> {
        self.map.iter().map(|((t, n), v)| (*t, n.as_str(), v))
    }

    pub fn len(&self) -> usize {
        self.map.len()
    }

    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_value_per_name_and_target_and_legacy_names_are_properties() {
        let mut s = Signals::default();
        s.set(Target::Scene, "signal.x", SignalValue::Int(3))
            .unwrap();
        s.set(Target::Scene, "signal.x", SignalValue::Float(1.5))
            .unwrap();
        assert_eq!(s.scene("x"), Some(&SignalValue::Float(1.5)));
        assert_eq!(s.len(), 1, "a new type replaces the old value");
        s.set(Target::App, "signal.x", SignalValue::Bool(true))
            .unwrap();
        assert_eq!(s.len(), 2, "the app's signal x is another one");
        s.set(
            Target::Scene,
            &Legacy::Float.property("x"),
            SignalValue::Float(2.0),
        )
        .unwrap();
        assert_eq!(s.legacy_float("x"), Some(2.0));
        assert_eq!(
            s.get(Target::Scene, "signal.FLEGACY.x"),
            Some(&SignalValue::Float(2.0))
        );
        assert!(s.remove(Target::Scene, "signal.x"));
        assert!(!s.remove(Target::Scene, "signal.x"));
        assert_eq!(s.legacy_float("x"), Some(2.0));
        assert_eq!(
            s.bytes,
            s.iter().map(|(_, n, v)| n.len() + v.size()).sum::<usize>()
        );
    }

    #[test]
    fn the_store_is_bounded() {
        let mut s = Signals::default();
        for i in 0..MAX_SIGNALS {
            s.set(Target::Scene, &format!("signal.{i}"), SignalValue::Int(1))
                .unwrap();
        }
        assert_eq!(
            s.set(Target::Scene, "signal.more", SignalValue::Int(1)),
            Err(StoreError::Full)
        );
        // Replacing an existing one is still fine.
        s.set(Target::Scene, "signal.7", SignalValue::Float(7.0))
            .unwrap();
        let big = SignalValue::Buffer(vec![0; MAX_SIGNAL_BYTES]);
        assert_eq!(s.set(Target::Scene, "signal.7", big), Err(StoreError::Full));
    }
}
