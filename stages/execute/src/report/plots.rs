//! The report's figures, drawn by plotters into SVG strings: a time plot
//! of named series, and the ink over the planned pattern.
//!
//! Long logs are thinned to at most [`MAX_POINTS`] points a series by a
//! fixed stride (the log is 100 Hz; a 700-px-wide figure shows no more),
//! so a figure stays tens of kilobytes.

use plotters::coord::Shift;
use plotters::prelude::*;

/// Points kept per series.
pub const MAX_POINTS: usize = 1500;
const SIZE: (u32, u32) = (720, 300);

/// One line of a plot.
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed-light (a reference such as the desired force or the plan).
    pub reference: bool,
}

/// A figure's words.
pub struct Labels<'a> {
    /// Caption.
    pub title: &'a str,
    /// x axis.
    pub x: &'a str,
    /// y axis.
    pub y: &'a str,
}

/// A plotting failure (plotters' errors, as text).
#[derive(Debug, thiserror::Error)]
#[error("drawing the figure `{figure}`: {message}")]
pub struct PlotError {
    /// The figure's caption.
    pub figure: String,
    /// What plotters said.
    pub message: String,
}

fn color(i: usize) -> RGBColor {
    // Tableau 10: distinguishable, and readable on white
    const C: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = C[i % C.len()];
    RGBColor(r, g, b)
}

/// Every `k`-th point so that at most [`MAX_POINTS`] remain (the last kept).
pub fn thin(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let k = points.len().div_ceil(MAX_POINTS).max(1);
    let mut out: Vec<(f64, f64)> = points.iter().step_by(k).copied().collect();
    if let (Some(last), Some(kept)) = (points.last(), out.last())
        && kept != last
    {
        out.push(*last);
    }
    out
}

/// The range of the values, widened a little (and made non-empty).
fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad)..(hi + pad)
}

fn failed(title: &str) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError {
        figure: title.to_owned(),
        message,
    }
}

/// A time plot of `series` (each thinned), with a legend.
pub fn time_plot(labels: &Labels<'_>, series: &[Series]) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw_lines(&root, labels, series).map_err(failed(labels.title))?;
        root.present()
            .map_err(|e| e.to_string())
            .map_err(failed(labels.title))?;
    }
    Ok(svg)
}

/// The ink (black) over the plan (pale, wide), in millimetres on the
/// picture plane, same scale on both axes.
pub fn ink_plot(
    labels: &Labels<'_>,
    planned: &[Vec<(f64, f64)>],
    ink: &[Vec<(f64, f64)>],
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let pts = || planned.iter().chain(ink).flatten();
        let (xr, yr) = (range(pts().map(|p| p.0)), range(pts().map(|p| p.1)));
        let span = (xr.end - xr.start).max(yr.end - yr.start);
        let side = 460u32;
        let root = SVGBackend::with_string(&mut svg, (side + 60, side + 40)).into_drawing_area();
        let r = || -> Result<(), String> {
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            let mid = |r: &std::ops::Range<f64>| 0.5 * (r.start + r.end);
            let (cx, cy) = (mid(&xr), mid(&yr));
            let mut chart = ChartBuilder::on(&root)
                .caption(labels.title, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(40)
                // y grows downwards on the picture plane: flip it
                .build_cartesian_2d(
                    (cx - span / 2.0)..(cx + span / 2.0),
                    (cy + span / 2.0)..(cy - span / 2.0),
                )
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc(labels.x)
                .y_desc(labels.y)
                .light_line_style(WHITE)
                .draw()
                .map_err(|e| e.to_string())?;
            let plan_style = RGBColor(250, 170, 170).stroke_width(4);
            for (i, l) in planned.iter().enumerate() {
                let s = chart
                    .draw_series(LineSeries::new(l.iter().copied(), plan_style))
                    .map_err(|e| e.to_string())?;
                if i == 0 {
                    s.label("plan").legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], plan_style)
                    });
                }
            }
            for (i, l) in ink.iter().enumerate() {
                let s = chart
                    .draw_series(LineSeries::new(l.iter().copied(), BLACK.stroke_width(1)))
                    .map_err(|e| e.to_string())?;
                if i == 0 {
                    s.label("ink")
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
            root.present().map_err(|e| e.to_string())
        };
        r().map_err(failed(labels.title))?;
    }
    Ok(svg)
}

fn draw_lines(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    labels: &Labels<'_>,
    series: &[Series],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let thinned: Vec<Vec<(f64, f64)>> = series.iter().map(|s| thin(&s.points)).collect();
    let all = || thinned.iter().flatten();
    let (xr, yr) = (range(all().map(|p| p.0)), range(all().map(|p| p.1)));
    let mut chart = ChartBuilder::on(root)
        .caption(labels.title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(xr, yr)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(labels.x)
        .y_desc(labels.y)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, (s, pts)) in series.iter().zip(&thinned).enumerate() {
        let style = if s.reference {
            RGBColor(120, 120, 120).stroke_width(2)
        } else {
            color(i).stroke_width(1)
        };
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), style))
            .map_err(|e| e.to_string())?
            .label(s.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_ends_and_at_most_the_budget() {
        let pts: Vec<(f64, f64)> = (0..10_001).map(|i| (i as f64, 0.0)).collect();
        let t = thin(&pts);
        assert!(t.len() <= MAX_POINTS + 1);
        assert_eq!(t[0], pts[0]);
        assert_eq!(t.last(), pts.last());
        assert_eq!(thin(&pts[..10]), pts[..10].to_vec());
    }

    #[test]
    fn a_time_plot_is_an_svg_with_its_caption_and_legend() {
        let s = Series {
            label: "force".into(),
            points: (0..100)
                .map(|i| (i as f64 * 0.01, (i as f64).sin()))
                .collect(),
            reference: false,
        };
        let svg = time_plot(
            &Labels {
                title: "Force",
                x: "t, s",
                y: "N",
            },
            &[s],
        )
        .unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
        // plotters writes each text on a line of its own inside <text>
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .map(|t| t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()].trim())
            .collect();
        assert!(
            texts.contains(&"Force") && texts.contains(&"force"),
            "{texts:?}"
        );
        assert!(svg.contains("<polyline"));
    }
}
