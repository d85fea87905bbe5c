//! Semantic checks of a parsed job: values in range, files present. Each
//! failure points at the offending key's value in the job file.

use super::{Anchor, JobFile, PoseValue};
use crate::diag::Diagnostic;

/// Checks `file.job`; the first problem found is returned.
pub fn validate(file: &JobFile) -> Result<(), Diagnostic> {
    let j = &file.job;
    existing_file(file, &["object", "mesh"], &j.object.mesh)?;
    if j.object.format.is_none() && mesh_format_from_name(&j.object.mesh).is_none() {
        return Err(file
            .error_at(&["object", "mesh"], format!("cannot tell the mesh format of `{}` from its extension", j.object.mesh))
            .with_hint("use a .obj, .stl or .ply file, or set `format = \"obj\"` (or stl, ply) under [object]"));
    }
    existing_file(file, &["pattern", "file"], &j.pattern.file)?;
    if pattern_format_from_name(&j.pattern.file).is_none() {
        return Err(file
            .error_at(
                &["pattern", "file"],
                format!("cannot tell the pattern format of `{}`", j.pattern.file),
            )
            .with_hint("use an .svg file or a .json stroke list"));
    }
    bounded(
        file,
        &["pattern", "spacing_mm"],
        j.pattern.spacing_mm,
        0.01,
        100.0,
    )?;
    bounded(
        file,
        &["pattern", "tolerance_mm"],
        j.pattern.tolerance_mm,
        1e-4,
        10.0,
    )?;
    if let Some(ppi) = j.pattern.px_per_inch {
        positive(file, &["pattern", "px_per_inch"], ppi)?;
    }
    in_range(
        file,
        &["pattern", "corner_angle_deg"],
        j.pattern.corner_angle_deg,
        0.0,
        180.0,
    )?;
    non_negative(
        file,
        &["pattern", "min_stroke_length_mm"],
        j.pattern.min_stroke_length_mm,
    )?;

    validate_segment(file)?;
    for (key, limit) in [
        ("max_qc_mean", j.flatten.max_qc_mean),
        ("max_area_p99", j.flatten.max_area_p99),
    ] {
        if let Some(v) = limit
            && !(v >= 1.0 && v.is_finite())
        {
            return Err(file
                .error_at(
                    &["flatten", key],
                    format!("`flatten.{key}` must be at least 1, got {v}"),
                )
                .with_hint("1 is distortion-free; e.g. 1.05 for σ1/σ2, 4 for the area ratio"));
        }
    }

    validate_placement(file)?;

    // Bounds beyond the physically sensible: a pen that crawls at 10⁻⁶ mm/s
    // or lifts a kilometre would make billions of knots or samples, and
    // the stage would run out of memory instead of saying what is wrong.
    let p = &j.path;
    bounded(file, &["path", "lift_mm"], p.lift_mm, 0.01, 1000.0)?;
    bounded(file, &["path", "speed_mm_s"], p.speed_mm_s, 0.1, 5000.0)?;
    bounded(
        file,
        &["path", "travel_speed_mm_s"],
        p.travel_speed_mm_s,
        0.1,
        5000.0,
    )?;
    bounded(file, &["path", "accel_mm_s2"], p.accel_mm_s2, 1.0, 1e6)?;
    bounded(
        file,
        &["path", "angular_speed_deg_s"],
        p.angular_speed_deg_s,
        0.1,
        3600.0,
    )?;
    bounded(
        file,
        &["path", "transition_spacing_mm"],
        p.transition_spacing_mm,
        0.1,
        1000.0,
    )?;
    bounded(
        file,
        &["path", "pen_axis_smoothing_mm"],
        p.pen_axis_smoothing_mm,
        0.0,
        1000.0,
    )?;
    bounded(
        file,
        &["path", "pen_length_mm"],
        p.pen_length_mm,
        0.0,
        2000.0,
    )?;
    bounded(
        file,
        &["path", "max_key_turn_deg"],
        p.max_key_turn_deg,
        0.1,
        90.0,
    )?;

    let key = ["timing", "smoothing_ms"];
    ratio(file, &key, j.timing.smoothing_ms, 5.0, 1000.0).map_err(|d| {
        d.with_hint(
            "the time-optimal law's smoothing window (30 ms by default): \
             below the check's 5 ms samples it smooths nothing",
        )
    })?;

    let f = &j.force;
    non_negative(file, &["force", "target_n"], f.target_n)?;
    bounded(file, &["force", "ramp_s"], f.ramp_s, 0.0, 60.0)?;
    positive(file, &["force", "limit_n"], f.limit_n)?;
    if f.target_n > f.limit_n {
        return Err(file
            .error_at(
                &["force", "target_n"],
                format!(
                    "target force {} N exceeds the force limit {} N",
                    f.target_n, f.limit_n
                ),
            )
            .with_hint("lower force.target_n or raise force.limit_n"));
    }

    validate_pose(file)?;
    validate_execute(file)?;
    if let Some(urdf) = &j.robot.urdf {
        existing_file(file, &["robot", "urdf"], urdf)?;
    }
    bounded(
        file,
        &["robot", "tool_length_mm"],
        j.robot.tool_length_mm,
        1.0,
        2000.0,
    )
}

fn validate_segment(file: &JobFile) -> Result<(), Diagnostic> {
    let s = &file.job.segment;
    in_range(
        file,
        &["segment", "feature_angle_deg"],
        s.feature_angle_deg,
        0.0,
        180.0,
    )?;
    in_range(
        file,
        &["segment", "max_normal_deviation_deg"],
        s.max_normal_deviation_deg,
        0.0,
        180.0,
    )?;
    ratio(
        file,
        &["segment", "continuation_ratio"],
        s.continuation_ratio,
        0.01,
        1.0,
    )?;
    ratio(
        file,
        &["segment", "min_feature_length_ratio"],
        s.min_feature_length_ratio,
        0.0,
        0.99,
    )?;
    ratio(
        file,
        &["segment", "merge_distance_ratio"],
        s.merge_distance_ratio,
        0.0,
        1.0,
    )?;
    bounded(
        file,
        &["segment", "search_depth"],
        s.search_depth as f64,
        1.0,
        12.0,
    )?;
    if s.max_chart_faces < s.min_chart_faces.max(1) {
        let key = if file.has_key(&["segment", "min_chart_faces"]) {
            "min_chart_faces"
        } else {
            "max_chart_faces"
        };
        return Err(file
            .error_at(
                &["segment", key],
                format!(
                    "`segment.max_chart_faces` ({}) is below `min_chart_faces` ({})",
                    s.max_chart_faces, s.min_chart_faces
                ),
            )
            .with_hint(
                "raise max_chart_faces (default 30000) or lower min_chart_faces (default 50)",
            ));
    }
    Ok(())
}

fn validate_placement(file: &JobFile) -> Result<(), Diagnostic> {
    let pl = &file.job.placement;
    if let Some(size) = pl.size_mm {
        positive(file, &["placement", "size_mm"], size)?;
    }
    if !(pl.gamma > 0.0 && pl.gamma <= 1.0) {
        return Err(file
            .error_at(
                &["placement", "gamma"],
                format!("gamma must be in (0, 1], got {}", pl.gamma),
            )
            .with_hint("γ scales the fitted pattern (3.25); 0.8 leaves a margin"));
    }
    if !(0.0..0.5).contains(&pl.margin) {
        return Err(file
            .error_at(
                &["placement", "margin"],
                format!("margin must be in [0, 0.5), got {}", pl.margin),
            )
            .with_hint(
                "a fraction of the pattern's size kept clear of the chart's edge; 0.02 is 2 %",
            ));
    }
    finite(file, &["placement", "rotation_deg"], pl.rotation_deg)?;
    if let Some(up) = pl.up
        && (!up.iter().all(|c| c.is_finite()) || up.iter().all(|&c| c == 0.0))
    {
        return Err(file
            .error_at(
                &["placement", "up"],
                "`up` must be a finite, non-zero direction",
            )
            .with_hint("e.g. up = [0, 0, 1] for the object's +z"));
    }
    match &pl.anchor {
        Some(Anchor::PointMm(p)) if !p.iter().all(|c| c.is_finite()) => Err(file.error_at(
            &["placement", "anchor", "point_mm"],
            "anchor coordinates must be finite numbers",
        )),
        Some(Anchor::Face { bary, .. }) => {
            let sum: f64 = bary.iter().sum();
            if bary.iter().any(|&b| !(-1e-9..=1.0 + 1e-9).contains(&b)) || (sum - 1.0).abs() > 1e-6
            {
                Err(file
                    .error_at(
                        &["placement", "anchor", "face", "bary"],
                        format!(
                            "barycentric coordinates must be in [0, 1] and sum to 1 (sum is {sum})"
                        ),
                    )
                    .with_hint("e.g. bary = [0.3333, 0.3333, 0.3334] for the face centre"))
            } else {
                Ok(())
            }
        }
        _ => Ok(()),
    }
}

fn validate_pose(file: &JobFile) -> Result<(), Diagnostic> {
    let pose = &file.job.pose;
    let sources: Vec<&str> = [
        ("fixed", pose.fixed.is_some()),
        ("inline", pose.inline.is_some()),
        ("json", pose.json.is_some()),
        ("motive", pose.motive.is_some()),
    ]
    .iter()
    .filter(|(_, set)| *set)
    .map(|(name, _)| *name)
    .collect();
    if sources.len() > 1 {
        return Err(file
            .error_at(
                &["pose", sources[1]],
                format!(
                    "the pose is given twice: by `{}` and by `{}`",
                    sources[0], sources[1]
                ),
            )
            .with_hint("keep one of pose.fixed, pose.inline, pose.json, pose.motive"));
    }
    if sources.is_empty() && (pose.t_r_j.is_some() || pose.t_0_m.is_some()) {
        let key = if pose.t_r_j.is_some() {
            "t_r_j"
        } else {
            "t_0_m"
        };
        return Err(file
            .error_at(&["pose", key], format!("pose.{key} is set but no measured pose: without pose.inline, pose.json or pose.motive the object stands at the default pose and pose.{key} would be ignored"))
            .with_hint("add the measured pose (pose.inline / pose.json / pose.motive), or remove this key"));
    }
    if pose.fixed.is_some() && (pose.t_r_j.is_some() || pose.t_0_m.is_some()) {
        let key = if pose.t_r_j.is_some() {
            "t_r_j"
        } else {
            "t_0_m"
        };
        return Err(file
            .error_at(&["pose", key], "pose.fixed is the object pose in the base frame; it takes no motion-capture transforms")
            .with_hint("remove this key, or measure the pose with pose.inline / pose.json / pose.motive"));
    }
    for (key, value) in [
        ("fixed", &pose.fixed),
        ("inline", &pose.inline),
        ("t_r_j", &pose.t_r_j),
        ("t_0_m", &pose.t_0_m),
    ] {
        if let Some(v) = value {
            pose_value(file, key, v)?;
        }
    }
    if let Some(j) = &pose.json {
        existing_file(file, &["pose", "json", "file"], &j.file)?;
    }
    if let Some(m) = &pose.motive {
        existing_file(file, &["pose", "motive", "file"], &m.file)?;
        positive(
            file,
            &["pose", "motive", "max_marker_error_mm"],
            m.max_marker_error_mm,
        )?;
        if let Some([a, b]) = m.window_s
            && !(a.is_finite() && b.is_finite() && a < b)
        {
            return Err(file
                .error_at(
                    &["pose", "motive", "window_s"],
                    format!("the window [{a}, {b}] s is empty"),
                )
                .with_hint("give [from, to] with from < to, in seconds of the take"));
        }
    }
    Ok(())
}

/// Finite numbers; the quaternion's norm is checked where it is used,
/// because a slightly-off quaternion is normalised with a warning there.
fn pose_value(file: &JobFile, key: &str, v: &PoseValue) -> Result<(), Diagnostic> {
    for (name, values) in [
        ("position_mm", &v.position_mm[..]),
        ("quaternion", &v.quaternion[..]),
    ] {
        if let Some(i) = values.iter().position(|c| !c.is_finite()) {
            let index = i.to_string();
            return Err(file.error_at(
                &["pose", key, name, &index],
                format!(
                    "`pose.{key}.{name}[{i}]` is {}; pose components must be finite numbers",
                    values[i]
                ),
            ));
        }
    }
    let n = v.quaternion.iter().map(|c| c * c).sum::<f64>().sqrt();
    if (n - 1.0).abs() > 1e-3 {
        return Err(file
            .error_at(
                &["pose", key, "quaternion"],
                format!("the quaternion has length {n:.6}, far from a unit quaternion"),
            )
            .with_hint("give a unit quaternion in the order named by `order` (default wxyz)"));
    }
    Ok(())
}

fn existing_file(file: &JobFile, key: &[&str], relative: &str) -> Result<(), Diagnostic> {
    let resolved = file.resolve(relative);
    if resolved.is_file() {
        return Ok(());
    }
    let is_dir = resolved.is_dir();
    let exists = resolved.exists();
    let shown = std::path::absolute(&resolved).unwrap_or(resolved);
    if exists && !is_dir {
        // A device (/dev/zero), FIFO or socket: reading it never ends or
        // gives no file's bytes, and "not found" would send the user looking.
        return Err(file
            .error_at(
                key,
                format!(
                    "`{relative}` is not a regular file (a device, FIFO or socket; resolved to {})",
                    shown.display()
                ),
            )
            .with_hint("name a file saved on disk"));
    }
    if is_dir {
        return Err(file
            .error_at(
                key,
                format!(
                    "`{relative}` is a folder, not a file (resolved to {})",
                    shown.display()
                ),
            )
            .with_hint("name a file inside it"));
    }
    Err(file
        .error_at(
            key,
            format!(
                "file not found: `{relative}` (resolved to {})",
                shown.display()
            ),
        )
        .with_hint("paths in a job file are relative to the job file's folder"))
}

fn finite(file: &JobFile, key: &[&str], v: f64) -> Result<(), Diagnostic> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(file.error_at(key, format!("`{}` must be a finite number", key.join("."))))
    }
}

fn positive(file: &JobFile, key: &[&str], v: f64) -> Result<(), Diagnostic> {
    if v > 0.0 && v.is_finite() {
        return Ok(());
    }
    let what = if v < 0.0 { "negative" } else { "not positive" };
    Err(file.error_at(
        key,
        format!(
            "`{}` is {what} ({v}); it must be greater than 0",
            key.join(".")
        ),
    ))
}

fn non_negative(file: &JobFile, key: &[&str], v: f64) -> Result<(), Diagnostic> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(file.error_at(
            key,
            format!(
                "`{}` must be a finite number, 0 or more; got {v}",
                key.join(".")
            ),
        ))
    }
}

/// `lo ≤ v ≤ hi` for a dimensionless setting.
fn ratio(file: &JobFile, key: &[&str], v: f64, lo: f64, hi: f64) -> Result<(), Diagnostic> {
    if v >= lo && v <= hi {
        return Ok(());
    }
    Err(file.error_at(
        key,
        format!("`{}` is {v}; it must be from {lo} to {hi}", key.join(".")),
    ))
}

/// `lo ≤ v ≤ hi`, the range robodraw accepts for a physical setting.
fn bounded(file: &JobFile, key: &[&str], v: f64, lo: f64, hi: f64) -> Result<(), Diagnostic> {
    let Err(d) = ratio(file, key, v, lo, hi) else {
        return Ok(());
    };
    // Why there is a limit, where it is not obvious (a negative or NaN
    // value needs no explanation).
    if v > hi {
        Err(d.with_hint("values this large make the plan impractically long or large"))
    } else if v > 0.0 && v < lo {
        Err(d.with_hint("values this small make the plan impractically long or large"))
    } else {
        Err(d)
    }
}

fn in_range(file: &JobFile, key: &[&str], v: f64, lo: f64, hi: f64) -> Result<(), Diagnostic> {
    if v > lo && v < hi {
        Ok(())
    } else {
        Err(file.error_at(
            key,
            format!("`{}` must be between {lo} and {hi}, got {v}", key.join(".")),
        ))
    }
}

/// Mesh format from a file name's extension.
pub fn mesh_format_from_name(name: &str) -> Option<super::MeshFormat> {
    let ext = std::path::Path::new(name)
        .extension()?
        .to_str()?
        .to_ascii_lowercase();
    match ext.as_str() {
        "obj" => Some(super::MeshFormat::Obj),
        "stl" => Some(super::MeshFormat::Stl),
        "ply" => Some(super::MeshFormat::Ply),
        _ => None,
    }
}

/// Pattern format from a file name's extension: `true` for SVG, `false` for JSON.
pub fn pattern_format_from_name(name: &str) -> Option<bool> {
    let ext = std::path::Path::new(name)
        .extension()?
        .to_str()?
        .to_ascii_lowercase();
    match ext.as_str() {
        "svg" => Some(true),
        "json" => Some(false),
        _ => None,
    }
}

/// `[execute]`: the stage crate owns the ranges; this puts its answer at the
/// key's line, so a bad gain fails before planning, not after minutes of it.
fn validate_execute(file: &JobFile) -> Result<(), Diagnostic> {
    match robodraw_execute::validate_settings(&file.job.execute) {
        Err(e @ robodraw_execute::ExecuteError::BadConfig { key, .. }) => {
            let path: Vec<&str> = std::iter::once("execute").chain(key.split('.')).collect();
            Err(file.error_at(&path, e.to_string()))
        }
        _ => Ok(()),
    }
}
