//! CBOR as CoppeliaSim's ZMQ Remote API (protocol v2) puts it on the wire — the one codec shared
//! by odolab's client and by the `serve-sim` twin.
//!
//! Decoding is ciborium's. Encoding is done here, because the two sides need different float
//! widths and ciborium always picks the smallest: the official Python client sends every float as
//! float64, while CoppeliaSim's Lua encoder sends the smallest width that loses nothing.

pub use ciborium::Value;
use half::f16;

/// Function names that are protocol messages, not API calls.
pub const WAIT: &str = "_*wait*_";
pub const EXECUTED: &str = "_*executed*_";
pub const REPEAT: &str = "_*repeat*_";
pub const END: &str = "_*end*_";

/// The protocol version this codec speaks (sent as `ver` on a client's first message).
pub const PROTOCOL_VERSION: u64 = 2;

/// How floats are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Floats {
    /// Always float64, as the official Python client does.
    Double,
    /// Half, single or double: the smallest that gives the same f64 back (CoppeliaSim's replies).
    SmallestLossless,
}

/// Encodes one data item.
pub fn encode(value: &Value, floats: Floats) -> Vec<u8> {
    let mut out = Vec::with_capacity(64);
    write_value(&mut out, value, floats);
    out
}

fn write_value(out: &mut Vec<u8>, value: &Value, floats: Floats) {
    match value {
        Value::Integer(i) => {
            let n = i128::from(*i);
            if n >= 0 {
                write_head(out, 0, n as u64);
            } else {
                // CBOR stores a negative integer n as −1 − m; ciborium's range guarantees m fits.
                write_head(out, 1, (-1 - n) as u64);
            }
        }
        Value::Bytes(b) => {
            write_head(out, 2, b.len() as u64);
            out.extend_from_slice(b);
        }
        Value::Text(s) => {
            write_head(out, 3, s.len() as u64);
            out.extend_from_slice(s.as_bytes());
        }
        Value::Array(items) => {
            write_head(out, 4, items.len() as u64);
            for item in items {
                write_value(out, item, floats);
            }
        }
        Value::Map(pairs) => {
            write_head(out, 5, pairs.len() as u64);
            for (k, v) in pairs {
                write_value(out, k, floats);
                write_value(out, v, floats);
            }
        }
        Value::Tag(tag, inner) => {
            write_head(out, 6, *tag);
            write_value(out, inner, floats);
        }
        Value::Bool(b) => out.push(if *b { 0xf5 } else { 0xf4 }),
        Value::Null => out.push(0xf6),
        Value::Float(x) => write_float(out, *x, floats),
        // `Value` is non-exhaustive; anything newer is sent as null rather than not at all.
        _ => out.push(0xf6),
    }
}

/// A major type with its argument in the shortest form (RFC 8949 §3).
fn write_head(out: &mut Vec<u8>, major: u8, n: u64) {
    let m = major << 5;
    match n {
        0..=23 => out.push(m | n as u8),
        24..=0xff => out.extend_from_slice(&[m | 24, n as u8]),
        0x100..=0xffff => {
            out.push(m | 25);
            out.extend_from_slice(&(n as u16).to_be_bytes());
        }
        0x1_0000..=0xffff_ffff => {
            out.push(m | 26);
            out.extend_from_slice(&(n as u32).to_be_bytes());
        }
        _ => {
            out.push(m | 27);
            out.extend_from_slice(&n.to_be_bytes());
        }
    }
}

fn write_float(out: &mut Vec<u8>, x: f64, floats: Floats) {
    if floats == Floats::SmallestLossless {
        let half = f16::from_f64(x);
        // NaN never compares equal to itself: any NaN goes out as the canonical half NaN.
        if x.is_nan() || f64::from(half).to_bits() == x.to_bits() {
            out.push(0xf9);
            out.extend_from_slice(&half.to_bits().to_be_bytes());
            return;
        }
        let single = x as f32;
        if f64::from(single).to_bits() == x.to_bits() {
            out.push(0xfa);
            out.extend_from_slice(&single.to_bits().to_be_bytes());
            return;
        }
    }
    out.push(0xfb);
    out.extend_from_slice(&x.to_bits().to_be_bytes());
}

/// Why bytes are not one CBOR data item.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct DecodeError(pub String);

/// Decodes exactly one data item (trailing bytes are an error: one message is one item).
pub fn decode(bytes: &[u8]) -> Result<Value, DecodeError> {
    let mut rest = bytes;
    let value: Value = ciborium::from_reader(&mut rest)
        .map_err(|e| DecodeError(format!("not valid CBOR ({e})")))?;
    if !rest.is_empty() {
        return Err(DecodeError(format!(
            "{} bytes after the end of the CBOR data item",
            rest.len()
        )));
    }
    Ok(value)
}

// ---------------------------------------------------------------------------------------------
// Reading values the way CoppeliaSim sends them.

/// A number: any float width, or an integer where a float is expected.
pub fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(i128::from(*i) as f64),
        _ => None,
    }
}

/// An integer; a float with an integral value counts too (Lua numbers can be either).
pub fn as_i64(v: &Value) -> Option<i64> {
    match v {
        Value::Integer(i) => i64::try_from(i128::from(*i)).ok(),
        Value::Float(x) if x.fract() == 0.0 && x.abs() < 9.0e15 => Some(*x as i64),
        _ => None,
    }
}

/// A string, sent as text or as a byte string.
pub fn as_text(v: &Value) -> Option<String> {
    match v {
        Value::Text(s) => Some(s.clone()),
        Value::Bytes(b) => std::str::from_utf8(b).ok().map(str::to_owned),
        _ => None,
    }
}

/// A map's value for a text (or byte-string) key, whatever the key order.
pub fn get<'v>(map: &'v [(Value, Value)], key: &str) -> Option<&'v Value> {
    map.iter()
        .find(|(k, _)| as_text(k).as_deref() == Some(key))
        .map(|(_, v)| v)
}

/// Text for a map key or a string argument.
pub fn text(s: &str) -> Value {
    Value::Text(s.to_owned())
}

/// An integer value.
pub fn int(n: i64) -> Value {
    Value::Integer(n.into())
}

/// CoppeliaSim escapes newlines and tabs in error texts so they survive the trip to Python.
pub fn escape_error(text: &str) -> String {
    text.replace('\n', "_=NL=_").replace('\t', "_=TB=_")
}

/// Undoes [`escape_error`].
pub fn unescape_error(text: &str) -> String {
    text.replace("_=NL=_", "\n").replace("_=TB=_", "\t")
}

// ---------------------------------------------------------------------------------------------
// Requests.

/// What a client's first message carries besides the call.
#[derive(Debug, Clone, PartialEq)]
pub struct Hello {
    pub lang: String,
    /// Seconds of inactivity after which the server may forget the client.
    pub timeout: u64,
}

/// A request exactly as the official Python client encodes it: keys `func, args, argsL, uuid`,
/// then `ver, lang, timeout` on the first message only; floats as float64.
pub fn encode_request(func: &str, args: &[Value], uuid: &str, hello: Option<&Hello>) -> Vec<u8> {
    let mut map = vec![
        (text("func"), text(func)),
        (text("args"), Value::Array(args.to_vec())),
        (text("argsL"), int(args.len() as i64)),
        (text("uuid"), text(uuid)),
    ];
    if let Some(h) = hello {
        map.push((text("ver"), int(PROTOCOL_VERSION as i64)));
        map.push((text("lang"), text(&h.lang)));
        map.push((text("timeout"), Value::Integer(h.timeout.into())));
    }
    encode(&Value::Map(map), Floats::Double)
}

// ---------------------------------------------------------------------------------------------
// Replies.

/// A reply as a client sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// The call's return values (empty for a function that returns nothing).
    Ret(Vec<Value>),
    /// CoppeliaSim's error text, newlines and tabs restored.
    Err(String),
    /// `_*wait*_`: acknowledge with `_*executed*_` and read again.
    Wait,
    /// `_*repeat*_`: the server was busy; send the same request again.
    Repeat,
    /// The server asks the client to run one of its callbacks.
    Callback { func: String, args: Vec<Value> },
}

/// Why a reply could not be understood.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ProtocolError(pub String);

/// Decodes a reply as real CoppeliaSim sends it: `ret` as an array or an empty map, keys in any
/// order, text or byte strings; `err`; or a `func` (wait, repeat, callback).
pub fn decode_reply(bytes: &[u8]) -> Result<Reply, ProtocolError> {
    let value = decode(bytes).map_err(|e| ProtocolError(format!("the reply is {e}")))?;
    let Value::Map(map) = &value else {
        return Err(ProtocolError(format!(
            "the reply is not a map but {}",
            kind(&value)
        )));
    };
    if let Some(err) = get(map, "err") {
        let text = as_text(err).unwrap_or_else(|| format!("{err:?}"));
        return Ok(Reply::Err(unescape_error(&text)));
    }
    if let Some(ret) = get(map, "ret") {
        return return_values(ret).map(Reply::Ret);
    }
    if let Some(func) = get(map, "func") {
        let name = as_text(func).ok_or_else(|| {
            ProtocolError(format!("the reply's `func` is {}, not text", kind(func)))
        })?;
        return Ok(match name.as_str() {
            WAIT => Reply::Wait,
            REPEAT => Reply::Repeat,
            _ => Reply::Callback {
                func: name,
                args: match get(map, "args") {
                    Some(Value::Array(a)) => a.clone(),
                    _ => Vec::new(),
                },
            },
        });
    }
    // Protocol v1 servers answer a v2 client with {success: false, error: "...version..."}.
    if let Some(error) = get(map, "error").and_then(as_text) {
        return Err(ProtocolError(format!(
            "the server speaks another protocol version: {error}"
        )));
    }
    Err(ProtocolError(
        "the reply has neither `ret` nor `err`".to_owned(),
    ))
}

/// `ret` is an array; Lua encodes an empty table (no return values) as an empty map, and a table
/// with holes (a nil among the values) as a map from positions 1..n to values.
fn return_values(ret: &Value) -> Result<Vec<Value>, ProtocolError> {
    match ret {
        Value::Array(values) => Ok(values.clone()),
        Value::Map(pairs) => {
            let mut values = Vec::new();
            for (k, v) in pairs {
                let index = as_i64(k).filter(|i| (1..=256).contains(i)).ok_or_else(|| {
                    ProtocolError(
                        "`ret` is a map whose keys are not return-value positions".to_owned(),
                    )
                })? as usize;
                if values.len() < index {
                    values.resize(index, Value::Null);
                }
                values[index - 1] = v.clone();
            }
            Ok(values)
        }
        other => Err(ProtocolError(format!(
            "`ret` is {}, not an array of return values",
            kind(other)
        ))),
    }
}

/// `{ret: [values…]}`, or `{ret: {}}` for a function that returns nothing (as Lua encodes it).
pub fn encode_ret(values: &[Value]) -> Vec<u8> {
    let ret = if values.is_empty() {
        Value::Map(Vec::new())
    } else {
        Value::Array(values.to_vec())
    };
    encode(
        &Value::Map(vec![(text("ret"), ret)]),
        Floats::SmallestLossless,
    )
}

/// `{err: text}` with newlines and tabs escaped.
pub fn encode_err(message: &str) -> Vec<u8> {
    encode(
        &Value::Map(vec![(text("err"), text(&escape_error(message)))]),
        Floats::SmallestLossless,
    )
}

/// `{func: "_*wait*_", args: {}}`.
pub fn encode_wait() -> Vec<u8> {
    encode(
        &Value::Map(vec![
            (text("func"), text(WAIT)),
            (text("args"), Value::Map(Vec::new())),
        ]),
        Floats::SmallestLossless,
    )
}

/// `{}`: the answer to `_*end*_`.
pub fn encode_empty() -> Vec<u8> {
    encode(&Value::Map(Vec::new()), Floats::SmallestLossless)
}

/// A value's CBOR kind, for messages.
pub fn kind(v: &Value) -> &'static str {
    match v {
        Value::Integer(_) => "an integer",
        Value::Bytes(_) => "a byte string",
        Value::Float(_) => "a float",
        Value::Text(_) => "text",
        Value::Bool(_) => "a boolean",
        Value::Null => "null",
        Value::Tag(..) => "a tagged item",
        Value::Array(_) => "an array",
        Value::Map(_) => "a map",
        _ => "an unknown item",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(b: &[u8]) -> String {
        b.iter().map(|x| format!("{x:02x}")).collect()
    }

    #[test]
    fn floats_take_the_smallest_lossless_width_in_replies_and_double_in_requests() {
        let cases = [
            (0.0, "f90000"),
            (1.0, "f93c00"),
            (-2.5, "f9c100"),
            (0.1, "fb3fb999999999999a"),
            (0.0975, "fb3fb8f5c28f5c28f6"),
            (0.5 + f64::from(f32::EPSILON), "fa3f000002"),
        ];
        for (x, want) in cases {
            assert_eq!(
                hex(&encode(&Value::Float(x), Floats::SmallestLossless)),
                want,
                "{x}"
            );
            // Decoding gives the very same f64 back.
            assert_eq!(
                as_f64(&decode(&encode(&Value::Float(x), Floats::SmallestLossless)).unwrap()),
                Some(x)
            );
        }
        assert_eq!(
            hex(&encode(&Value::Float(1.0), Floats::Double)),
            "fb3ff0000000000000"
        );
        assert_eq!(
            hex(&encode(&Value::Float(f64::NAN), Floats::SmallestLossless)),
            "f97e00"
        );
    }

    #[test]
    fn integers_take_the_shortest_head() {
        for (n, want) in [
            (0i64, "00"),
            (23, "17"),
            (24, "1818"),
            (600, "190258"),
            (-1, "20"),
            (-11, "2a"),
            (70000, "1a00011170"),
            (i64::MIN, "3b7fffffffffffffff"),
        ] {
            assert_eq!(hex(&encode(&int(n), Floats::Double)), want, "{n}");
        }
    }

    #[test]
    fn void_replies_are_an_empty_map_and_waits_carry_empty_args() {
        assert_eq!(hex(&encode_ret(&[])), "a163726574a0");
        assert_eq!(
            decode_reply(&encode_wait()).unwrap(),
            Reply::Wait,
            "{}",
            hex(&encode_wait())
        );
        assert!(hex(&encode_wait()).ends_with("6461726773a0"));
    }

    #[test]
    fn replies_decode_whatever_the_key_order_width_or_string_kind() {
        // ret with a half-width 1.0 and an integer where a float is expected.
        let r =
            decode_reply(&[0xa1, 0x63, b'r', b'e', b't', 0x82, 0xf9, 0x3c, 0x00, 0x05]).unwrap();
        assert_eq!(r, Reply::Ret(vec![Value::Float(1.0), int(5)]));
        // Keys as byte strings, err with escapes.
        let reply = encode(
            &Value::Map(vec![(
                Value::Bytes(b"err".to_vec()),
                text("bad_=NL=_thing_=TB=_here"),
            )]),
            Floats::Double,
        );
        assert_eq!(
            decode_reply(&reply).unwrap(),
            Reply::Err("bad\nthing\there".into())
        );
        // Keys in another order, a text-string value sent as bytes.
        let reply = encode(
            &Value::Map(vec![
                (text("args"), Value::Map(vec![])),
                (text("func"), Value::Bytes(WAIT.as_bytes().to_vec())),
            ]),
            Floats::Double,
        );
        assert_eq!(decode_reply(&reply).unwrap(), Reply::Wait);
        // A map with holes: {ret: {2: 7}} → [null, 7].
        let r = decode_reply(&[0xa1, 0x63, b'r', b'e', b't', 0xa1, 0x02, 0x07]).unwrap();
        assert_eq!(r, Reply::Ret(vec![Value::Null, int(7)]));
    }

    #[test]
    fn replies_without_ret_or_err_are_protocol_errors() {
        assert!(decode_reply(&encode_empty()).is_err());
        let v1 = encode(
            &Value::Map(vec![
                (text("success"), Value::Bool(false)),
                (text("error"), text("version does not match")),
            ]),
            Floats::Double,
        );
        let e = decode_reply(&v1).unwrap_err();
        assert!(e.0.contains("version does not match"), "{e}");
        assert!(decode_reply(&[0x01]).is_err());
        assert!(decode_reply(&[0xa1]).is_err());
        assert!(decode_reply(&[0xa0, 0x00]).is_err(), "trailing bytes");
    }

    #[test]
    fn errors_escape_and_unescape() {
        let s = "line one\n\tindented";
        assert_eq!(escape_error(s), "line one_=NL=__=TB=_indented");
        assert_eq!(unescape_error(&escape_error(s)), s);
    }
}
