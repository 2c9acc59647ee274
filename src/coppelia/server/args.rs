//! A call's arguments, read and checked as CoppeliaSim's argument checks word it.

use super::model::Part;
use super::state::TwinState;
use crate::coppelia::codec::{Value, as_f64, as_i64, as_text, get, kind};
use crate::coppelia::consts;

/// A call's arguments, with CoppeliaSim-worded checks.
pub struct Args<'a> {
    pub func: &'a str,
    pub values: &'a [Value],
}

impl Args<'_> {
    pub fn error(&self, message: impl std::fmt::Display) -> String {
        format!("in {}: {message}", self.func)
    }

    pub fn count(&self, min: usize, max: usize) -> Result<(), String> {
        let n = self.values.len();
        if n < min {
            Err(self.error(format!("not enough arguments ({n} given, {min} expected).")))
        } else if n > max {
            Err(self.error(format!(
                "too many arguments ({n} given, at most {max} expected)."
            )))
        } else {
            Ok(())
        }
    }

    pub fn wrong_type(&self, i: usize, expected: &str) -> String {
        let got = self.values.get(i).map_or("nothing", kind);
        self.error(format!(
            "one of the function's argument type is not correct (argument {}: {expected} \
             expected, got {got}).",
            i + 1
        ))
    }

    pub fn present(&self, i: usize) -> Option<&Value> {
        self.values.get(i).filter(|v| !matches!(v, Value::Null))
    }

    pub fn int(&self, i: usize) -> Result<i64, String> {
        self.present(i)
            .and_then(as_i64)
            .ok_or_else(|| self.wrong_type(i, "an integer"))
    }

    pub fn int_or(&self, i: usize, default: i64) -> Result<i64, String> {
        match self.present(i) {
            None => Ok(default),
            Some(_) => self.int(i),
        }
    }

    pub fn number(&self, i: usize) -> Result<f64, String> {
        let x = self
            .present(i)
            .and_then(as_f64)
            .ok_or_else(|| self.wrong_type(i, "a number"))?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.error(format!("argument {} is not a finite number.", i + 1)))
        }
    }

    pub fn string(&self, i: usize) -> Result<String, String> {
        self.present(i)
            .and_then(as_text)
            .ok_or_else(|| self.wrong_type(i, "a string"))
    }

    /// Lua truthiness: everything but false and nil is true.
    pub fn truthy(&self, i: usize) -> bool {
        !matches!(
            self.values.get(i),
            None | Some(Value::Null) | Some(Value::Bool(false))
        )
    }

    /// An object handle that exists.
    pub fn object(&self, i: usize, state: &TwinState) -> Result<Part, String> {
        let h = self.int(i)?;
        state
            .model
            .by_handle(h)
            .map(|o| o.part)
            .ok_or_else(|| self.error(format!("object does not exist (handle {h}).")))
    }

    pub fn joint(&self, i: usize, state: &TwinState) -> Result<Part, String> {
        let part = self.object(i, state)?;
        if part.is_joint() {
            Ok(part)
        } else {
            Err(self.error("object is not a joint."))
        }
    }

    /// One of the two motors (0 left, 1 right). The caster's free joints are joints too, but
    /// passive ones the twin does not simulate: a joint function on them is an error naming
    /// why, never a made-up value.
    pub fn motor(&self, i: usize, state: &TwinState) -> Result<usize, String> {
        let part = self.joint(i, state)?;
        part.side().ok_or_else(|| {
            self.error(format!(
                "the odolab twin does not simulate the caster's free joints ({} is passive; the \
                 built-in simulator has no caster, so the twin holds it trailing straight \
                 behind the base, both joints at 0); it simulates the motors, {} and {}.",
                state.model.full_path(part),
                state.model.full_path(Part::LeftMotor),
                state.model.full_path(Part::RightMotor)
            ))
        })
    }

    /// A `relativeTo` handle: the world (-1, the default), the parent (-11) or an object.
    pub fn frame(&self, i: usize, of: Part, state: &TwinState) -> Result<Option<Part>, String> {
        match self.int_or(i, consts::HANDLE_WORLD)? {
            consts::HANDLE_WORLD => Ok(None),
            consts::HANDLE_PARENT => {
                let parent = state.model.parent_handle(of);
                Ok(state.model.by_handle(parent).map(|o| o.part))
            }
            _ => self.object(i, state).map(Some),
        }
    }
}

impl Args<'_> {
    /// The `noError` entry of an options map at `i` (CoppeliaSim ignores an argument there that
    /// is not a map: `if (luaWrap_lua_isnonbuffertable(L, 4))`).
    pub fn no_error(&self, i: usize) -> bool {
        match self.present(i) {
            Some(Value::Map(m)) => matches!(get(m, "noError"), Some(Value::Bool(true))),
            _ => false,
        }
    }

    /// A boolean (Lua's `lua_arg_bool`: true or false, nothing else).
    pub fn boolean(&self, i: usize) -> Result<bool, String> {
        match self.present(i) {
            Some(Value::Bool(b)) => Ok(*b),
            _ => Err(self.wrong_type(i, "a boolean")),
        }
    }

    /// A 32-bit integer (CoppeliaSim's `int`).
    pub fn int32(&self, i: usize) -> Result<i32, String> {
        let n = self.int(i)?;
        i32::try_from(n).map_err(|_| {
            self.error(format!(
                "argument {} ({n}) is out of the range of a 32-bit integer.",
                i + 1
            ))
        })
    }

    /// A string or a byte string, as bytes (a Lua string is either).
    pub fn bytes(&self, i: usize) -> Result<Vec<u8>, String> {
        match self.present(i) {
            Some(Value::Text(s)) => Ok(s.as_bytes().to_vec()),
            Some(Value::Bytes(b)) => Ok(b.clone()),
            _ => Err(self.wrong_type(i, "a string or a buffer")),
        }
    }

    /// An array of finite numbers (`float[]`).
    pub fn numbers(&self, i: usize) -> Result<Vec<f64>, String> {
        let Some(Value::Array(items)) = self.present(i) else {
            return Err(self.wrong_type(i, "an array of numbers"));
        };
        items
            .iter()
            .map(|v| as_f64(v).filter(|x| x.is_finite()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| {
                self.error(format!(
                    "argument {} is not an array of finite numbers.",
                    i + 1
                ))
            })
    }

    /// An array of 32-bit integers (`int[]`).
    pub fn int32s(&self, i: usize) -> Result<Vec<i32>, String> {
        let Some(Value::Array(items)) = self.present(i) else {
            return Err(self.wrong_type(i, "an array of integers"));
        };
        items
            .iter()
            .map(|v| as_i64(v).and_then(|n| i32::try_from(n).ok()))
            .collect::<Option<Vec<i32>>>()
            .ok_or_else(|| {
                self.error(format!(
                    "argument {} is not an array of 32-bit integers.",
                    i + 1
                ))
            })
    }
}
