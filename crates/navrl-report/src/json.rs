//! Compact JSON numbers for the page: 6 significant digits (integers stay exact), which
//! roughly halves the embedded data against full `f64` precision and is far below what a
//! screen can show.

use serde_json::Value;

/// Rounds to 6 significant digits; integers below 2^53 are returned unchanged.
pub fn round(v: f64) -> f64 {
    if !v.is_finite() || v == 0.0 || (v.fract() == 0.0 && v.abs() < 9.0e15) {
        return v;
    }
    let digits = 6 - 1 - v.abs().log10().floor() as i32;
    if !(0..=22).contains(&digits) {
        return v;
    }
    let p = 10f64.powi(digits);
    (v * p).round() / p
}

/// A JSON number (rounded, see [`round`]); `null` when not finite. Whole numbers are written
/// as integers.
pub fn num(v: f64) -> Value {
    let r = round(v);
    if !r.is_finite() {
        Value::Null
    } else if r.fract() == 0.0 && r.abs() < 9.0e15 {
        Value::from(r as i64)
    } else {
        serde_json::Number::from_f64(r).map_or(Value::Null, Value::Number)
    }
}

/// Rounds every float in a JSON value in place.
pub fn round_all(v: &mut Value) {
    match v {
        Value::Number(n) if n.is_f64() => {
            if let Some(f) = n.as_f64() {
                *v = num(f);
            }
        }
        Value::Array(a) => a.iter_mut().for_each(round_all),
        Value::Object(o) => o.values_mut().for_each(round_all),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_to_six_significant_digits() {
        assert_eq!(round(0.123_456_789), 0.123457);
        assert_eq!(round(-1234.56789), -1234.57);
        assert_eq!(round(1_000_001.0), 1_000_001.0);
        assert_eq!(num(2.0), Value::from(2));
        assert_eq!(num(f64::NAN), Value::Null);
        assert_eq!(serde_json::to_string(&num(1.0 / 3.0)).unwrap(), "0.333333");
    }
}
