//! Stages `segment`, `flatten` and `map` (thesis 3.1–3.3).
//!
//! What goes into each stage's cache key besides its inputs' digests:
//!
//! - `segment`: `segment.*`, and for the footprint merge (3.2.2) the
//!   placement anchor and `placement.size_mm` *rounded up to the footprint
//!   ladder* ([`footprint_width_mm`]), not the size itself: the footprint
//!   disc is what segment reads of the size, and a disc a little larger than
//!   the pattern covers it as well, so every size within one rung of the
//!   ladder shares the `segment` and `flatten` artifacts (issue 12: the
//!   pad's size slider re-ran both for every new value). Without an anchor
//!   or a size there is no footprint and no placement key at all. The
//!   rotation is not read: the footprint is a disc.
//! - `flatten`: `flatten.*` only.
//! - `map`: all of `placement`, the exact size included, `pattern.spacing_mm`
//!   (points are inserted where the placed pattern is larger than drawn), and `segment.*`
//!   and `flatten.*`: when the rung's larger disc merged a neighbour that
//!   made `flatten` split the anchor chart, and the pattern therefore does
//!   not fit at the anchor (or only shrunk or clipped), `map` segments and
//!   flattens again with the disc at the exact size and maps on that
//!   ([`map_run`]); its artifact then depends on both configurations.

use serde_json::{Value, json};

use robodraw_chart::{
    Anchor, Atlas, Charts, FitMode, FitReport, FitRule, Footprint, NormalMode, Placement,
    SurfaceStrokes,
};
use robodraw_mesh::MeshArtifact;
use robodraw_pattern::Strokes;

use super::artifact_json;
use crate::job::{self, JobFile};
use crate::pipeline::{Artifacts, ExportFile, ExportOptions, StageCtx, StageError, StageOutput};

// ---- segment ---------------------------------------------------------------

/// `segment` reads `segment.*` and, for the footprint merge (3.2.2), the
/// anchor and the footprint's width ([`footprint_width_mm`]: the size rounded
/// up to the ladder) — not the exact size, so that sizes within one rung
/// share the artifact, and not the rotation: the footprint is a disc, so a
/// rotation changes nothing here. Without an anchor or a size there is no
/// footprint, and neither goes into the key.
///
/// The disc's radius also depends on the pattern's aspect ratio, which the
/// key has through the `pattern` input's digest; so the width, not the
/// radius, is what is rounded here, where only the job is known. The
/// radius is half the diagonal at that width, and rounding the width up by
/// a factor rounds the radius up by the same factor.
pub fn segment_params(job: &JobFile) -> Value {
    let p = &job.job.placement;
    let placement = match (&p.anchor, p.size_mm) {
        (Some(anchor), Some(size)) => json!({
            "anchor": anchor,
            "footprint_width_mm": footprint_width_mm(size),
        }),
        _ => Value::Null,
    };
    json!({
        "segment": job.job.segment,
        "placement": placement,
    })
}

/// Rungs of the footprint ladder per doubling of the size: 2, so rungs are
/// √2 apart.
///
/// Each new rung re-runs `segment` and `flatten` (0.3–1 s on the Stanford
/// bunny); within a rung only `map` and what follows run. A coarser ladder
/// means fewer re-segments while the pad's slider is dragged but a disc
/// larger than needed — by up to the rung ratio in radius, twice the area
/// at √2 — which may merge a neighbouring chart that the pattern does not
/// reach, and a larger chart flattens with more distortion. √2 keeps the
/// slider's 5–200 mm to 11 rungs (a drag over 20–45 mm to 3: 22.6, 32,
/// 45.3 mm) while the disc's radius stays below 1.42× the pattern's half
/// diagonal; rungs 2× apart would halve the re-segments but let the disc
/// reach 2× (4× the area), and 2^¼ would double them for a 1.19× disc.
pub const FOOTPRINT_RUNGS_PER_OCTAVE: f64 = 2.0;

/// `size_mm` rounded up to the footprint ladder 1 mm · 2^(k / 2) (k an
/// integer, [`FOOTPRINT_RUNGS_PER_OCTAVE`]): the smallest rung ≥ `size_mm`,
/// so the disc at this width still covers the pattern. A size on a rung is
/// kept exactly (32 mm stays 32 mm). Sizes that are not positive and finite
/// (the job refuses them) are returned as they are.
pub fn footprint_width_mm(size_mm: f64) -> f64 {
    if !(size_mm.is_finite() && size_mm > 0.0) {
        return size_mm;
    }
    let rung = |k: f64| (k / FOOTPRINT_RUNGS_PER_OCTAVE).exp2();
    let mut k = (size_mm.log2() * FOOTPRINT_RUNGS_PER_OCTAVE).ceil();
    // log2 rounds: never return a rung below the size, nor skip one above.
    while rung(k) < size_mm {
        k += 1.0;
    }
    while rung(k - 1.0) >= size_mm {
        k -= 1.0;
    }
    rung(k)
}

fn anchor(a: &job::Anchor) -> Anchor {
    match a {
        job::Anchor::PointMm(p) => Anchor::Point(p.map(|c| c * 1e-3)),
        job::Anchor::Face { index, bary } => Anchor::Face {
            face: *index,
            bary: *bary,
        },
    }
}

/// The disc the placed pattern covers: the anchor and half the diagonal of
/// the pattern's bounding box at the footprint width (`size_mm` rounded up
/// to the ladder by [`footprint_width_mm`], so at least half the diagonal
/// at `size_mm` and less than √2 times it; or `size_mm` itself for map's
/// exact-disc fallback). Without an
/// anchor or a size the placement search (map) chooses the chart and
/// nothing is merged.
fn footprint(job: &JobFile, strokes: &Strokes, width_mm: fn(f64) -> f64) -> Option<Footprint> {
    let p = &job.job.placement;
    let (a, size) = (p.anchor.as_ref()?, width_mm(p.size_mm?) * 1e-3);
    let [w, h] = strokes.info.size;
    let [[x0, y0], [x1, y1]] = strokes.info.bounds;
    let (bw, bh) = if x1 > x0 { (x1 - x0, y1 - y0) } else { (w, h) };
    let height = if bw > 0.0 { size * bh / bw } else { size };
    Some(Footprint {
        anchor: anchor(a),
        radius: 0.5 * size.hypot(height),
    })
}

/// `segment.*` with the footprint disc as wide as `width_mm(size_mm)`.
fn segment_config(
    job: &JobFile,
    strokes: &Strokes,
    width_mm: fn(f64) -> f64,
) -> robodraw_chart::SegmentConfig {
    let s = &job.job.segment;
    robodraw_chart::SegmentConfig {
        feature_angle_deg: s.feature_angle_deg,
        search_depth: s.search_depth,
        continuation_ratio: s.continuation_ratio,
        min_feature_length_ratio: s.min_feature_length_ratio,
        merge_distance_ratio: s.merge_distance_ratio,
        max_normal_deviation_deg: s.max_normal_deviation_deg,
        max_chart_faces: s.max_chart_faces,
        min_chart_faces: s.min_chart_faces,
        footprint: footprint(job, strokes, width_mm),
    }
}

pub fn segment_run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let mesh = ctx.input::<MeshArtifact>("mesh")?;
    let strokes = ctx.input::<Strokes>("pattern")?;
    let cfg = segment_config(ctx.job, &strokes, footprint_width_mm);
    let charts = robodraw_chart::segment(&mesh.mesh, &cfg)
        .map_err(|e| StageError::new(format!("segment: {e}")))?;
    ctx.note(format!(
        "{} charts, {} feature edges",
        charts.chart_count,
        charts.feature_edges.len()
    ));
    Ok(StageOutput::new(charts))
}

pub fn segment_export(
    artifacts: &Artifacts,
    _job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    let mesh = artifacts.get::<MeshArtifact>("mesh")?;
    let charts = artifacts.get::<Charts>("segment")?;
    Ok(vec![
        ExportFile::text(
            "charts.obj",
            charts_obj(&mesh.mesh, &charts, _job.job.object.units.metres()),
        ),
        artifact_json::<Charts>(artifacts, "segment")?,
    ])
}

/// The mesh as OBJ with one group per chart (`g chart_<id>`), in the mesh
/// file's units, so MeshLab or Blender show the segmentation.
fn charts_obj(mesh: &robodraw_mesh::Mesh, charts: &Charts, metres_per_unit: f64) -> String {
    use std::fmt::Write;
    let mut out = format!("# robodraw segment: {} charts\n", charts.chart_count);
    for p in &mesh.positions {
        let _ = writeln!(
            out,
            "v {} {} {}",
            p[0] / metres_per_unit,
            p[1] / metres_per_unit,
            p[2] / metres_per_unit
        );
    }
    let mut order: Vec<u32> = (0..mesh.faces.len() as u32).collect();
    order.sort_by_key(|&f| (charts.face_chart[f as usize], f));
    let mut current = u32::MAX;
    for f in order {
        let c = charts.face_chart[f as usize];
        if c != current {
            let _ = writeln!(out, "g chart_{c}");
            current = c;
        }
        let [a, b, d] = mesh.faces[f as usize];
        let _ = writeln!(out, "f {} {} {}", a + 1, b + 1, d + 1);
    }
    out
}

// ---- flatten ---------------------------------------------------------------

pub fn flatten_params(job: &JobFile) -> Value {
    json!({ "flatten": job.job.flatten })
}

fn flatten_config(job: &JobFile) -> robodraw_chart::FlattenConfig {
    let f = &job.job.flatten;
    robodraw_chart::FlattenConfig {
        method: f.method,
        max_qc_mean: f.max_qc_mean,
        max_area_p99: f.max_area_p99,
        ..Default::default()
    }
}

pub fn flatten_run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let mesh = ctx.input::<MeshArtifact>("mesh")?;
    let charts = ctx.input::<Charts>("segment")?;
    let atlas = robodraw_chart::flatten(&mesh.mesh, &charts, &flatten_config(ctx.job))
        .map_err(|e| StageError::new(format!("flatten: {e}")))?;
    let flipped: u32 = atlas.charts.iter().map(|c| c.metrics.flipped).sum();
    let worst = atlas
        .charts
        .iter()
        .map(|c| c.metrics.qc_mean)
        .fold(1.0, f64::max);
    ctx.note(format!(
        "{} charts from {} segment charts, {flipped} flipped triangles, worst area-weighted σ1/σ2 {worst:.4}",
        atlas.charts.len(),
        charts.chart_count
    ));
    ctx.note(arap_note(&atlas));
    if let Some(a) = charts.anchor_chart
        && let Some(c) = atlas.charts.iter().find(|c| c.source_chart == a)
    {
        let parts = atlas.charts.iter().filter(|c| c.source_chart == a).count();
        ctx.note(format!(
            "anchor chart: {} faces, σ1/σ2 mean {:.4} (p99 {:.4}), area distortion p99 {:.3}{}",
            c.faces.len(),
            c.metrics.qc_mean,
            c.metrics.qc_p99,
            c.metrics.area_p99,
            if parts > 1 {
                format!(" — split into {parts} parts to flatten without folds")
            } else {
                String::new()
            }
        ));
    }
    Ok(StageOutput::new(atlas))
}

/// What the ARAP refinement did over the atlas.
fn arap_note(atlas: &Atlas) -> String {
    use robodraw_chart::ArapOutcome;
    let mut iterations: Vec<u32> = atlas.charts.iter().map(|c| c.arap.iterations).collect();
    iterations.sort_unstable();
    let count = |o| atlas.charts.iter().filter(|c| c.arap.outcome == o).count();
    let used = atlas
        .charts
        .iter()
        .filter(|c| c.method == robodraw_chart::FlattenMethod::Arap)
        .count();
    format!(
        "ARAP: {} charts converged, {} stopped at the iteration cap, {} folded (LSCM kept); \
         iterations median {}, most {}; {used} of {} charts use ARAP",
        count(ArapOutcome::Converged),
        count(ArapOutcome::IterationCap),
        count(ArapOutcome::Folded),
        iterations.get(iterations.len() / 2).copied().unwrap_or(0),
        iterations.last().copied().unwrap_or(0),
        atlas.charts.len()
    )
}

pub fn flatten_export(
    artifacts: &Artifacts,
    _job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    let mesh = artifacts.get::<MeshArtifact>("mesh")?;
    let atlas = artifacts.get::<Atlas>("flatten")?;
    let mut files: Vec<ExportFile> = atlas
        .charts
        .iter()
        .map(|c| {
            ExportFile::text(
                format!("chart-{:03}.obj", c.id),
                robodraw_chart::export::chart_obj(&mesh.mesh, c),
            )
        })
        .collect();
    files.push(artifact_json::<Atlas>(artifacts, "flatten")?);
    Ok(files)
}

// ---- map -------------------------------------------------------------------

/// All of `placement`, `pattern.spacing_mm` (kept on the surface: points
/// are inserted where the placed pattern is larger than drawn), and
/// `segment.*` and `flatten.*` for the exact-disc fallback of [`map_run`].
pub fn map_params(job: &JobFile) -> Value {
    json!({
        "placement": job.job.placement,
        "spacing_mm": job.job.pattern.spacing_mm,
        "segment": job.job.segment,
        "flatten": job.job.flatten,
    })
}

pub fn map_run(ctx: &mut StageCtx<'_>) -> Result<StageOutput, StageError> {
    let mesh = ctx.input::<MeshArtifact>("mesh")?;
    let atlas = ctx.input::<Atlas>("flatten")?;
    let strokes = ctx.input::<Strokes>("pattern")?;
    let p = &ctx.job.job.placement;
    let placed = place(&mesh.mesh, &strokes, ctx.job, &atlas)?;
    if placed.exact.is_some() {
        let size = p.size_mm.unwrap_or_default();
        ctx.note(format!(
            "flatten split the anchor chart segmented for the footprint's {:.1} mm rung, and the \
             pattern lost its fit there; segmented and flattened again with the disc at \
             placement.size_mm = {size:.1}",
            footprint_width_mm(size)
        ));
    }
    let surface = match placed.surface {
        Err(robodraw_chart::MapError::DoesNotFitAtAnchor(mut e)) => {
            confirm_nearest(&mesh.mesh, &strokes, ctx.job, &mut e);
            Err(robodraw_chart::MapError::DoesNotFitAtAnchor(e))
        }
        r => r,
    };
    let surface = surface.map_err(|e| StageError::new(format!("map: {e}")))?;
    let points: usize = surface.strokes.iter().map(|s| s.points.len()).sum();
    let worst_len = surface
        .strokes
        .iter()
        .map(|s| (s.length_ratio - 1.0).abs())
        .fold(0.0, f64::max);
    let worst_angle = surface
        .strokes
        .iter()
        .map(|s| s.max_corner_angle_error_deg)
        .fold(0.0, f64::max);
    ctx.note(format!(
        "{} strokes, {points} points on chart {}; length off by at most {:.2} %, corner angles by at most {worst_angle:.2}°",
        surface.strokes.len(),
        surface.chart,
        100.0 * worst_len
    ));
    ctx.note(fit_note(&surface.fit, surface.chart, p.margin));
    ctx.note_opt(shrink_warning(&surface.fit));
    for line in distortion_notes(&surface, &strokes) {
        ctx.note(line);
    }
    let pl = &surface.placement;
    ctx.note(format!(
        "placed at {:.4} surface mm per pattern mm, turned {:.1}° in the chart{}",
        pl.surface_scale,
        pl.rotation_deg,
        if pl.mirrored {
            " (chart mirrored, pattern flipped back)"
        } else {
            ""
        }
    ));
    Ok(StageOutput::new(surface))
}

/// The chart library's placement settings from `placement.*`, with
/// `pattern.spacing_mm` kept on the surface.
fn placement(job: &JobFile) -> Placement {
    let p = &job.job.placement;
    Placement {
        spacing: Some(job.job.pattern.spacing_mm * 1e-3),
        anchor: p.anchor.as_ref().map(anchor),
        size: p.size_mm.map(|s| s * 1e-3),
        gamma: p.gamma,
        margin: p.margin,
        fit: match p.fit {
            job::Fit::Refuse => FitMode::Refuse,
            job::Fit::Shrink => FitMode::Shrink,
        },
        rotation: p.rotation_deg.to_radians(),
        up: p.up,
        clip: p.clip,
        normals: match p.normals {
            job::Normals::Interpolated => NormalMode::Interpolated,
            job::Normals::Face => NormalMode::Face,
        },
    }
}

/// What [`place`] did.
struct Placed {
    surface: Result<SurfaceStrokes, robodraw_chart::MapError>,
    /// The atlas of the disc at the exact size, when the rung's lost the
    /// fit and this one was used: `surface.chart` is one of its charts.
    exact: Option<Atlas>,
}

/// The pattern placed as `job` says on `atlas` (segmented for the job's
/// footprint rung), or on the atlas of the disc at the exact size when the
/// rung's larger disc cost the fit ([`rung_disc_cost_the_fit`]).
fn place(
    mesh: &robodraw_mesh::Mesh,
    strokes: &Strokes,
    job: &JobFile,
    atlas: &Atlas,
) -> Result<Placed, StageError> {
    let placement = placement(job);
    let surface = robodraw_chart::map(mesh, atlas, strokes, &placement);
    if !rung_disc_cost_the_fit(job, atlas, &surface) {
        return Ok(Placed {
            surface,
            exact: None,
        });
    }
    let exact = segment_and_flatten(mesh, strokes, job, |size| size)?;
    Ok(Placed {
        surface: robodraw_chart::map(mesh, &exact, strokes, &placement),
        exact: Some(exact),
    })
}

/// `segment` and `flatten` as their stages run them, with the footprint
/// disc as wide as `width_mm(size_mm)`.
fn segment_and_flatten(
    mesh: &robodraw_mesh::Mesh,
    strokes: &Strokes,
    job: &JobFile,
    width_mm: fn(f64) -> f64,
) -> Result<Atlas, StageError> {
    let charts = robodraw_chart::segment(mesh, &segment_config(job, strokes, width_mm))
        .map_err(|e| StageError::new(format!("map: segment again: {e}")))?;
    robodraw_chart::flatten(mesh, &charts, &flatten_config(job))
        .map_err(|e| StageError::new(format!("map: flatten again: {e}")))
}

/// The nearest anchor where the size fits is found on the chart cut for
/// the job's anchor, but a job anchored there has its chart cut around the
/// new anchor, which may differ (issue 11: on the rabbit at 110–125 mm the
/// hinted anchor then failed). So the hint is confirmed here as that job
/// would run (its rung's segment and flatten, then [`place`]), at the
/// anchor rounded as the message prints it; if it does not hold there, the
/// message says so instead of naming it. (Following the re-cut chart's own
/// hint further was tried: on the rabbit's flank at 105–125 mm it never
/// found an anchor the first hint had not.) This costs one segment and
/// flatten (0.3–1 s on the bunny), and only in a refusal with a hint.
fn confirm_nearest(
    mesh: &robodraw_mesh::Mesh,
    strokes: &Strokes,
    job: &JobFile,
    e: &mut robodraw_chart::NotFitAtAnchor,
) {
    let Some(hint) = e.nearest.take() else {
        return;
    };
    let point_mm = hint.point.map(|c| (c * 1e4).round() / 10.0);
    let mut moved = job.clone();
    moved.job.placement.anchor = Some(job::Anchor::PointMm(point_mm));
    // A hint that cannot even be cut around is not confirmed either.
    let holds = segment_and_flatten(mesh, strokes, &moved, footprint_width_mm)
        .and_then(|atlas| place(mesh, strokes, &moved, &atlas))
        .is_ok_and(|placed| placed.surface.is_ok());
    if holds {
        e.nearest = Some(robodraw_chart::NearestAnchor {
            point: point_mm.map(|c| c * 1e-3),
            ..hint
        });
    } else {
        e.nearest_refuted = true;
    }
}

/// Whether the rung's disc (larger than the pattern's, [`footprint_width_mm`])
/// is to blame for a placement at the anchor that is refused, shrunk or
/// clipped: the anchor's segment chart was split by `flatten` (a larger
/// disc merges more, and a larger chart may not flatten in one piece), and
/// the rung is above the exact size, so a disc at the exact size merges
/// less. Then [`map_run`] tries that disc; its cost (`segment` and
/// `flatten` once more, 0.3–1 s on the bunny) is paid only here.
fn rung_disc_cost_the_fit(
    job: &JobFile,
    atlas: &Atlas,
    surface: &Result<SurfaceStrokes, robodraw_chart::MapError>,
) -> bool {
    let p = &job.job.placement;
    let (Some(_), Some(size)) = (&p.anchor, p.size_mm) else {
        return false;
    };
    if footprint_width_mm(size) <= size {
        return false;
    }
    let split = |chart: u32| {
        let source = atlas
            .charts
            .iter()
            .find(|c| c.id == chart)
            .map(|c| c.source_chart);
        atlas
            .charts
            .iter()
            .filter(|c| Some(c.source_chart) == source)
            .count()
            > 1
    };
    match surface {
        Err(robodraw_chart::MapError::DoesNotFitAtAnchor(e)) => e.split.1 > 1,
        Ok(s) => matches!(s.fit.rule, FitRule::Shrunk | FitRule::Clipped) && split(s.chart),
        Err(_) => false,
    }
}

/// Which chart, how large and why (issue 11: "largest that fits: 0.62 of
/// the γ fit").
fn fit_note(fit: &FitReport, chart: u32, margin: f64) -> String {
    let why = match fit.rule {
        FitRule::Largest => format!(
            "largest that fits on any chart: {:.2} of the γ fit, {:.0} % margin",
            fit.of_gamma_fit,
            margin * 100.0
        ),
        FitRule::Sized => format!(
            "placement.size_mm, where it has the most room ({:.0} % margin at least)",
            margin * 100.0
        ),
        FitRule::LargestAtAnchor => format!(
            "largest that fits at the anchor: {:.2} of the γ fit, {:.0} % margin",
            fit.of_gamma_fit,
            margin * 100.0
        ),
        FitRule::AtAnchor => "placement.size_mm at the anchor".into(),
        FitRule::Shrunk => format!(
            "shrunk to the largest that fits ({:.0} % margin)",
            margin * 100.0
        ),
        FitRule::Clipped => "placement.size_mm at the anchor, clipped to the chart".into(),
    };
    format!("chart {chart}, {:.1} mm wide ({why})", fit.width * 1e3)
}

/// The warning `placement.fit = "shrink"` owes the user.
fn shrink_warning(fit: &FitReport) -> Option<String> {
    let requested = fit.requested?;
    Some(format!(
        "warning: placement.size_mm = {:.1} does not fit; shrunk to {:.1} mm (placement.fit = \"shrink\")",
        requested * 1e3,
        fit.width * 1e3
    ))
}

/// Strokes listed one by one in the summary; the artifact has them all.
const LISTED_STROKES: usize = 12;

/// Every stroke's length error and worst corner under both flattenings
/// (the first [`LISTED_STROKES`] one by one, then the worst of all), and
/// the 99th percentile of the corner error over all corners together.
fn distortion_notes(surface: &SurfaceStrokes, strokes: &Strokes) -> Vec<String> {
    use robodraw_chart::MethodDistortion;
    let fmt = |d: Option<MethodDistortion>| match d {
        Some(d) => format!(
            "{:+.1} % {:.1}°",
            d.length_error_pct, d.max_corner_angle_error_deg
        ),
        None => "—".to_string(),
    };
    let mut out = vec![format!(
        "distortion per stroke (length error, worst corner), lscm | arap; the chart uses {}:",
        surface.method.name()
    )];
    for (i, d) in surface.distortion.iter().enumerate().take(LISTED_STROKES) {
        let source = strokes.strokes.get(i).map_or("", |s| s.source.as_str());
        out.push(format!(
            "  stroke {i} ({source}): {} | {}",
            fmt(d.lscm),
            fmt(d.arap)
        ));
    }
    let worst = |pick: fn(&robodraw_chart::StrokeDistortion) -> Option<MethodDistortion>| {
        let all: Vec<MethodDistortion> = surface.distortion.iter().filter_map(pick).collect();
        (!all.is_empty()).then(|| MethodDistortion {
            length_error_pct: all
                .iter()
                .map(|d| d.length_error_pct)
                .fold(0.0, |a: f64, b| if b.abs() > a.abs() { b } else { a }),
            max_corner_angle_error_deg: all
                .iter()
                .map(|d| d.max_corner_angle_error_deg)
                .fold(0.0, f64::max),
        })
    };
    out.push(format!(
        "  worst of {} strokes: {} | {}",
        surface.distortion.len(),
        fmt(worst(|d| d.lscm)),
        fmt(worst(|d| d.arap))
    ));
    let p99 = |d: Option<f64>| d.map_or("—".to_string(), |d| format!("{d:.1}°"));
    out.push(format!(
        "  corner error p99 over every corner of all strokes: {} | {}",
        p99(surface.corner_angle_error_p99.lscm),
        p99(surface.corner_angle_error_p99.arap)
    ));
    out
}

pub fn map_export(
    artifacts: &Artifacts,
    job: &JobFile,
    _opts: &ExportOptions,
) -> Result<Vec<ExportFile>, StageError> {
    let mesh = artifacts.get::<MeshArtifact>("mesh")?;
    let atlas = artifacts.get::<Atlas>("flatten")?;
    let surface = artifacts.get::<SurfaceStrokes>("map")?;
    // The chart map drew on: the rung's atlas, or the exact disc's when map
    // fell back to it (deterministic: the same decision map made).
    let strokes = artifacts.get::<Strokes>("pattern")?;
    let exact = place(&mesh.mesh, &strokes, job, &atlas)?.exact;
    let atlas = exact.as_ref().unwrap_or(&atlas);
    let chart = atlas.charts.get(surface.chart as usize).ok_or_else(|| {
        StageError::new(format!(
            "map names chart {} but the atlas has {}",
            surface.chart,
            atlas.charts.len()
        ))
    })?;
    Ok(vec![
        ExportFile::text("strokes.obj", robodraw_chart::export::strokes_obj(&surface)),
        ExportFile::text(
            "placed.svg",
            robodraw_chart::export::chart_svg(&mesh.mesh, chart, Some(&surface)),
        ),
        ExportFile {
            name: "placed.png".into(),
            bytes: robodraw_chart::export::chart_png(&mesh.mesh, chart, Some(&surface), 1024),
        },
        artifact_json::<SurfaceStrokes>(artifacts, "map")?,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_footprint_width_is_the_smallest_rung_not_below_the_size() {
        assert_eq!(footprint_width_mm(32.0), 32.0);
        assert_eq!(footprint_width_mm(1.0), 1.0);
        assert_eq!(footprint_width_mm(0.5), 0.5);
        let mut size = 0.3;
        while size < 500.0 {
            let w = footprint_width_mm(size);
            assert!(w >= size, "{size} → {w}");
            assert!(
                w < size * std::f64::consts::SQRT_2 * (1.0 + 1e-12),
                "{size} → {w}"
            );
            // A rung: 2^(k / 2) for an integer k.
            let k = (w.log2() * FOOTPRINT_RUNGS_PER_OCTAVE).round();
            assert!((w - (k / FOOTPRINT_RUNGS_PER_OCTAVE).exp2()).abs() <= 1e-12 * w);
            size *= 1.013;
        }
        // 40 and 45 mm share the rung 45.25 mm; 46 mm is on the next (64 mm).
        assert_eq!(footprint_width_mm(40.0), footprint_width_mm(45.0));
        assert_eq!(footprint_width_mm(46.0), 64.0);
        assert!((footprint_width_mm(40.0) - 32.0 * std::f64::consts::SQRT_2).abs() < 1e-12);
    }

    #[test]
    fn segment_params_hold_the_rung_not_the_size() {
        let rabbit = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/rabbit.toml");
        let rabbit = JobFile::load(&rabbit).unwrap_or_else(|d| panic!("{d}"));
        assert!(rabbit.job.placement.anchor.is_some());
        let job = |size: f64| {
            let mut j = rabbit.clone();
            j.job.placement.size_mm = Some(size);
            j
        };
        assert_eq!(segment_params(&job(33.0)), segment_params(&job(45.0)));
        assert_ne!(segment_params(&job(33.0)), segment_params(&job(46.0)));
        assert_ne!(segment_params(&job(32.0)), segment_params(&job(33.0)));
        let p = segment_params(&job(33.0));
        assert_eq!(
            p["placement"]["footprint_width_mm"],
            json!(footprint_width_mm(33.0))
        );
        assert!(p["placement"].get("size_mm").is_none(), "{p}");
        // No anchor: no footprint, so no placement key at all.
        let mut free = job(33.0);
        free.job.placement.anchor = None;
        assert!(segment_params(&free)["placement"].is_null());
    }
}
