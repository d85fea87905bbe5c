//! `robodraw graph`: the stage DAG as Graphviz dot or JSON.

use serde_json::json;

use robodraw::job::JobFile;
use robodraw::pipeline::canonical_json;
use robodraw::stages::PIPELINE;

use super::Failure;

/// Prints the graph of `job`'s pipeline.
pub fn graph(job: &JobFile, as_json: bool) -> Result<u8, Failure> {
    let stages: Vec<serde_json::Value> = PIPELINE
        .stages
        .iter()
        .map(|s| {
            let params = (s.params)(job);
            let reads: Vec<String> = params
                .as_object()
                .map(|o| o.keys().map(|k| format!("{k}.*")).collect())
                .unwrap_or_default();
            let sources: Vec<serde_json::Value> = (s.sources)(job)
                .into_iter()
                .map(|src| json!({"key": src.key, "path": src.path}))
                .collect();
            json!({
                "name": s.name,
                "version": s.version,
                "summary": s.summary,
                "artifact": s.artifact,
                "inputs": s.inputs,
                "reads": reads,
                "sources": sources,
                "params_bytes": canonical_json(&params).len(),
            })
        })
        .collect();
    if as_json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"job": job.display, "stages": stages}))
                .expect("json")
        );
        return Ok(0);
    }
    println!("digraph robodraw {{");
    println!("  rankdir=LR; node [shape=box, fontname=\"Helvetica\"];");
    for s in &stages {
        let name = s["name"].as_str().unwrap_or_default();
        let reads: Vec<&str> = s["reads"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|r| r.as_str())
            .collect();
        println!("  \"{name}\" [label=\"{name}\\n{}\"];", reads.join(" "));
        for i in s["inputs"].as_array().into_iter().flatten() {
            println!("  \"{}\" -> \"{name}\";", i.as_str().unwrap_or_default());
        }
        for src in s["sources"].as_array().into_iter().flatten() {
            let path = src["path"].as_str().unwrap_or_default();
            println!("  \"{path}\" [shape=note]; \"{path}\" -> \"{name}\";");
        }
    }
    println!("}}");
    Ok(0)
}
