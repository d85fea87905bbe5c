//! Stage `pattern`: SVG or JSON strokes → resampled, smoothed strokes.

use serde_json::{Value, json};

use robodraw_pattern::{PatternFormat, PatternOptions, Strokes};

use super::{artifact_json, at_file};
use crate::job::{self, JobFile};
use crate::pipeline::{
    Artifacts, ExportFile, ExportOptions, SourceSpec, StageCtx, StageError, StageOutput,
};

pub fn params(job: &JobFile) -> Value {
    let p = &job.job.pattern;
    json!({ "pattern": {
        "spacing_mm": p.spacing_mm,
        "tolerance_mm": p.tolerance_mm,
        "px_per_inch": p.px_per_inch,
        "corner_angle_deg": p.corner_angle_deg,
        "min_stroke_length_mm": p.min_stroke_length_mm,
        "format": if is_svg(job) { "svg" } else { "json" },
    }})
}

fn is_svg(job: &JobFile) -> bool {
    job::pattern_format_from_name(&job.job.pattern.file).expect("validated: the format is known")
}

pub fn sources(job: &JobFile) -> Vec<SourceSpec> {
    vec![SourceSpec {
        key: "pattern.file",
        path: job.job.pattern.file.clone(),
    }]
}

pub fn run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let p = &ctx.job.job.pattern;
    let opts = PatternOptions {
        tolerance: p.tolerance_mm * 1e-3,
        spacing: p.spacing_mm * 1e-3,
        px_per_inch: p.px_per_inch,
        corner_angle_deg: p.corner_angle_deg,
        min_stroke_length: p.min_stroke_length_mm * 1e-3,
    };
    let format = if is_svg(ctx.job) {
        PatternFormat::Svg
    } else {
        PatternFormat::Json
    };
    let (path, bytes) = ctx.source("pattern.file")?;
    let strokes = robodraw_pattern::load(bytes, format, &opts)
        .map_err(|e| StageError::new(at_file(path, e)))?;
    let points: usize = strokes.strokes.iter().map(|s| s.points.len()).sum();
    ctx.note(format!(
        "{} strokes, {points} points",
        strokes.strokes.len()
    ));
    ctx.note_opt(coarse_spacing_warning(&strokes, p.spacing_mm));
    Ok(StageOutput::new(strokes))
}

/// Fewest points a closed stroke keeps its shape with (an octagon).
const CLOSED_MIN_POINTS: usize = 9;

/// A warning when the spacing turns closed strokes (a circle, an eye) into
/// triangles or dots: the drawing then silently loses its shape.
fn coarse_spacing_warning(strokes: &Strokes, spacing_mm: f64) -> Option<String> {
    let coarse: Vec<&robodraw_pattern::Stroke> = strokes
        .strokes
        .iter()
        .filter(|s| s.closed && s.points.len() < CLOSED_MIN_POINTS)
        .collect();
    let first = coarse.first()?;
    Some(format!(
        "warning: {} closed strokes (e.g. {}) have fewer than {} points at pattern.spacing_mm = {spacing_mm} \
         and lose their shape; lower pattern.spacing_mm (default 1)",
        coarse.len(),
        first.source,
        CLOSED_MIN_POINTS - 1,
    ))
}

pub fn export(
    artifacts: &Artifacts,
    _job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    let s = artifacts.get::<Strokes>("pattern")?;
    Ok(vec![
        ExportFile::text("pattern.svg", robodraw_pattern::to_svg(&s)),
        ExportFile::text("strokes.json", robodraw_pattern::to_json(&s)),
        artifact_json::<Strokes>(artifacts, "pattern")?,
    ])
}
