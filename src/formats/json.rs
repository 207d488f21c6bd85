//! Small readers for the JSON shapes keypoint files share: numbers, points, flat arrays.

use glam::Vec3;
use serde_json::Value;

/// A JSON number (or `null`, read as NaN) as `f32`; `None` for anything else.
pub fn num(v: &Value) -> Option<f32> {
    match v {
        Value::Null => Some(f32::NAN),
        Value::Number(n) => n.as_f64().map(|x| x as f32),
        _ => None,
    }
}

/// A point `[x, y, z]` or `{"x", "y", "z"}`; `null` (or a `null` coordinate) gives NaN.
pub fn point(v: &Value) -> Option<Vec3> {
    match v {
        Value::Null => Some(Vec3::NAN),
        Value::Array(a) if a.len() == 3 => Some(Vec3::new(num(&a[0])?, num(&a[1])?, num(&a[2])?)),
        Value::Object(o) => {
            let c = |k: &str| o.get(k).map_or(Some(0.0), num);
            Some(Vec3::new(c("x")?, c("y")?, c("z")?))
        }
        _ => None,
    }
}

/// A list of points; `what` names it in errors.
pub fn points(v: &Value, what: &str) -> Result<Vec<Vec3>, String> {
    let Value::Array(rows) = v else {
        return Err(format!("{what} must be an array of [x, y, z] points"));
    };
    rows.iter()
        .enumerate()
        .map(|(i, r)| point(r).ok_or_else(|| format!("{what}: point {i} is not [x, y, z] numbers")))
        .collect()
}

/// A flat array of numbers; `what` names it in errors.
pub fn numbers(v: &Value, what: &str) -> Result<Vec<f32>, String> {
    let Value::Array(a) = v else {
        return Err(format!("{what} must be an array of numbers"));
    };
    a.iter()
        .enumerate()
        .map(|(i, x)| num(x).ok_or_else(|| format!("{what}: item {i} is not a number")))
        .collect()
}

/// True when `v` is an array of `n` arrays of three numbers (or nulls).
pub fn is_points(v: &Value, n: usize) -> bool {
    matches!(v, Value::Array(a) if a.len() == n && a.iter().all(|r| matches!(r, Value::Array(c) if c.len() == 3 && c.iter().all(|x| x.is_number() || x.is_null()))))
}

/// Parses JSON text, or JSON Lines when the whole text is not one value. `Err` has the first
/// error of the whole-text parse.
pub fn parse_any(bytes: &[u8]) -> Result<Value, String> {
    match serde_json::from_slice::<Value>(bytes) {
        Ok(v) => Ok(v),
        Err(e) => {
            let text = std::str::from_utf8(bytes).map_err(|_| format!("not valid JSON: {e}"))?;
            let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
            if lines.len() < 2 {
                return Err(format!("not valid JSON: {e}"));
            }
            let mut values = Vec::with_capacity(lines.len());
            for (i, l) in lines.iter().enumerate() {
                let v: Value = serde_json::from_str(l).map_err(|e2| {
                    format!("not valid JSON (as JSON Lines, line {}: {e2})", i + 1)
                })?;
                values.push(v);
            }
            Ok(Value::Array(values))
        }
    }
}

/// Formats a float for output (`null` when not finite).
pub fn fmt(v: f32) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "null".into()
    }
}
