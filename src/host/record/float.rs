//! f64 ⇄ JSON without loss. A finite value is a JSON number written by serde_json (the shortest
//! decimal that parses back to the same value) and read back with its `float_roundtrip` parser,
//! so the bits come back exactly; `-0.0` is written `-0.0` and keeps its sign. JSON has no NaN
//! or infinity: those are the strings `"NaN"`, `"inf"` and `"-inf"`. A NaN's payload is not kept
//! (the controller never distinguishes NaNs; every NaN compares as a NaN).

use std::prelude::rust_2024::*;

use serde_json::Value;

/// The JSON form of `x` (module docs).
///
/// ```
/// use endoctl::host::record::float::{decode, encode};
/// assert_eq!(encode(f64::NAN), serde_json::json!("NaN"));
/// assert_eq!(decode(&encode(0.1 + 0.2)).map(f64::to_bits), Some((0.1_f64 + 0.2).to_bits()));
/// ```
pub fn encode(x: f64) -> Value {
    if x.is_nan() {
        Value::from("NaN")
    } else if x == f64::INFINITY {
        Value::from("inf")
    } else if x == f64::NEG_INFINITY {
        Value::from("-inf")
    } else {
        serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
    }
}

/// The value [`encode`] wrote, or `None` if `v` is neither a number nor one of the three strings.
pub fn decode(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => match s.as_str() {
            "NaN" => Some(f64::NAN),
            "inf" => Some(f64::INFINITY),
            "-inf" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

/// Two f64 are the same bits, with every NaN equal to every NaN (the encoding does not keep
/// payloads).
pub fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_of_value_round_trips_bit_for_bit() {
        let mut xs = vec![
            0.0,
            -0.0,
            1.0,
            0.1,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0, // subnormal
            f64::MAX,
            -f64::MAX,
            f64::EPSILON,
            f64::INFINITY,
            f64::NEG_INFINITY,
            123_456.789_012_345_68,
        ];
        let mut x = 0.123_456_789_f64;
        for _ in 0..2_000 {
            x = (x * 3.987_654_321).sin() * 1e3_f64.powf(x.cos() * 5.0);
            xs.push(x);
        }
        for x in xs {
            let text = serde_json::to_string(&encode(x)).unwrap();
            let back: Value = serde_json::from_str(&text).unwrap();
            let y = decode(&back).unwrap();
            assert_eq!(
                y.to_bits(),
                x.to_bits(),
                "{x:e} came back as {y:e} via {text}"
            );
        }
        let nan: Value =
            serde_json::from_str(&serde_json::to_string(&encode(-f64::NAN)).unwrap()).unwrap();
        assert!(decode(&nan).unwrap().is_nan());
        assert_eq!(decode(&Value::from("nan")), None);
        assert_eq!(decode(&Value::Null), None);
        assert!(same(f64::NAN, -f64::NAN) && !same(0.0, -0.0));
    }
}
