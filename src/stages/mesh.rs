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
    Ok(StageOutput::new(artifact))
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
