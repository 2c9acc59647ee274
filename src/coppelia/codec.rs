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

/// How much a peer may make the decoder build. Checked by [`check_size`] on the raw bytes,
/// before anything is copied or decoded, so a hostile message costs at most its own bytes to
/// look at: a million zero bytes in an array would otherwise become a million decoded values
/// (each 32 bytes of memory, and as much time).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// The whole message.
    pub max_bytes: usize,
    /// Data items in the message, containers and their contents all counted.
    pub max_items: usize,
    /// Containers (arrays, maps, tags) inside one another.
    pub max_depth: usize,
}

/// What the twin accepts in one request: the calls it serves take a few small arguments.
pub const REQUEST_LIMITS: Limits = Limits {
    max_bytes: 1 << 20,
    max_items: 1 << 16,
    max_depth: 32,
};

/// What odolab's client accepts in one reply: far more than any call it makes returns (a few
/// numbers), and enough for a mesh or an image through the generic call.
pub const REPLY_LIMITS: Limits = Limits {
    max_bytes: 16 << 20,
    max_items: 1 << 20,
    max_depth: 32,
};

/// Decodes exactly one data item (trailing bytes are an error: one message is one item),
/// within [`REPLY_LIMITS`] (the more generous ones).
pub fn decode(bytes: &[u8]) -> Result<Value, DecodeError> {
    decode_within(bytes, &REPLY_LIMITS)
}

/// Decodes exactly one data item after [`check_size`] found it within `limits`.
pub fn decode_within(bytes: &[u8], limits: &Limits) -> Result<Value, DecodeError> {
    check_size(bytes, limits)?;
    let mut rest = bytes;
    let value: Value = ciborium::from_reader(&mut rest)
        .map_err(|e| DecodeError(format!("not valid CBOR: {}", cbor_error_in_words(&e))))?;
    if !rest.is_empty() {
        return Err(DecodeError(format!(
            "{} bytes after the end of the CBOR data item",
            rest.len()
        )));
    }
    Ok(value)
}

/// ciborium's errors (`Io(Error { kind: UnexpectedEof … })`, `Syntax(0)`) in words.
fn cbor_error_in_words(e: &ciborium::de::Error<std::io::Error>) -> String {
    use ciborium::de::Error;
    match e {
        Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            "the message ends in the middle of a data item".to_owned()
        }
        Error::Io(io) => format!("it could not be read ({io})"),
        Error::Syntax(at) => format!("malformed data item at byte {at}"),
        Error::Semantic(Some(at), what) => format!("{what} at byte {at}"),
        Error::Semantic(None, what) => what.clone(),
        Error::RecursionLimitExceeded => "containers nested too deeply".to_owned(),
    }
}

/// An open container while [`check_size`] walks a message: items still expected (`None`:
/// indefinite, until a break), and for an indefinite string the major type of its chunks.
struct Open {
    left: Option<u64>,
    chunks_of: Option<u8>,
}

/// Walks the data item's heads without decoding anything and refuses it if it is larger than
/// `limits` allow, or is not one well-formed item — so the decoder only ever sees bounded work.
pub fn check_size(bytes: &[u8], limits: &Limits) -> Result<(), DecodeError> {
    const TRUNCATED: &str = "not valid CBOR: the message ends in the middle of a data item";
    if bytes.len() > limits.max_bytes {
        return Err(DecodeError(format!(
            "{} bytes long; at most {} are accepted",
            bytes.len(),
            limits.max_bytes
        )));
    }
    let malformed =
        |at: usize, what: &str| Err(DecodeError(format!("not valid CBOR: {what} at byte {at}")));
    // Each item is counted against its container when it starts (a container's own items then
    // follow on the stack).
    let started = |stack: &mut Vec<Open>| {
        if let Some(Open { left: Some(n), .. }) = stack.last_mut() {
            *n -= 1;
        }
    };
    let mut stack: Vec<Open> = Vec::new();
    let mut items = 0usize;
    let mut at = 0usize;
    loop {
        while let Some(Open { left: Some(0), .. }) = stack.last() {
            stack.pop();
        }
        if stack.is_empty() && items > 0 {
            // One complete item; trailing bytes are the decoder's to report.
            return Ok(());
        }
        let Some(&initial) = bytes.get(at) else {
            return Err(DecodeError(TRUNCATED.to_owned()));
        };
        let (major, info) = (initial >> 5, initial & 0x1f);
        let head_at = at;
        at += 1;
        if initial == 0xff {
            // A break ends the innermost indefinite container.
            if let Some(Open { left: None, .. }) = stack.last() {
                stack.pop();
                continue;
            }
            return malformed(head_at, "a break outside an indefinite-length item");
        }
        if let Some(Open {
            chunks_of: Some(m), ..
        }) = stack.last()
            && (major != *m || info == 31)
        {
            return malformed(
                head_at,
                "a chunk of another kind in an indefinite-length string",
            );
        }
        items += 1;
        if items > limits.max_items {
            return Err(DecodeError(format!(
                "more than {} data items; at most that many are accepted",
                limits.max_items
            )));
        }
        let argument = match info {
            0..=23 => Some(u64::from(info)),
            24..=27 => {
                let n = 1usize << (info - 24);
                let Some(b) = bytes.get(at..at + n) else {
                    return Err(DecodeError(TRUNCATED.to_owned()));
                };
                at += n;
                Some(b.iter().fold(0u64, |acc, &x| (acc << 8) | u64::from(x)))
            }
            31 => None,
            _ => return malformed(head_at, "a reserved length code"),
        };
        let remaining = (bytes.len() - at) as u64;
        started(&mut stack);
        match (major, argument) {
            (0 | 1 | 7, Some(_)) => {}
            (2 | 3, Some(len)) => {
                if len > remaining {
                    return Err(DecodeError(format!(
                        "not valid CBOR: a string of {len} bytes at byte {head_at}, but only \
                         {remaining} follow"
                    )));
                }
                at += len as usize;
            }
            (4 | 5, Some(n)) => {
                // Every item takes at least one byte: a count beyond the bytes left is a lie.
                let wanted = if major == 5 { n.saturating_mul(2) } else { n };
                if wanted > remaining {
                    return Err(DecodeError(format!(
                        "not valid CBOR: {} of {n} at byte {head_at}, but only {remaining} bytes \
                         follow",
                        if major == 5 { "a map" } else { "an array" }
                    )));
                }
                stack.push(Open {
                    left: Some(wanted),
                    chunks_of: None,
                });
            }
            (6, Some(_)) => stack.push(Open {
                left: Some(1),
                chunks_of: None,
            }),
            (2 | 3, None) => stack.push(Open {
                left: None,
                chunks_of: Some(major),
            }),
            (4 | 5, None) => stack.push(Open {
                left: None,
                chunks_of: None,
            }),
            _ => return malformed(head_at, "an indefinite length on an item that has none"),
        }
        if stack.len() > limits.max_depth {
            return Err(DecodeError(format!(
                "containers nested more than {} deep; at most that is accepted",
                limits.max_depth
            )));
        }
    }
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
    let value = decode_within(bytes, &REPLY_LIMITS)
        .map_err(|e| ProtocolError(format!("the reply is {e}")))?;
    let Value::Map(map) = &value else {
        return Err(ProtocolError(format!(
            "the reply is not a map but {}",
            kind(&value)
        )));
    };
    if let Some(err) = get(map, "err") {
        // CoppeliaSim's errors are text; anything else is not an answer to the call.
        let text = as_text(err).ok_or_else(|| {
            ProtocolError(format!(
                "the reply's `err` is {}, not an error text",
                kind(err)
            ))
        })?;
        return Ok(Reply::Err(unescape_error(cut(&text, MAX_ERROR_BYTES))));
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

/// How much of an error text a reply's decoder keeps (the rest is not worth the memory).
pub const MAX_ERROR_BYTES: usize = 4096;

/// At most `max` bytes of `s`, cut at a character boundary.
fn cut(s: &str, max: usize) -> &str {
    if s.len() <= max {
        return s;
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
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
