//! Stage keys: blake3 (keyed by a context string) over the length-prefixed
//! components, so no two different component lists hash alike.

use serde_json::Value;

use super::CACHE_EPOCH;
use crate::cache::{Digest, KeyComponents};
use crate::job::JobFile;

/// The key of a stage with these components.
pub fn stage_key(stage: &str, c: &KeyComponents) -> Digest {
    let mut h = blake3::Hasher::new_derive_key("robodraw 2026 stage key");
    let mut field = |bytes: &[u8]| {
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    };
    field(stage.as_bytes());
    field(&c.version.to_le_bytes());
    field(&CACHE_EPOCH.to_le_bytes());
    field(&canonical_json(&c.params));
    for (name, d) in &c.inputs {
        field(name.as_bytes());
        field(&d.0);
    }
    field(b"sources");
    for (name, s) in &c.sources {
        field(name.as_bytes());
        field(&s.digest.0);
    }
    Digest(*h.finalize().as_bytes())
}

/// A stable id for a job file (for its run record): its absolute path. The
/// run record is only used to explain reruns, never as a key.
pub fn job_id(job: &JobFile) -> Digest {
    let abs = std::path::absolute(&job.display).unwrap_or_else(|_| job.display.clone().into());
    Digest::of(abs.to_string_lossy().as_bytes())
}

/// `v` with object keys sorted, `null` members dropped (an unset key and a
/// key set to nothing are the same job) and `-0.0` made `0.0`, recursively.
pub fn canonical(v: Value) -> Value {
    match v {
        Value::Object(map) => {
            let mut entries: Vec<(String, Value)> =
                map.into_iter().filter(|(_, v)| !v.is_null()).collect();
            entries.sort_by(|a, b| a.0.cmp(&b.0));
            Value::Object(
                entries
                    .into_iter()
                    .map(|(k, v)| (k, canonical(v)))
                    .collect(),
            )
        }
        Value::Array(items) => Value::Array(items.into_iter().map(canonical).collect()),
        Value::Number(n) if n.as_f64() == Some(0.0) && n.is_f64() => Value::from(0.0),
        other => other,
    }
}

/// Canonical bytes: compact JSON of `canonical(v)`, keys in sorted order
/// (written explicitly, so it holds even if a dependency turns on
/// serde_json's `preserve_order`).
pub fn canonical_json(v: &Value) -> Vec<u8> {
    let mut out = Vec::new();
    write_canonical(&mut out, v);
    out
}

fn write_canonical(out: &mut Vec<u8>, v: &Value) {
    match v {
        Value::Object(map) => {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort();
            out.push(b'{');
            for (i, k) in keys.iter().enumerate() {
                if i > 0 {
                    out.push(b',');
                }
                out.extend(serde_json::to_vec(k).expect("strings encode"));
                out.push(b':');
                write_canonical(out, &map[*k]);
            }
            out.push(b'}');
        }
        Value::Array(items) => {
            out.push(b'[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(b',');
                }
                write_canonical(out, item);
            }
            out.push(b']');
        }
        Value::Number(n) if n.as_f64() == Some(0.0) && n.is_f64() => out.extend(b"0.0"),
        other => out.extend(serde_json::to_vec(other).expect("scalars encode")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn canonical_bytes_ignore_key_order_nulls_and_negative_zero() {
        let a = canonical(json!({"b": 1, "a": {"y": -0.0, "x": [1.5, 2]}, "c": null}));
        let b = canonical(json!({"a": {"x": [1.5, 2], "y": 0.0}, "b": 1}));
        assert_eq!(canonical_json(&a), canonical_json(&b));
        assert_eq!(
            String::from_utf8(canonical_json(&a)).unwrap(),
            r#"{"a":{"x":[1.5,2],"y":0.0},"b":1}"#
        );
    }

    #[test]
    fn key_depends_on_every_component() {
        let base = KeyComponents {
            version: 1,
            params: json!({"p": 1.0}),
            inputs: [("mesh".to_string(), Digest::of(b"m"))].into(),
            sources: Default::default(),
        };
        let k = stage_key("flatten", &base);
        let mut v = base.clone();
        v.version = 2;
        assert_ne!(stage_key("flatten", &v), k);
        let mut p = base.clone();
        p.params = json!({"p": 2.0});
        assert_ne!(stage_key("flatten", &p), k);
        let mut i = base.clone();
        i.inputs.insert("mesh".into(), Digest::of(b"n"));
        assert_ne!(stage_key("flatten", &i), k);
        assert_ne!(stage_key("map", &base), k);
        assert_eq!(stage_key("flatten", &base.clone()), k);
    }
}
