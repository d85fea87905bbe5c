//! Exports: the trajectory as CSV at a chosen rate, and a picture of the
//! path on the mesh (SVG and PNG).
//!
//! Design of the picture: an orthographic view along a chosen direction
//! (by default along the mean pen axis, so the pattern is seen face-on).
//! The mesh is drawn as its front-facing triangles, flat-shaded by how
//! squarely they face the viewer and painted back to front; the path is
//! drawn on top: drawing segments in blue, transitions (and approach,
//! retreat) in dashed orange. The path is an overlay: parts behind the
//! object are not hidden.

use std::fmt::Write as _;

use nalgebra::{Isometry3, Point3};
use robodraw_mesh::Mesh;

use crate::PathError;
use crate::geom::{cross, dot, normalize, qrotate, scale, sub};
use crate::timeline::Timeline;
use crate::timing::{TimedPath, TimedSegment};
use crate::transform::Trajectory;

/// Most rows of a trajectory CSV (about 3 GB of text).
pub const MAX_CSV_ROWS: u64 = 20_000_000;

/// CSV of the trajectory sampled at `rate_hz` from `t = 0` to the end (the
/// last instant is always included). Columns, all SI: `t` (s), `x,y,z` (m),
/// `qw,qx,qy,qz` (unit quaternion), `vx,vy,vz` (m/s), `mode` (0…1),
/// `force_n` (N).
pub fn csv(traj: &Trajectory, rate_hz: f64) -> Result<String, PathError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(PathError::BadConfig {
            key: "export.rate_hz",
            value: rate_hz,
            requirement: "a finite number > 0",
        });
    }
    let duration = traj.duration();
    let steps = (duration * rate_hz).floor() as u64;
    if steps > MAX_CSV_ROWS {
        return Err(PathError::BadConfig {
            key: "export --rate",
            value: rate_hz,
            requirement: "few enough Hz that the CSV has at most 20 million rows (lower --rate)",
        });
    }
    let mut out = String::from("t,x,y,z,qw,qx,qy,qz,vx,vy,vz,mode,force_n\n");
    let mut sampler = traj.sampler();
    let mut row = |t: f64| {
        let s = sampler.sample(t);
        let [x, y, z] = s.position;
        let [qw, qx, qy, qz] = s.orientation;
        let [vx, vy, vz] = s.velocity;
        let _ = writeln!(
            out,
            "{t:.6},{x:.9},{y:.9},{z:.9},{qw:.10},{qx:.10},{qy:.10},{qz:.10},{vx:.9},{vy:.9},{vz:.9},{:.6},{:.6}",
            s.mode, s.force
        );
    };
    for k in 0..=steps {
        row(k as f64 / rate_hz);
    }
    if (steps as f64 / rate_hz) < duration {
        row(duration);
    }
    Ok(out)
}

/// A path that can be drawn over its mesh.
pub trait PathPicture {
    /// The time pieces.
    fn timeline(&self) -> &Timeline;
    /// The segments.
    fn segments(&self) -> &[TimedSegment];
    /// The transform from the mesh's frame (object frame `j`) to the path's.
    fn mesh_to_path(&self) -> Isometry3<f64>;
}

impl PathPicture for TimedPath {
    fn timeline(&self) -> &Timeline {
        &self.timeline
    }
    fn segments(&self) -> &[TimedSegment] {
        &self.segments
    }
    fn mesh_to_path(&self) -> Isometry3<f64> {
        Isometry3::identity()
    }
}

impl PathPicture for Trajectory {
    fn timeline(&self) -> &Timeline {
        &self.timeline
    }
    fn segments(&self) -> &[TimedSegment] {
        &self.segments
    }
    fn mesh_to_path(&self) -> Isometry3<f64> {
        self.t_0_j.isometry()
    }
}

/// How to look at the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Direction the viewer looks along (need not be unit).
    pub direction: [f64; 3],
    /// Roughly "up" on the picture; replaced when parallel to `direction`.
    pub up: [f64; 3],
    /// Picture width in pixels; the height follows the content.
    pub width_px: u32,
}

impl View {
    /// Looking along the mean pen axis of the drawing segments, 800 px wide.
    pub fn facing(path: &impl PathPicture) -> View {
        let tl = path.timeline();
        let mut axis = [0.0; 3];
        for seg in path.segments().iter().filter(|s| s.kind.is_draw()) {
            let s = tl.sample(0.5 * (seg.t_start + seg.t_end));
            let z = qrotate(s.orientation, [0.0, 0.0, 1.0]);
            axis = [axis[0] + z[0], axis[1] + z[1], axis[2] + z[2]];
        }
        let direction = if crate::geom::norm(axis) > 1e-9 {
            axis
        } else {
            [0.0, 0.0, -1.0]
        };
        View {
            direction,
            up: [0.0, 1.0, 0.0],
            width_px: 800,
        }
    }
}

/// Projected picture content, in pixels.
struct Scene {
    width: f64,
    height: f64,
    /// Triangles back to front, with a grey level 0..255.
    triangles: Vec<([[f64; 2]; 3], u8)>,
    /// Polylines with "is drawing".
    lines: Vec<(Vec<[f64; 2]>, bool)>,
}

const DRAW_COLOUR: (u8, u8, u8) = (0x1f, 0x4e, 0x9c);
const TRAVEL_COLOUR: (u8, u8, u8) = (0xe0, 0x7b, 0x00);
/// Samples per segment for the polylines, at most.
const SAMPLES_PER_SEGMENT: usize = 400;

fn scene(path: &impl PathPicture, mesh: &Mesh, view: &View) -> Result<Scene, PathError> {
    if view.width_px < 16 {
        return Err(PathError::BadConfig {
            key: "export.width_px",
            value: view.width_px as f64,
            requirement: "at least 16",
        });
    }
    let f = normalize(view.direction);
    let mut up = view.up;
    if crate::geom::norm(cross(f, up)) < 1e-6 {
        up = if f[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
    }
    let right = normalize(cross(f, up));
    let up = cross(right, f);
    let to_path = path.mesh_to_path();
    let verts: Vec<[f64; 3]> = mesh
        .positions
        .iter()
        .map(|p| {
            let q = to_path * Point3::new(p[0], p[1], p[2]);
            [q.x, q.y, q.z]
        })
        .collect();
    let project = |p: [f64; 3]| [dot(p, right), -dot(p, up)];
    let lines = path_lines(path, &project);
    // Frame the picture on the path and the mesh together.
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in verts
        .iter()
        .map(|&v| project(v))
        .chain(lines.iter().flat_map(|(l, _)| l.iter().copied()))
    {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    // One scale for both axes, fitting the larger extent into 90 % of the width.
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let width = view.width_px as f64;
    let k = 0.9 * width / span;
    let margin = 0.05 * width;
    let height = ((hi[1] - lo[1]) * k + 2.0 * margin).ceil().max(16.0);
    let px = |p: [f64; 2]| [margin + (p[0] - lo[0]) * k, margin + (p[1] - lo[1]) * k];

    let mut tris: Vec<(f64, usize, [[f64; 2]; 3], u8)> = Vec::new();
    for (i, face) in mesh.faces.iter().enumerate() {
        let c = face.map(|v| verts[v as usize]);
        let n = normalize(cross(sub(c[1], c[0]), sub(c[2], c[0])));
        let facing = -dot(n, f);
        if facing <= 0.0 {
            continue;
        }
        let depth = dot(
            scale(
                [
                    c[0][0] + c[1][0] + c[2][0],
                    c[0][1] + c[1][1] + c[2][1],
                    c[0][2] + c[1][2] + c[2][2],
                ],
                1.0 / 3.0,
            ),
            f,
        );
        let shade = (110.0 + 130.0 * facing).round().clamp(0.0, 255.0) as u8;
        tris.push((depth, i, c.map(|p| px(project(p))), shade));
    }
    // Farthest first; the face index breaks ties so the output is deterministic.
    tris.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let lines = lines
        .into_iter()
        .map(|(l, d)| (l.into_iter().map(px).collect(), d))
        .collect();
    Ok(Scene {
        width,
        height,
        triangles: tris.into_iter().map(|(_, _, t, s)| (t, s)).collect(),
        lines,
    })
}

/// Each segment as a polyline in view coordinates.
fn path_lines(
    path: &impl PathPicture,
    project: &impl Fn([f64; 3]) -> [f64; 2],
) -> Vec<(Vec<[f64; 2]>, bool)> {
    let tl = path.timeline();
    path.segments()
        .iter()
        .map(|seg| {
            let n = (2 * seg.piece_count as usize).clamp(8, SAMPLES_PER_SEGMENT);
            let mut sampler = tl.sampler();
            let pts = (0..=n)
                .map(|i| {
                    let t = seg.t_start + (seg.t_end - seg.t_start) * i as f64 / n as f64;
                    project(sampler.sample(t).position)
                })
                .collect();
            (pts, seg.kind.is_draw())
        })
        .collect()
}

/// The path over the mesh as SVG (see the module documentation).
pub fn path_svg(path: &impl PathPicture, mesh: &Mesh, view: &View) -> Result<String, PathError> {
    let sc = scene(path, mesh, view)?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}">"#,
        w = sc.width,
        h = sc.height
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(s, r#"<g stroke="none">"#);
    for (t, shade) in &sc.triangles {
        let _ = writeln!(
            s,
            r#"<path d="M{:.1} {:.1}L{:.1} {:.1}L{:.1} {:.1}Z" fill="rgb({shade},{shade},{shade})"/>"#,
            t[0][0], t[0][1], t[1][0], t[1][1], t[2][0], t[2][1]
        );
    }
    let _ = writeln!(s, "</g>");
    for (line, draw) in &sc.lines {
        let (r, g, b) = if *draw { DRAW_COLOUR } else { TRAVEL_COLOUR };
        let style = if *draw {
            r#"stroke-width="1.6""#
        } else {
            r#"stroke-width="1" stroke-dasharray="4 3""#
        };
        let mut d = String::new();
        for (i, p) in line.iter().enumerate() {
            let _ = write!(
                d,
                "{}{:.1} {:.1}",
                if i == 0 { "M" } else { "L" },
                p[0],
                p[1]
            );
        }
        let _ = writeln!(
            s,
            r#"<path d="{d}" fill="none" stroke="rgb({r},{g},{b})" {style}/>"#
        );
    }
    let _ = writeln!(s, "</svg>");
    Ok(s)
}

/// The path over the mesh as PNG (same picture as [`path_svg`]).
pub fn path_png(path: &impl PathPicture, mesh: &Mesh, view: &View) -> Result<Vec<u8>, PathError> {
    use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, StrokeDash, Transform};
    let sc = scene(path, mesh, view)?;
    let mut pm =
        Pixmap::new(sc.width as u32, sc.height as u32).ok_or_else(|| PathError::Image {
            message: format!("cannot make a {}×{} image", sc.width, sc.height),
        })?;
    pm.fill(Color::WHITE);
    let mut paint = Paint {
        anti_alias: true,
        ..Paint::default()
    };
    for (t, shade) in &sc.triangles {
        let mut pb = PathBuilder::new();
        pb.move_to(t[0][0] as f32, t[0][1] as f32);
        pb.line_to(t[1][0] as f32, t[1][1] as f32);
        pb.line_to(t[2][0] as f32, t[2][1] as f32);
        pb.close();
        if let Some(p) = pb.finish() {
            paint.set_color_rgba8(*shade, *shade, *shade, 255);
            pm.fill_path(&p, &paint, FillRule::Winding, Transform::identity(), None);
        }
    }
    for (line, draw) in &sc.lines {
        let mut pb = PathBuilder::new();
        for (i, p) in line.iter().enumerate() {
            if i == 0 {
                pb.move_to(p[0] as f32, p[1] as f32);
            } else {
                pb.line_to(p[0] as f32, p[1] as f32);
            }
        }
        let Some(p) = pb.finish() else { continue };
        let (r, g, b) = if *draw { DRAW_COLOUR } else { TRAVEL_COLOUR };
        paint.set_color_rgba8(r, g, b, 255);
        let stroke = if *draw {
            Stroke {
                width: 1.6,
                ..Stroke::default()
            }
        } else {
            Stroke {
                width: 1.0,
                dash: StrokeDash::new(vec![4.0, 3.0], 0.0),
                ..Stroke::default()
            }
        };
        pm.stroke_path(&p, &paint, &stroke, Transform::identity(), None);
    }
    pm.encode_png().map_err(|e| PathError::Image {
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{self, Body};
    use crate::{SplineConfig, TimingConfig, spline, timing, transform};

    fn traj() -> (Trajectory, Mesh) {
        let body = Body::Cylinder(0.04);
        let mesh = body.mesh(0.15, 12);
        let curves = spline(
            &body.wrap(&fixtures::pattern(3, 20)),
            &mesh,
            &SplineConfig::default(),
        )
        .unwrap();
        let path = timing(&curves, &TimingConfig::default()).unwrap();
        (transform(&path, &crate::pose::default_t_0_m()), mesh)
    }

    #[test]
    fn csv_has_the_header_and_one_row_per_tick() {
        let (t, _) = traj();
        let text = csv(&t, 125.0).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("t,x,y,z,qw,qx,qy,qz,vx,vy,vz,mode,force_n")
        );
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
            .collect();
        let ticks = (t.duration() * 125.0).floor() as usize + 1;
        assert!(rows.len() == ticks || rows.len() == ticks + 1);
        assert_eq!(rows[0][0], 0.0);
        assert!((rows.last().unwrap()[0] - t.duration()).abs() < 1e-6);
        let s = t.sample(rows[10][0]);
        assert!(
            (rows[10][1] - s.position[0]).abs() < 1e-9 && (rows[10][12] - s.force).abs() < 1e-6
        );
        assert!(rows.iter().all(|r| r.len() == 13));
        assert!(csv(&t, 0.0).is_err());
    }

    #[test]
    fn pictures_show_mesh_and_both_kinds_of_segment() {
        let (t, mesh) = traj();
        let view = View::facing(&t);
        let svg = path_svg(&t, &mesh, &view).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("rgb(31,78,156)") && svg.contains("stroke-dasharray"));
        assert!(
            svg.matches("<path").count() > 50,
            "mesh triangles are drawn"
        );
        let png = path_png(&t, &mesh, &view).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // Deterministic bytes.
        assert_eq!(png, path_png(&t, &mesh, &view).unwrap());
        assert!(
            path_svg(
                &t,
                &mesh,
                &View {
                    width_px: 2,
                    ..view
                }
            )
            .is_err()
        );
    }
}
