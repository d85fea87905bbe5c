//! Stage `mesh`: the object's mesh file → cleaned mesh + repair report.

use serde_json::{Value, json};

use robodraw_mesh::{LoadOptions, MeshArtifact, MeshFormat};

use super::{artifact_json, at_file};
use crate::job::{self, JobFile};
use crate::pipeline::{
    Artifacts, ExportFile, ExportOptions, SourceSpec, StageCtx, StageError, StageOutput,
};

pub fn params(job: &JobFile) -> Value {
    json!({ "object": { "units": job.job.object.units, "format": format(job) } })
}

pub fn sources(job: &JobFile) -> Vec<SourceSpec> {
    vec![SourceSpec {
        key: "object.mesh",
        path: job.job.object.mesh.clone(),
    }]
}

fn format(job: &JobFile) -> job::MeshFormat {
    job.job
        .object
        .format
        .or_else(|| job::mesh_format_from_name(&job.job.object.mesh))
        .expect("validated: the format is known")
}

pub fn run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let (path, bytes) = ctx.source("object.mesh")?;
    let format = match format(ctx.job) {
        job::MeshFormat::Obj => MeshFormat::Obj,
        job::MeshFormat::Stl => MeshFormat::Stl,
        job::MeshFormat::Ply => MeshFormat::Ply,
    };
    let opts = LoadOptions {
        metres_per_unit: ctx.job.job.object.units.metres(),
    };
    let artifact =
        robodraw_mesh::load(bytes, format, &opts).map_err(|e| StageError::new(at_file(path, e)))?;
    for line in artifact.report.summary_lines() {
        ctx.note(line);
    }
    ctx.note_opt(units_warning(&artifact.report.output, ctx.job));
    Ok(StageOutput::new(artifact))
}

/// A warning when the object's size suggests `object.units` is wrong: the
/// iiwa reaches 820 mm, so an object under 10 mm or over 3 m across is
/// almost always a mesh in metres read as millimetres, or the reverse.
fn units_warning(out: &robodraw_mesh::OutputSummary, job: &JobFile) -> Option<String> {
    let diagonal = (0..3)
        .map(|k| (out.bounds_max[k] - out.bounds_min[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    let units = job.job.object.units.name();
    if diagonal < 0.01 {
        Some(format!(
            "warning: the object is only {:.2} mm across with object.units = \"{units}\"; \
             if the file is in metres, set object.units = \"m\"",
            diagonal * 1e3
        ))
    } else if diagonal > 3.0 {
        Some(format!(
            "warning: the object is {diagonal:.1} m across with object.units = \"{units}\", \
             far beyond the arm's 0.82 m reach; if the file is in millimetres, set object.units = \"mm\""
        ))
    } else {
        None
    }
}

pub fn export(
    artifacts: &Artifacts,
    job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    let a = artifacts.get::<MeshArtifact>("mesh")?;
    let obj = robodraw_mesh::write_obj(&a.mesh, job.job.object.units.metres());
    Ok(vec![
        ExportFile::text("mesh.obj", obj),
        artifact_json::<MeshArtifact>(artifacts, "mesh")?,
    ])
}
