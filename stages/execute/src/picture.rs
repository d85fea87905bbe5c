//! Exports a person looks at: the ink over the planned pattern (SVG, PNG),
//! the ink as OBJ polylines, and the joint log as CSV.
//!
//! The picture looks at the drawing along the mean pen axis, with the
//! object's +z up (+y when the pen is vertical), as a person standing in
//! front of the object sees it. The plan is drawn wide and pale under the
//! ink, so ink off the plan is seen at once.

use std::fmt::Write;

use nalgebra::Vector3;

use crate::Execution;

const WIDTH_PX: f64 = 800.0;

/// Picture axes (right, down) and the 2D frame of the plan.
struct View {
    right: Vector3<f64>,
    down: Vector3<f64>,
    lo: [f64; 2],
    scale: f64,
    height: f64,
}

/// The picture's (right, down) axes in the object frame: looking along
/// the pen, the object's +z up (its +y when the pen is vertical), as a
/// person in front of the drawing sees it, not mirrored.
pub(crate) fn picture_axes(e: &Execution) -> (Vector3<f64>, Vector3<f64>) {
    let f = Vector3::from(e.pen_axis)
        .try_normalize(1e-9)
        .unwrap_or_else(|| -Vector3::z());
    let up = if f.cross(&Vector3::z()).norm() > 0.3 {
        Vector3::z()
    } else {
        Vector3::y()
    };
    let right = f.cross(&up).normalize();
    (right, -right.cross(&f))
}

fn view(e: &Execution) -> View {
    let pts: Vec<Vector3<f64>> = e
        .planned
        .iter()
        .chain(&e.ink)
        .flatten()
        .map(|p| Vector3::from(*p))
        .collect();
    let (right, down) = picture_axes(e);
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in &pts {
        let xy = [p.dot(&right), p.dot(&down)];
        for k in 0..2 {
            lo[k] = lo[k].min(xy[k]);
            hi[k] = hi[k].max(xy[k]);
        }
    }
    if pts.is_empty() {
        (lo, hi) = ([0.0; 2], [1e-3; 2]);
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-6);
    let scale = 0.9 * WIDTH_PX / span;
    let height = ((hi[1] - lo[1]) * scale + 0.1 * WIDTH_PX).ceil().max(16.0);
    View {
        right,
        down,
        lo,
        scale,
        height,
    }
}

impl View {
    fn px(&self, p: &[f64; 3]) -> [f64; 2] {
        let p = Vector3::from(*p);
        let m = 0.05 * WIDTH_PX;
        [
            m + (p.dot(&self.right) - self.lo[0]) * self.scale,
            m + (p.dot(&self.down) - self.lo[1]) * self.scale,
        ]
    }
}

/// Plan (pale, 1 mm wide) and ink (black) as SVG.
pub fn ink_svg(e: &Execution) -> String {
    let v = view(e);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}">"#,
        w = WIDTH_PX,
        h = v.height
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let plan_w = (1e-3 * v.scale).max(1.0);
    for (lines, style) in [
        (
            &e.planned,
            format!(r#"stroke="rgb(160,190,235)" stroke-width="{plan_w:.2}""#),
        ),
        (&e.ink, r#"stroke="black" stroke-width="1.2""#.to_string()),
    ] {
        for line in lines.iter() {
            let mut d = String::new();
            for (i, p) in line.iter().enumerate() {
                let [x, y] = v.px(p);
                let _ = write!(d, "{}{x:.2} {y:.2}", if i == 0 { "M" } else { "L" });
            }
            let _ = writeln!(
                s,
                r#"<path d="{d}" fill="none" stroke-linecap="round" stroke-linejoin="round" {style}/>"#
            );
        }
    }
    let _ = writeln!(s, "</svg>");
    s
}

/// The same picture as PNG.
pub fn ink_png(e: &Execution) -> Result<Vec<u8>, String> {
    use tiny_skia::{LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform};
    let v = view(e);
    let mut pm = Pixmap::new(WIDTH_PX as u32, v.height as u32).ok_or("cannot make the image")?;
    pm.fill(tiny_skia::Color::WHITE);
    let plan_w = (1e-3 * v.scale).max(1.0) as f32;
    for (lines, rgb, width) in [
        (&e.planned, (160, 190, 235), plan_w),
        (&e.ink, (0, 0, 0), 1.2),
    ] {
        let mut paint = Paint {
            anti_alias: true,
            ..Paint::default()
        };
        paint.set_color_rgba8(rgb.0, rgb.1, rgb.2, 255);
        let stroke = Stroke {
            width,
            line_cap: LineCap::Round,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        for line in lines.iter() {
            let mut pb = PathBuilder::new();
            for (i, p) in line.iter().enumerate() {
                let [x, y] = v.px(p);
                if i == 0 {
                    pb.move_to(x as f32, y as f32);
                } else {
                    pb.line_to(x as f32, y as f32);
                }
            }
            if line.len() == 1 {
                let [x, y] = v.px(&line[0]);
                pb.line_to(x as f32 + 0.01, y as f32);
            }
            if let Some(path) = pb.finish() {
                pm.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
            }
        }
    }
    pm.encode_png().map_err(|e| e.to_string())
}

/// The ink trace as OBJ polylines (`l` elements), object frame, mm.
pub fn ink_obj(e: &Execution) -> String {
    let mut s = String::from("# robodraw execute: the ink trace in the object frame, mm\n");
    let mut next = 1;
    for (i, line) in e.ink.iter().enumerate() {
        let _ = writeln!(s, "o ink_{i}");
        for p in line {
            let _ = writeln!(s, "v {:.4} {:.4} {:.4}", p[0] * 1e3, p[1] * 1e3, p[2] * 1e3);
        }
        if line.len() >= 2 {
            let idx: Vec<String> = (next..next + line.len()).map(|k| k.to_string()).collect();
            let _ = writeln!(s, "l {}", idx.join(" "));
        }
        next += line.len();
    }
    s
}

/// `joints.csv`: t, q1…q7, τ measured 1…7, τ commanded 1…7, force true /
/// estimated / desired, mode, then the errors of the log row: observer
/// residual, tracking error x/y/z, orientation error, and the absolute pen
/// error of the encoder-only and the optically corrected estimate.
pub fn joints_csv(e: &Execution) -> String {
    let mut s = String::from("t_s");
    for i in 1..=7 {
        let _ = write!(s, ",q{i}_rad");
    }
    for i in 1..=7 {
        let _ = write!(s, ",tau{i}_measured_nm");
    }
    for i in 1..=7 {
        let _ = write!(s, ",tau{i}_commanded_nm");
    }
    s.push_str(
        ",force_true_n,force_estimated_n,force_desired_n,mode,residual_nm,\
         tracking_x_mm,tracking_y_mm,tracking_z_mm,orientation_error_deg,\
         abs_error_encoder_mm,abs_error_optical_mm\n",
    );
    for r in &e.log {
        let _ = write!(s, "{:.6}", r.t);
        for v in r.q {
            let _ = write!(s, ",{v:.7}");
        }
        for v in r.tau_measured.iter().chain(&r.tau_commanded) {
            let _ = write!(s, ",{v:.4}");
        }
        let _ = write!(
            s,
            ",{:.4},{:.4},{:.4},{:.4},{:.4}",
            r.force_true, r.force_estimated, r.force_desired, r.mode, r.residual_nm
        );
        for v in r.tracking_mm {
            let _ = write!(s, ",{v:.4}");
        }
        let _ = writeln!(
            s,
            ",{:.4},{:.4},{:.4}",
            r.orientation_error_deg, r.abs_error_encoder_mm, r.abs_error_optical_mm
        );
    }
    s
}
