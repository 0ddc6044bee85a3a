//! Serialised FMU state: a short header (format tag, GUID) and the state as JSON in which every
//! floating-point number is stored by its bit pattern, so a state restored from bytes replays the
//! trajectory bit for bit (serde_json's default float parser is only "best effort" precise).

use serde::{de::DeserializeOwned, Serialize};
use serde_json::{Map, Number, Value};

const MAGIC: &[u8] = b"EPA-FMI2-STATE 1\n";
/// The key of the one-entry object that stands for an f64 (contains a NUL: no real key does).
const F64_KEY: &str = "\u{0}f64";

/// `header | guid | '\n' | json`.
pub fn serialize<T: Serialize>(guid: &str, state: &T) -> Result<Vec<u8>, String> {
    let v = serde_json::to_value(state).map_err(|e| format!("cannot serialise the FMU state: {e}"))?;
    let text = serde_json::to_vec(&encode(v)).map_err(|e| format!("cannot serialise the FMU state: {e}"))?;
    let mut out = Vec::with_capacity(MAGIC.len() + guid.len() + 1 + text.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(guid.as_bytes());
    out.push(b'\n');
    out.extend_from_slice(&text);
    Ok(out)
}

/// The inverse of [`serialize`]; refuses bytes of another format or another model (GUID).
pub fn deserialize<T: DeserializeOwned>(guid: &str, bytes: &[u8]) -> Result<T, String> {
    let rest = bytes.strip_prefix(MAGIC).ok_or("the bytes are not a serialised EPA FMU state")?;
    let nl = rest.iter().position(|&b| b == b'\n').ok_or("truncated FMU state (no GUID line)")?;
    let their_guid = String::from_utf8_lossy(&rest[..nl]);
    if their_guid != guid {
        return Err(format!("the FMU state belongs to the model with GUID {their_guid}, not to this one ({guid})"));
    }
    let v: Value = serde_json::from_slice(&rest[nl + 1..]).map_err(|e| format!("corrupt FMU state: {e}"))?;
    serde_json::from_value(decode(v)?).map_err(|e| format!("FMU state does not fit this model: {e}"))
}

fn encode(v: Value) -> Value {
    match v {
        Value::Number(n) if n.is_f64() => {
            let bits = n.as_f64().unwrap_or(0.0).to_bits();
            let mut m = Map::new();
            m.insert(F64_KEY.into(), Value::String(format!("{bits:016x}")));
            Value::Object(m)
        }
        Value::Array(a) => Value::Array(a.into_iter().map(encode).collect()),
        Value::Object(m) => Value::Object(m.into_iter().map(|(k, v)| (k, encode(v))).collect()),
        other => other,
    }
}

fn decode(v: Value) -> Result<Value, String> {
    match v {
        Value::Object(m) if m.len() == 1 && m.contains_key(F64_KEY) => {
            let hex = m[F64_KEY].as_str().ok_or("corrupt FMU state: bad float")?;
            let bits = u64::from_str_radix(hex, 16).map_err(|_| "corrupt FMU state: bad float")?;
            let x = f64::from_bits(bits);
            Number::from_f64(x).map(Value::Number).ok_or_else(|| "corrupt FMU state: non-finite float".to_string())
        }
        Value::Array(a) => a.into_iter().map(decode).collect::<Result<Vec<_>, _>>().map(Value::Array),
        Value::Object(m) => {
            m.into_iter().map(|(k, v)| decode(v).map(|v| (k, v))).collect::<Result<Map<_, _>, _>>().map(Value::Object)
        }
        other => Ok(other),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, serde::Deserialize)]
    struct S {
        x: Vec<f64>,
        k: u64,
        name: String,
    }

    #[test]
    fn floats_survive_bit_for_bit() {
        // Values whose shortest decimal form is long, and awkward ones near subnormals.
        let x = vec![0.1 + 0.2, 1.0 / 3.0, f64::MIN_POSITIVE / 3.0, -2.2250738585072014e-308, 1e300 * 1.1, 0.0, -0.0];
        let s = S { x: x.clone(), k: u64::MAX, name: "a\"b".into() };
        let bytes = serialize("{g}", &s).unwrap();
        let back: S = deserialize("{g}", &bytes).unwrap();
        for (a, b) in back.x.iter().zip(&x) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!(back.k, u64::MAX);
        assert_eq!(back.name, "a\"b");
    }

    #[test]
    fn refuses_other_guid_and_garbage() {
        let bytes = serialize("{a}", &S { x: vec![1.0], k: 1, name: String::new() }).unwrap();
        assert!(deserialize::<S>("{b}", &bytes).unwrap_err().contains("GUID"));
        assert!(deserialize::<S>("{a}", b"hello").unwrap_err().contains("not a serialised"));
        assert!(deserialize::<S>("{a}", &bytes[..bytes.len() - 3]).unwrap_err().contains("corrupt"));
    }
}
