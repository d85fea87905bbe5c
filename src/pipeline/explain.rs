//! Why a stage will run: a typed reason (as cargo's `DirtyReason`), found by
//! comparing the stage's key components with those of the job's last run.

use serde_json::Value;

use crate::cache::{KeyComponents, StageRecord};

/// One job key whose value differs from the last run.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamChange {
    /// Dotted key path, e.g. `placement.rotation_deg`.
    pub key: String,
    /// Value last time (`None`: unset).
    pub old: Option<Value>,
    /// Value now.
    pub new: Option<Value>,
}

/// Why a stage runs.
#[derive(Clone, Debug, PartialEq)]
pub enum Reason {
    /// `--force` named it.
    Forced,
    /// The stage never caches (hardware, side effects).
    NotCacheable,
    /// No cache entry and no earlier run of this job to compare with.
    NoEntry,
    /// Same inputs as the last run, but the entry is gone.
    EntryMissing,
    /// Same inputs as the last run, in which it failed.
    FailedLastTime,
    /// The entry was corrupt and has been dropped.
    EntryDropped(String),
    /// The stage's code version changed.
    VersionBumped {
        /// Version of the last run.
        old: u32,
        /// Version now.
        new: u32,
    },
    /// Job keys the stage reads changed.
    ParamChanged(Vec<ParamChange>),
    /// A source file's content changed.
    SourceChanged {
        /// Job key naming it.
        key: String,
        /// Path as written now.
        path: String,
    },
    /// An input artifact differs from the last run's.
    InputChanged(String),
    /// An upstream stage will run first; whether its output changes is
    /// known only then.
    UpstreamRuns(String),
}

impl std::fmt::Display for Reason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reason::Forced => f.write_str("forced with --force"),
            Reason::NotCacheable => f.write_str("this stage always runs"),
            Reason::NoEntry => f.write_str("no cache entry"),
            Reason::EntryMissing => f.write_str("its cache entry is gone (cleaned or collected)"),
            Reason::FailedLastTime => f.write_str("it failed in the last run (nothing was cached)"),
            Reason::EntryDropped(why) => write!(f, "its cache entry was dropped: {why}"),
            Reason::VersionBumped { old, new } => {
                write!(f, "stage version bumped from {old} to {new}")
            }
            Reason::ParamChanged(changes) => {
                let parts: Vec<String> = changes
                    .iter()
                    .map(|c| {
                        format!(
                            "job key `{}` changed from {} to {}",
                            c.key,
                            show(&c.old),
                            show(&c.new)
                        )
                    })
                    .collect();
                f.write_str(&parts.join("; "))
            }
            Reason::SourceChanged { key, path } => write!(f, "file `{path}` (`{key}`) changed"),
            Reason::InputChanged(stage) => write!(f, "input `{stage}` changed"),
            Reason::UpstreamRuns(stage) => write!(f, "input `{stage}` will be rebuilt first"),
        }
    }
}

fn show(v: &Option<Value>) -> String {
    match v {
        None => "(unset)".into(),
        Some(v) => v.to_string(),
    }
}

/// The reason a stage with components `now` is not cached, given the
/// components it had in the job's last run.
pub fn why(previous: Option<&StageRecord>, now: &KeyComponents) -> Reason {
    let Some(prev) = previous.map(|p| &p.components) else {
        return Reason::NoEntry;
    };
    if prev.version != now.version {
        return Reason::VersionBumped {
            old: prev.version,
            new: now.version,
        };
    }
    let mut changes = Vec::new();
    diff("", Some(&prev.params), Some(&now.params), &mut changes);
    if !changes.is_empty() {
        return Reason::ParamChanged(changes);
    }
    for (key, s) in &now.sources {
        if prev.sources.get(key).map(|p| p.digest) != Some(s.digest) {
            return Reason::SourceChanged {
                key: key.clone(),
                path: s.path.clone(),
            };
        }
    }
    for (stage, d) in &now.inputs {
        if prev.inputs.get(stage) != Some(d) {
            return Reason::InputChanged(stage.clone());
        }
    }
    if previous.is_some_and(|p| p.failed) {
        return Reason::FailedLastTime;
    }
    Reason::EntryMissing
}

fn diff(path: &str, old: Option<&Value>, new: Option<&Value>, out: &mut Vec<ParamChange>) {
    match (old, new) {
        (Some(Value::Object(a)), Some(Value::Object(b))) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                diff(&p, a.get(k), b.get(k), out);
            }
        }
        (a, b) if a != b => out.push(ParamChange {
            key: path.to_string(),
            old: a.cloned(),
            new: b.cloned(),
        }),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::Digest;
    use serde_json::json;

    fn comps(params: Value) -> KeyComponents {
        KeyComponents {
            version: 1,
            params,
            inputs: Default::default(),
            sources: Default::default(),
        }
    }

    #[test]
    fn names_the_changed_key_with_old_and_new_value() {
        let prev = StageRecord {
            key: Digest::of(b""),
            components: comps(json!({"placement": {"rotation_deg": 0.0, "gamma": 0.8}})),
            failed: false,
        };
        let now = comps(json!({"placement": {"rotation_deg": 30.0, "gamma": 0.8}}));
        let r = why(Some(&prev), &now);
        assert_eq!(
            r.to_string(),
            "job key `placement.rotation_deg` changed from 0.0 to 30.0"
        );
    }

    #[test]
    fn unset_keys_show_as_unset() {
        let prev = StageRecord {
            key: Digest::of(b""),
            components: comps(json!({"placement": {}})),
            failed: false,
        };
        let now = comps(json!({"placement": {"size_mm": 50.0}}));
        assert_eq!(
            why(Some(&prev), &now).to_string(),
            "job key `placement.size_mm` changed from (unset) to 50.0"
        );
    }

    #[test]
    fn same_inputs_as_a_failed_run_say_it_failed() {
        let prev = StageRecord {
            key: Digest::of(b""),
            components: comps(json!({"a": 1})),
            failed: true,
        };
        assert_eq!(
            why(Some(&prev), &comps(json!({"a": 1}))),
            Reason::FailedLastTime
        );
        let prev = StageRecord {
            failed: false,
            ..prev
        };
        assert_eq!(
            why(Some(&prev), &comps(json!({"a": 1}))),
            Reason::EntryMissing
        );
    }

    #[test]
    fn no_previous_run_means_no_entry() {
        assert_eq!(why(None, &comps(json!({}))), Reason::NoEntry);
    }
}
