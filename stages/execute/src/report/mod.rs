//! `report.html`: one self-contained page a person sends to whoever asked
//! for the drawing — the thesis's chapter-5 figures for one run, or for
//! several runs (the same drawing in several control modes) side by side.
//!
//! Design:
//! - Figures come from the artifact alone (the 100 Hz log, the ink and the
//!   plan) and are drawn by plotters as inline SVG; the page has no script,
//!   no external style sheet, font or image, so it opens offline and
//!   prints as it shows.
//! - One row per figure, one column per run, so the modes compare at a
//!   glance; the metrics table has a column per run too.
//! - Each figure is a `<figure id="fig-…">` with a caption naming the
//!   thesis figure it mirrors: ink over the pattern; force vs desired (Figs
//!   5.6, 5.20); tracking errors (5.7–5.9); joint angles and torques
//!   (5.10–5.12); the absolute pen error with and without optical tracking
//!   (5.11, 5.23).

mod plots;

use std::fmt::Write;

use nalgebra::Vector3;

use crate::picture::picture_axes;
use crate::{Execution, LogRow, Measured};
pub use plots::PlotError;
use plots::{Labels, Series, ink_plot, time_plot};

/// One run of the report: a name (the job), its artifact and, when the
/// cache has them, the machine's figures.
pub struct ReportRun<'a> {
    /// Shown above the run's column (the job's file stem).
    pub name: &'a str,
    /// The execute artifact.
    pub execution: &'a Execution,
    /// Wall time and real-time factor of the simulation.
    pub measured: Option<Measured>,
}

/// The figures, in page order: id, caption, how to draw it from a run.
type Figure = (
    &'static str,
    &'static str,
    fn(&Execution) -> Result<String, PlotError>,
);

const FIGURES: [Figure; 7] = [
    (
        "fig-ink",
        "The pattern (plan, pale) and the ink trace over it, seen along the pen",
        ink,
    ),
    (
        "fig-force",
        "Contact force: true, observer's estimate and desired (Figs 5.6, 5.20)",
        force,
    ),
    (
        "fig-tracking",
        "Position tracking error, planned − controlled, base frame (Figs 5.7, 5.8)",
        tracking,
    ),
    (
        "fig-orientation",
        "Orientation tracking error (Fig 5.9)",
        orientation,
    ),
    ("fig-joints", "Joint angles (Fig 5.10)", joints),
    ("fig-torques", "Measured joint torques (Fig 5.12)", torques),
    (
        "fig-absolute",
        "Absolute pen-tip error: encoders alone and with optical tracking (Figs 5.11, 5.23)",
        absolute,
    ),
];

/// The ids of the page's figures, in order.
pub fn figure_ids() -> impl Iterator<Item = &'static str> {
    FIGURES.iter().map(|f| f.0)
}

/// The report of `runs` (at least one) as one HTML page.
pub fn report_html(runs: &[ReportRun<'_>]) -> Result<String, PlotError> {
    let names: Vec<&str> = runs.iter().map(|r| r.name).collect();
    let title = format!("robodraw report: {}", names.join(", "));
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    h.push_str(&metrics_table(runs));
    h.push_str(&faults(runs));
    for (id, caption, draw) in FIGURES {
        let _ = write!(
            h,
            "<figure id=\"{id}\">\n<figcaption>{}</figcaption>\n<div class=\"row\" style=\"grid-template-columns: repeat({}, 1fr)\">\n",
            esc(caption),
            runs.len()
        );
        for r in runs {
            let _ = write!(
                h,
                "<div class=\"cell\"><h3>{} <small>({})</small></h3>\n{}\n</div>\n",
                esc(r.name),
                r.execution.mode.as_str(),
                draw(r.execution)?
            );
        }
        h.push_str("</div>\n</figure>\n");
    }
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em;color:#222}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}\
th:first-child,td:first-child{text-align:left}figure{margin:1.5em 0}figcaption{font-weight:bold;margin-bottom:.4em}\
.row{display:grid;gap:1em}.cell svg{width:100%;height:auto}h3{margin:.2em 0;font-size:1em}";

/// `&`, `<`, `>` and `"` escaped.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn metrics_table(runs: &[ReportRun<'_>]) -> String {
    type Row = (&'static str, fn(&ReportRun<'_>) -> String);
    let rows: [Row; 16] = [
        ("mode", |r| r.execution.mode.as_str().into()),
        ("simulated duration, s", |r| {
            format!("{:.1}", r.execution.metrics.duration_s)
        }),
        ("ink deviation p95 / max, mm", |r| {
            let d = &r.execution.metrics.ink.deviation_mm;
            format!("{:.2} / {:.2}", d.p95, d.max)
        }),
        ("ink coverage", |r| {
            format!("{:.2}", r.execution.metrics.ink.coverage)
        }),
        ("target force, N", |r| {
            format!("{:.1}", r.execution.metrics.force.target_n)
        }),
        ("force RMS error, N", |r| {
            format!("{:.2}", r.execution.metrics.force.rms_error_n)
        }),
        ("force max |error|, N", |r| {
            format!("{:.2}", r.execution.metrics.force.max_error_n)
        }),
        ("max force, N", |r| {
            format!("{:.2}", r.execution.metrics.force.max_n)
        }),
        ("switching peak, N", |r| {
            format!("{:.2}", r.execution.metrics.force.switch_peak_n)
        }),
        ("force estimate RMS error, N", |r| {
            format!("{:.2}", r.execution.metrics.force.estimate_rms_error_n)
        }),
        ("tracking RMS / max, mm", |r| {
            let t = &r.execution.metrics.tracking;
            format!("{:.2} / {:.2}", t.position_rms_mm, t.position_max_mm)
        }),
        ("orientation RMS, deg", |r| {
            format!("{:.3}", r.execution.metrics.tracking.orientation_rms_deg)
        }),
        ("absolute error encoders / optical, mm", |r| {
            let a = &r.execution.metrics.absolute_error_mm;
            format!("{:.2} / {:.2}", a.encoder, a.optical)
        }),
        ("faults", |r| r.execution.faults.len().to_string()),
        ("simulation wall time, s", |r| {
            r.measured
                .map_or("—".into(), |m| format!("{:.2}", m.sim_wall_s))
        }),
        ("real-time factor", |r| {
            r.measured
                .map_or("—".into(), |m| format!("{:.0}×", m.realtime_factor))
        }),
    ];
    let mut h = String::from("<table id=\"metrics\">\n<tr><th>metric</th>");
    for r in runs {
        let _ = write!(h, "<th>{}</th>", esc(r.name));
    }
    h.push_str("</tr>\n");
    for (label, cell) in rows {
        let _ = write!(h, "<tr><td>{}</td>", esc(label));
        for r in runs {
            let _ = write!(h, "<td>{}</td>", esc(&cell(r)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h
}

fn faults(runs: &[ReportRun<'_>]) -> String {
    let mut h = String::new();
    for r in runs.iter().filter(|r| !r.execution.faults.is_empty()) {
        let _ = write!(h, "<p><b>{}</b> faults:</p>\n<ul>\n", esc(r.name));
        for f in &r.execution.faults {
            let _ = writeln!(h, "<li>{}</li>", esc(&f.message));
        }
        h.push_str("</ul>\n");
    }
    h
}

/// A series of `value` against the log's time.
fn over_time(
    e: &Execution,
    label: &str,
    reference: bool,
    value: impl Fn(&LogRow) -> f64,
) -> Series {
    Series {
        label: label.into(),
        points: e.log.iter().map(|r| (r.t, value(r))).collect(),
        reference,
    }
}

const T: &str = "t, s";

fn ink(e: &Execution) -> Result<String, PlotError> {
    let (right, down) = picture_axes(e);
    let project = |lines: &[Vec<[f64; 3]>]| -> Vec<Vec<(f64, f64)>> {
        lines
            .iter()
            .map(|l| {
                l.iter()
                    .map(|p| {
                        let p = Vector3::from(*p) * 1e3;
                        (p.dot(&right), p.dot(&down))
                    })
                    .collect()
            })
            .collect()
    };
    let labels = Labels {
        title: "ink over the plan",
        x: "mm (right)",
        y: "mm (down)",
    };
    ink_plot(&labels, &project(&e.planned), &project(&e.ink))
}

fn force(e: &Execution) -> Result<String, PlotError> {
    let s = [
        over_time(e, "desired", true, |r| r.force_desired),
        over_time(e, "true", false, |r| r.force_true),
        over_time(e, "estimated", false, |r| r.force_estimated),
    ];
    time_plot(
        &Labels {
            title: "contact force",
            x: T,
            y: "N",
        },
        &s,
    )
}

fn tracking(e: &Execution) -> Result<String, PlotError> {
    let s: Vec<Series> = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(k, axis)| over_time(e, axis, false, move |r| r.tracking_mm[k]))
        .collect();
    time_plot(
        &Labels {
            title: "position tracking error",
            x: T,
            y: "mm",
        },
        &s,
    )
}

fn orientation(e: &Execution) -> Result<String, PlotError> {
    let s = [over_time(e, "angle", false, |r| r.orientation_error_deg)];
    time_plot(
        &Labels {
            title: "orientation tracking error",
            x: T,
            y: "deg",
        },
        &s,
    )
}

fn per_joint(e: &Execution, value: fn(&LogRow, usize) -> f64) -> Vec<Series> {
    (0..7)
        .map(|j| over_time(e, &format!("A{}", j + 1), false, move |r| value(r, j)))
        .collect()
}

fn joints(e: &Execution) -> Result<String, PlotError> {
    let s = per_joint(e, |r, j| r.q[j].to_degrees());
    time_plot(
        &Labels {
            title: "joint angles",
            x: T,
            y: "deg",
        },
        &s,
    )
}

fn torques(e: &Execution) -> Result<String, PlotError> {
    let s = per_joint(e, |r, j| r.tau_measured[j]);
    time_plot(
        &Labels {
            title: "measured joint torques",
            x: T,
            y: "N m",
        },
        &s,
    )
}

fn absolute(e: &Execution) -> Result<String, PlotError> {
    let s = [
        over_time(e, "encoders", false, |r| r.abs_error_encoder_mm),
        over_time(e, "optical tracking", false, |r| r.abs_error_optical_mm),
    ];
    time_plot(
        &Labels {
            title: "absolute pen-tip error",
            x: T,
            y: "mm",
        },
        &s,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FaultRecord, Metrics};
    use robodraw_runtime::control::ControlMode;

    fn run(mode: ControlMode) -> Execution {
        let log = (0..500)
            .map(|k| {
                let t = k as f64 * 0.01;
                LogRow {
                    t,
                    q: [0.1 * t; 7],
                    tau_measured: [t.sin(); 7],
                    tau_commanded: [0.0; 7],
                    force_true: 4.0 + 0.1 * t.sin(),
                    force_estimated: 4.0,
                    force_desired: 4.0,
                    mode: 1.0,
                    tracking_mm: [0.1, -0.1, 0.0],
                    orientation_error_deg: 0.01,
                    abs_error_encoder_mm: 2.0,
                    abs_error_optical_mm: 0.1,
                    ..LogRow::default()
                }
            })
            .collect();
        let circle = |r: f64| -> Vec<[f64; 3]> {
            (0..=64)
                .map(|i| {
                    let a = i as f64 / 64.0 * std::f64::consts::TAU;
                    [r * a.cos(), 0.0, r * a.sin()]
                })
                .collect()
        };
        Execution {
            mode,
            metrics: Metrics::default(),
            faults: vec![FaultRecord {
                t_s: 1.0,
                kind: "optical_lost".into(),
                message: "at t = 1.000 s: lost <optical>".into(),
            }],
            ink: vec![circle(0.0101)],
            planned: vec![circle(0.01)],
            pen_axis: [0.0, 1.0, 0.0],
            log,
        }
    }

    #[test]
    fn the_report_has_every_figure_for_every_run_and_nothing_from_the_network() {
        let (a, b) = (run(ControlMode::HybridOptical), run(ControlMode::Motion));
        let runs = [
            ReportRun {
                name: "rabbit",
                execution: &a,
                measured: None,
            },
            ReportRun {
                name: "rabbit_motion",
                execution: &b,
                measured: Some(Measured::default()),
            },
        ];
        let html = report_html(&runs).unwrap();
        assert!(html.starts_with("<!DOCTYPE html>"));
        for id in figure_ids() {
            let at = html
                .find(&format!("<figure id=\"{id}\">"))
                .unwrap_or_else(|| panic!("{id}"));
            let fig = &html[at..at + html[at..].find("</figure>").unwrap()];
            assert_eq!(fig.matches("<svg").count(), 2, "{id}: one plot per run");
            assert!(fig.contains("repeat(2, 1fr)"), "{id}: side by side");
        }
        assert!(html.contains("<table id=\"metrics\">"));
        assert!(html.contains("<th>rabbit_motion</th>"));
        // the fault message is escaped, not markup
        assert!(html.contains("lost &lt;optical&gt;"));
        for bad in ["src=\"http", "href=\"http", "<script", "@import", "url("] {
            assert!(!html.contains(bad), "{bad}");
        }
    }
}
