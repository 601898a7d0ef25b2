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

/// Writes integer literals beyond 2^53 as strings, so a JavaScript `JSON.parse` keeps every
/// digit (64-bit seeds): `{"seed": 3827825136701379622}` → `{"seed": "3827825136701379622"}`.
/// Everything else, key order included, is left as written.
pub fn quote_big_integers(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    let mut chars = text.char_indices().peekable();
    let mut in_string = false;
    while let Some((i, c)) = chars.next() {
        if in_string {
            out.push(c);
            if c == '\\' {
                if let Some((_, n)) = chars.next() {
                    out.push(n);
                }
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        if c == '"' {
            in_string = true;
            out.push(c);
            continue;
        }
        if c == '-' || c.is_ascii_digit() {
            let mut end = i + c.len_utf8();
            while let Some(&(j, d)) = chars.peek() {
                if d.is_ascii_digit() || matches!(d, '.' | 'e' | 'E' | '+' | '-') {
                    end = j + d.len_utf8();
                    chars.next();
                } else {
                    break;
                }
            }
            let tok = &text[i..end];
            let digits = tok.strip_prefix('-').unwrap_or(tok);
            let big = digits.len() >= 16
                && digits.bytes().all(|b| b.is_ascii_digit())
                && digits
                    .parse::<f64>()
                    .is_ok_and(|v| v > 9_007_199_254_740_991.0);
            if big {
                out.push('"');
                out.push_str(tok);
                out.push('"');
            } else {
                out.push_str(tok);
            }
            continue;
        }
        out.push(c);
    }
    out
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

    #[test]
    fn big_integers_become_strings() {
        let t = r#"{"z": 3827825136701379622, "a": [-9007199254740993, 12, 1.5e300], "s": "x\"9999999999999999999"}"#;
        assert_eq!(
            quote_big_integers(t),
            r#"{"z": "3827825136701379622", "a": ["-9007199254740993", 12, 1.5e300], "s": "x\"9999999999999999999"}"#
        );
    }
}
