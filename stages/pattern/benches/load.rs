//! `cargo bench -p robodraw-pattern`: loading + smoothing throughput.
//!
//! - `json_10k_points`: a 10,000-point mouse-like spiral (1 mm spacing →
//!   about as many output points) through the full `load` pipeline;
//! - `svg_text_example`: `examples/text.svg` (arcs, transforms);
//! - `svg_10k_segments`: an SVG path of 10,000 short line segments.

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_pattern::{PatternFormat, PatternOptions, load};
use std::hint::black_box;

/// A spiral sampled every ~0.4 mm with a deterministic ±0.05 mm wobble,
/// split into 10 strokes of 1,000 points, in mm.
fn spiral_json() -> String {
    let mut strokes = Vec::new();
    for s in 0..10 {
        let pts: Vec<String> = (0..1000)
            .map(|i| {
                let k = (s * 1000 + i) as f64;
                let a = k * 0.01;
                let r = 5.0 + 0.6 * a;
                let wobble = 0.05 * ((k * 12.9898).sin() * 43758.5453).fract();
                format!(
                    "[{:.4}, {:.4}]",
                    (r + wobble) * a.cos(),
                    (r + wobble) * a.sin()
                )
            })
            .collect();
        strokes.push(format!("[{}]", pts.join(", ")));
    }
    format!(
        "{{\"units\": \"mm\", \"strokes\": [{}]}}",
        strokes.join(",\n")
    )
}

fn zigzag_svg() -> String {
    let mut d = String::from("M 0 0");
    for i in 1..=10_000 {
        let x = i as f64 * 0.02;
        let y = if i % 2 == 0 { 0.0 } else { 0.3 };
        d.push_str(&format!(" L {x:.3} {}", y + (x * 0.05).sin() * 20.0));
    }
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="220mm" height="60mm" viewBox="0 -30 220 60"><path d="{d}" stroke="black" fill="none"/></svg>"#
    )
}

fn bench(c: &mut Criterion) {
    let opts = PatternOptions::default();
    let json = spiral_json();
    c.bench_function("json_10k_points", |b| {
        b.iter(|| load(black_box(json.as_bytes()), PatternFormat::Json, &opts).unwrap())
    });
    let text = include_bytes!("../../../examples/text.svg");
    c.bench_function("svg_text_example", |b| {
        b.iter(|| load(black_box(text), PatternFormat::Svg, &opts).unwrap())
    });
    let zigzag = zigzag_svg();
    c.bench_function("svg_10k_segments", |b| {
        b.iter(|| load(black_box(zigzag.as_bytes()), PatternFormat::Svg, &opts).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
