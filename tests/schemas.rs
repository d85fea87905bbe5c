//! `schemas/` holds the JSON Schemas generated from the Rust types; this
//! test fails when a committed schema is stale. `ROBODRAW_BLESS=1` rewrites
//! them.

mod common;

#[test]
fn committed_schemas_match_the_types() {
    let dir = common::repo().join("schemas");
    let bless = std::env::var_os("ROBODRAW_BLESS").is_some_and(|v| v == "1");
    let mut stale = Vec::new();
    for (name, schema) in robodraw::schema::all_schemas() {
        let text = serde_json::to_string_pretty(&schema).unwrap() + "\n";
        let path = dir.join(&name);
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, &text).unwrap();
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            stale.push(name);
        }
    }
    assert!(
        stale.is_empty(),
        "stale schemas {stale:?}: run `ROBODRAW_BLESS=1 cargo test --test schemas` and commit schemas/"
    );
}

#[test]
fn the_job_schema_is_draft_07_and_describes_the_keys() {
    let s = robodraw::schema::job_schema();
    assert_eq!(s["$schema"], "http://json-schema.org/draft-07/schema#");
    let placement = &s["definitions"]["Placement"]["properties"];
    assert!(
        placement["rotation_deg"]["description"]
            .as_str()
            .unwrap()
            .contains("(3.26)")
    );
    assert_eq!(s["additionalProperties"], false);
}
