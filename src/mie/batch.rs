//! Batches of spheres read from JSON: validation that names the case and field, and
//! parallel evaluation that keeps input order.
//!
//! Input: a JSON array of objects `{"m": [re, im], "x": x, "angles_deg": [..]}`
//! (`angles_deg` optional, each in `[0, 180]`; a real index may be given as a plain
//! number, `"m": 1.33`). Each field may appear once. Output: one [`BatchResult`] per
//! case.

use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;

use super::amplitude::angles_to_mu;
use super::series::{validate, MieSolver};

/// One validated case of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchCase {
    pub m: Complex64,
    pub x: f64,
    pub angles_deg: Vec<f64>,
}

/// The result of one case, in the batch output schema.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatchResult {
    pub qext: f64,
    pub qsca: f64,
    pub qabs: f64,
    pub qback: f64,
    pub g: f64,
    pub n_terms: usize,
    /// `S1` at each requested angle as `[re, im]`.
    pub s1: Vec<[f64; 2]>,
    /// `S2` at each requested angle as `[re, im]`.
    pub s2: Vec<[f64; 2]>,
}

/// A batch that failed validation: which case, which field, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchError {
    /// Index of the case in the input array (0-based), `None` for the batch as a whole.
    pub case: Option<usize>,
    pub field: String,
    pub message: String,
}

impl std::fmt::Display for BatchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.case {
            Some(i) => write!(f, "case {i}, field \"{}\": {}", self.field, self.message),
            None => write!(f, "{}: {}", self.field, self.message),
        }
    }
}

impl std::error::Error for BatchError {}

const KNOWN_FIELDS: [&str; 3] = ["m", "x", "angles_deg"];

/// Parse and validate a whole batch from JSON text. Nothing is computed unless every
/// case is valid.
pub fn parse_batch(json: &str) -> Result<Vec<BatchCase>, BatchError> {
    let whole = |message: String| BatchError {
        case: None,
        field: "batch".into(),
        message,
    };
    let value: Value =
        serde_json::from_str(json).map_err(|e| whole(format!("not valid JSON: {e}")))?;
    let Value::Array(items) = value else {
        return Err(whole("expected a JSON array of cases".into()));
    };
    // serde_json keeps the last of duplicated keys; a case that names a field twice is
    // ambiguous, so it is an error.
    let keys: Vec<ObjectKeys> =
        serde_json::from_str(json).map_err(|e| whole(format!("not valid JSON: {e}")))?;
    for (i, case_keys) in keys.iter().enumerate() {
        if let Some(dup) = case_keys.duplicate() {
            return Err(BatchError {
                case: Some(i),
                field: dup.to_string(),
                message: "given twice; give each field once".into(),
            });
        }
    }
    items
        .iter()
        .enumerate()
        .map(|(i, item)| parse_case(i, item))
        .collect()
}

/// The keys of a JSON value if it is an object (in order, duplicates kept), else none.
struct ObjectKeys(Vec<String>);

impl ObjectKeys {
    fn duplicate(&self) -> Option<&str> {
        let keys = &self.0;
        keys.iter()
            .enumerate()
            .find(|(i, k)| keys[..*i].contains(k))
            .map(|(_, k)| k.as_str())
    }
}

impl<'de> serde::Deserialize<'de> for ObjectKeys {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = ObjectKeys;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("any JSON value")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<ObjectKeys, A::Error> {
                let mut keys = Vec::new();
                while let Some((k, _)) = map.next_entry::<String, serde::de::IgnoredAny>()? {
                    keys.push(k);
                }
                Ok(ObjectKeys(keys))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<ObjectKeys, A::Error> {
                while seq.next_element::<serde::de::IgnoredAny>()?.is_some() {}
                Ok(ObjectKeys(Vec::new()))
            }
            fn visit_bool<E>(self, _: bool) -> Result<ObjectKeys, E> {
                Ok(ObjectKeys(Vec::new()))
            }
            fn visit_i64<E>(self, _: i64) -> Result<ObjectKeys, E> {
                Ok(ObjectKeys(Vec::new()))
            }
            fn visit_u64<E>(self, _: u64) -> Result<ObjectKeys, E> {
                Ok(ObjectKeys(Vec::new()))
            }
            fn visit_f64<E>(self, _: f64) -> Result<ObjectKeys, E> {
                Ok(ObjectKeys(Vec::new()))
            }
            fn visit_str<E>(self, _: &str) -> Result<ObjectKeys, E> {
                Ok(ObjectKeys(Vec::new()))
            }
            fn visit_unit<E>(self) -> Result<ObjectKeys, E> {
                Ok(ObjectKeys(Vec::new()))
            }
        }
        d.deserialize_any(Visit)
    }
}

fn parse_case(index: usize, item: &Value) -> Result<BatchCase, BatchError> {
    let err = |field: &str, message: String| BatchError {
        case: Some(index),
        field: field.to_string(),
        message,
    };
    let Value::Object(obj) = item else {
        return Err(err("case", format!("expected an object, found {item}")));
    };
    if let Some(unknown) = obj.keys().find(|k| !KNOWN_FIELDS.contains(&k.as_str())) {
        return Err(err(
            unknown,
            format!("unknown field (known: {})", KNOWN_FIELDS.join(", ")),
        ));
    }
    let m = match obj.get("m") {
        None => {
            return Err(err(
                "m",
                "missing: give the relative index as [re, im]".into(),
            ))
        }
        Some(Value::Array(parts)) if parts.len() == 2 => {
            let re = parts[0]
                .as_f64()
                .ok_or_else(|| err("m", format!("Re(m) {} is not a number", parts[0])))?;
            let im = parts[1]
                .as_f64()
                .ok_or_else(|| err("m", format!("Im(m) {} is not a number", parts[1])))?;
            Complex64::new(re, im)
        }
        Some(Value::Number(n)) => Complex64::new(n.as_f64().unwrap_or(f64::NAN), 0.0),
        Some(other) => return Err(err("m", format!("expected [re, im], found {other}"))),
    };
    let x = match obj.get("x") {
        None => return Err(err("x", "missing: give the size parameter".into())),
        Some(v) => v
            .as_f64()
            .ok_or_else(|| err("x", format!("expected a number, found {v}")))?,
    };
    let field_of = |e: &super::MieError| match e {
        super::MieError::InvalidSizeParameter { .. } => "x",
        super::MieError::OutOfRange { field, .. } if *field == "x" => "x",
        _ => "m",
    };
    validate(m, x).map_err(|e| err(field_of(&e), e.to_string()))?;
    let angles_deg: Vec<f64> = match obj.get("angles_deg") {
        None | Some(Value::Null) => Vec::new(),
        Some(Value::Array(list)) => list
            .iter()
            .enumerate()
            .map(|(j, v)| {
                v.as_f64()
                    .ok_or_else(|| err("angles_deg", format!("angle {j} is {v}, not a number")))
            })
            .collect::<Result<_, _>>()?,
        Some(other) => {
            return Err(err(
                "angles_deg",
                format!("expected an array of degrees, found {other}"),
            ))
        }
    };
    angles_to_mu(&angles_deg).map_err(|e| err("angles_deg", e.to_string()))?;
    Ok(BatchCase { m, x, angles_deg })
}

/// Evaluate one case with a reusable solver.
pub fn evaluate_case(solver: &mut MieSolver, case: &BatchCase) -> BatchResult {
    let series = solver
        .solve(case.m, case.x)
        .expect("batch cases are validated");
    let q = series.efficiencies();
    let amps = series
        .amplitudes_at_degrees(&case.angles_deg)
        .expect("batch angles are validated");
    BatchResult {
        qext: q.qext,
        qsca: q.qsca,
        qabs: q.qabs,
        qback: q.qback,
        g: q.g,
        n_terms: series.n_terms(),
        s1: amps
            .iter()
            .map(|s: &super::Amplitudes| [s.s1.re, s.s1.im])
            .collect(),
        s2: amps.iter().map(|s| [s.s2.re, s.s2.im]).collect(),
    }
}

/// Evaluate validated cases in parallel (rayon), results in input order.
pub fn run_batch(cases: &[BatchCase]) -> Vec<BatchResult> {
    cases
        .par_iter()
        .map_init(MieSolver::new, evaluate_case)
        .collect()
}
