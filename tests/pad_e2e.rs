//! `robodraw pad` end to end in a real headless Chromium, driven over
//! WebDriver (chromedriver): draw a stroke with a pen (pointer events with
//! pressure), click the object to set the anchor, move the size slider,
//! save; then the SVG, the job file, `robodraw run` (cached up to `map`
//! with the same keys) and screenshots of the 3D view (not blank, the pen
//! path drawn over the object, hidden when the view is turned to the
//! object's other side) are checked. Without `chromium` and
//! `chromedriver` on PATH the tests say they were skipped (`.ci/run`
//! installs both, so CI always runs them).
//!
//! The slider-to-preview latencies the page measures (`window.padTimings`,
//! from the `input` event until the new lines are rasterised and the next
//! animation frame has begun; see `drawn()` in pad.js) are printed, on the
//! rabbit and, with `ROBODRAW_EXTRA_MESHES`, on the Stanford bunny, all
//! together and split by whether the preview found `segment` cached
//! (`window.padSegmentCached`: the size stayed on its footprint rung, issue
//! 12): figures for the README, not assertions.

mod common;
mod pad_support;

use std::path::Path;
use std::process::Command;

use serde_json::{Value, json};

use common::Sandbox;
use pad_support::{Browser, Pad};

fn browser(test: &str) -> Option<Browser> {
    match Browser::available() {
        Some((chromium, driver)) => Some(Browser::start(&chromium, &driver)),
        None => {
            eprintln!("skipped: {test}: chromium and chromedriver are not on PATH");
            None
        }
    }
}

/// A pen stroke across the drawing canvas: down, five moves with rising
/// pressure, up. Offsets are from the canvas's centre.
fn pen_stroke(canvas: &Value) -> Value {
    let mut actions = vec![
        json!({ "type": "pointerMove", "origin": canvas, "x": -90, "y": 20, "duration": 0 }),
        json!({ "type": "pointerDown", "button": 0, "pressure": 0.2 }),
    ];
    for (i, (x, y)) in [(-50, -30), (-10, 10), (30, -25), (70, 15), (100, -5)]
        .into_iter()
        .enumerate()
    {
        actions.push(json!({
            "type": "pointerMove", "origin": canvas, "x": x, "y": y,
            "duration": 40, "pressure": 0.3 + 0.12 * i as f64
        }));
    }
    actions.push(json!({ "type": "pointerUp", "button": 0 }));
    json!([{ "type": "pointer", "id": "pen", "parameters": { "pointerType": "pen" }, "actions": actions }])
}

/// A mouse click at an offset from an element's centre.
fn click(element: &Value, x: i64, y: i64) -> Value {
    json!([{ "type": "pointer", "id": "mouse", "parameters": { "pointerType": "mouse" }, "actions": [
        { "type": "pointerMove", "origin": element, "x": x, "y": y, "duration": 0 },
        { "type": "pointerDown", "button": 0 },
        { "type": "pointerUp", "button": 0 }
    ]}])
}

/// A mouse drag on an element from one offset to another.
fn drag(element: &Value, from: i64, to: i64) -> Value {
    json!([{ "type": "pointer", "id": "mouse", "parameters": { "pointerType": "mouse" }, "actions": [
        { "type": "pointerMove", "origin": element, "x": from, "y": 0, "duration": 0 },
        { "type": "pointerDown", "button": 0 },
        { "type": "pointerMove", "origin": element, "x": to, "y": 0, "duration": 50 },
        { "type": "pointerUp", "button": 0 }
    ]}])
}

/// Waits for the preview of the newest change.
fn wait_preview(b: &Browser) {
    b.wait_for(
        "const d = document.body.dataset; return !!d.generation && d.preview === d.generation",
        120,
        "the preview",
    );
}

/// The latencies of slider moves, ms, and for each whether its preview
/// found `segment` cached (the size stayed on the footprint's rung).
struct Latencies {
    ms: Vec<f64>,
    segment_cached: Vec<bool>,
    /// How long each render of the scene took meanwhile (the page's
    /// share of the latency), ms.
    render_ms: Vec<f64>,
    /// Per move: the preview's round trip to the server, and the wait from
    /// the preview put into the page to its frame drawn (see `drawn()` in
    /// pad.js), ms.
    request_ms: Vec<f64>,
    /// Per move: putting the preview into the page, ms.
    show_ms: Vec<f64>,
    frame_wait_ms: Vec<f64>,
    /// Per move: from the change to its request (a request in flight
    /// before it), ms.
    queued_ms: Vec<f64>,
}

impl Latencies {
    /// All of them, then those with `segment` cached and those re-segmented.
    fn summary(&self) -> String {
        let pick = |cached: bool| -> Vec<f64> {
            self.ms
                .iter()
                .zip(&self.segment_cached)
                .filter(|&(_, &c)| c == cached)
                .map(|(&ms, _)| ms)
                .collect()
        };
        let part = |v: Vec<f64>| {
            if v.is_empty() {
                "n 0".into()
            } else {
                summary(&v)
            }
        };
        format!(
            "{}; segment cached (same footprint rung): {}; segment ran: {}; \
             of which queued behind a request in flight: {}, the server round trip: {}, \
             putting it into the page: {}, drawing its frame: {}; render calls: {}",
            summary(&self.ms),
            part(pick(true)),
            part(pick(false)),
            part(self.queued_ms.clone()),
            part(self.request_ms.clone()),
            part(self.show_ms.clone()),
            part(self.frame_wait_ms.clone()),
            part(self.render_ms.clone())
        )
    }
}

/// Moves the size slider `n` times (small drags ending at sizes spread over
/// `sizes_mm`, placed from the slider's own min, max and width, so the test
/// does not depend on the page's layout), waiting for each preview and
/// calling `after_each` then; the latencies the page measured for them.
fn slider_latencies(
    b: &Browser,
    n: usize,
    sizes_mm: (f64, f64),
    after_each: impl Fn(&Browser, f64),
) -> Latencies {
    let size = b.find("#size");
    let before = b.eval("return window.padTimings.length").as_u64().unwrap() as usize;
    let renders_before = b.eval("return window.padRenderMs.length").as_u64().unwrap() as usize;
    for i in 0..n {
        // Read before every drag: the panel's layout moves as the tables
        // the previews fill grow (a scroll bar narrows the slider).
        let geometry: Vec<f64> = serde_json::from_value(b.eval(
            "const e = document.getElementById('size'); \
             return [Number(e.min), Number(e.max), e.getBoundingClientRect().width]",
        ))
        .unwrap();
        let [min, max, width] = geometry[..] else {
            panic!("slider geometry {geometry:?}")
        };
        let target = sizes_mm.0 + (sizes_mm.1 - sizes_mm.0) * (i % 10) as f64 / 9.0;
        let x = (((target - min) / (max - min) - 0.5) * width).round() as i64;
        b.actions(drag(&size, x - 6, x));
        wait_preview(b);
        after_each(b, target);
    }
    let all: Vec<f64> = serde_json::from_value(b.eval("return window.padTimings")).unwrap();
    let cached: Vec<bool> =
        serde_json::from_value(b.eval("return window.padSegmentCached")).unwrap();
    assert_eq!(all.len(), cached.len());
    let renders: Vec<f64> = serde_json::from_value(b.eval("return window.padRenderMs")).unwrap();
    let per_move = |name: &str| -> Vec<f64> {
        let v: Vec<f64> = serde_json::from_value(b.eval(&format!("return window.{name}"))).unwrap();
        v[before..].to_vec()
    };
    Latencies {
        ms: all[before..].to_vec(),
        segment_cached: cached[before..].to_vec(),
        render_ms: renders[renders_before..].to_vec(),
        request_ms: per_move("padRequestMs"),
        show_ms: per_move("padShowMs"),
        frame_wait_ms: per_move("padFrameWaitMs"),
        queued_ms: per_move("padQueuedMs"),
    }
}

fn summary(ms: &[f64]) -> String {
    let mut v = ms.to_vec();
    v.sort_by(f64::total_cmp);
    format!(
        "n {} median {:.0} ms, p90 {:.0} ms, max {:.0} ms",
        v.len(),
        v[v.len() / 2],
        v[(v.len() * 9 / 10).min(v.len() - 1)],
        v[v.len() - 1]
    )
}

/// A PNG's pixels as RGB.
fn rgb_pixels(png_bytes: &[u8]) -> Vec<[u8; 3]> {
    let decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    buf[..info.buffer_size()]
        .chunks(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect()
}

/// Pixels of the pen path's blue (#1d4ed8) in a PNG.
fn pen_path_pixels(png_bytes: &[u8]) -> usize {
    rgb_pixels(png_bytes)
        .iter()
        .filter(|p| p[0] < 90 && (50..=130).contains(&p[1]) && p[2] > 170)
        .count()
}

/// Turns the 3D view about its vertical axis by a drag of `dx` px (the
/// orbit control turns 2π per view height of drag, and the view is 560 px
/// high) and waits until its lines are drawn with the new view's depth.
fn turn_view(b: &Browser, dx: i64) {
    b.actions(drag(&b.find("#view"), -dx / 2, dx / 2));
    b.wait_for(
        "return document.body.dataset.view === 'drawn'",
        60,
        "the turned view's depth",
    );
}

/// Standard deviation of the luminance of a PNG's pixels, 0–255.
fn luminance_spread(png_bytes: &[u8]) -> f64 {
    let lum: Vec<f64> = rgb_pixels(png_bytes)
        .iter()
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    (lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64).sqrt()
}

fn run_json(cache: &Path, job: &Path, until: &str) -> Vec<Value> {
    let out = Command::new(pad_support::robodraw_bin())
        .arg("--cache")
        .arg(cache)
        .args(["run", "--until", until, "--json"])
        .arg(job)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|v| v["type"] == "stage")
        .collect()
}

#[test]
fn draw_place_resize_and_save_in_chromium() {
    let Some(b) = browser("draw_place_resize_and_save_in_chromium") else {
        return;
    };
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let pad = Pad::start(&job, &sb.cache());
    let t0 = std::time::Instant::now();
    b.goto(&pad.url());
    b.wait_for(
        "return document.body.dataset.mesh === 'ready'",
        60,
        "the mesh",
    );
    eprintln!(
        "pad_e2e: page loaded (load event) in {:.0} ms, mesh shown {:.0} ms after navigation",
        b.eval("return performance.getEntriesByType('navigation')[0].loadEventEnd")
            .as_f64()
            .unwrap(),
        t0.elapsed().as_secs_f64() * 1e3
    );
    wait_preview(&b);

    // Draw with a pen.
    b.actions(pen_stroke(&b.find("#draw")));
    wait_preview(&b);
    let strokes = b.eval("return document.getElementById('page').textContent");
    assert!(
        strokes.as_str().unwrap().ends_with("5 strokes"),
        "{strokes}"
    );

    // Click the object: the anchor moves to the surface point under the cursor.
    let before = b.eval("return document.getElementById('anchor').textContent");
    b.actions(click(&b.find("#view"), 0, 0));
    wait_preview(&b);
    let anchor = b.eval("return document.getElementById('anchor').textContent");
    assert_ne!(anchor, before, "a click on the object set the anchor");
    let anchor_mm: Vec<f64> = anchor
        .as_str()
        .unwrap()
        .trim_start_matches('[')
        .split(']')
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect();
    eprintln!("pad_e2e: rabbit, clicked anchor {anchor_mm:?} mm");

    // Move the size slider, over sizes that map at the clicked anchor
    // (from 90 mm on the pattern straddles a chart that `flatten` splits
    // there, and `map` refuses the size; from 65 mm the footprint's 90.5 mm
    // rung splits it, and `map` segments and flattens once more with the
    // disc at the exact size: slow, so not the drag measured here).
    let latencies = slider_latencies(&b, 8, (20.0, 60.0), |_, _| {});
    eprintln!("pad_e2e: rabbit, slider → preview: {}", latencies.summary());
    let size: f64 = b
        .eval("return document.getElementById('size').value")
        .as_str()
        .unwrap()
        .parse()
        .unwrap();
    b.wait_for(
        "const d = document.body.dataset; return !!d.generation && d.checked === d.generation",
        120,
        "check",
    );
    let verdict = b.eval("return document.getElementById('check').textContent");
    assert!(
        verdict.as_str().unwrap().starts_with("check: "),
        "{verdict}"
    );

    // Save.
    b.cmd(
        "POST",
        &format!("/element/{}/click", Browser::id(&b.find("#save"))),
        &json!({}),
    );
    b.wait_for("return document.body.dataset.saved === '1'", 60, "the save");

    // The SVG holds the pen stroke with its pressures.
    let svg = std::fs::read_to_string(sb.path().join("job-pad.svg")).unwrap();
    let pressures: Vec<f64> = svg
        .split("data-robodraw-pressure=\"")
        .last()
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .split(' ')
        .map(|p| p.parse().unwrap())
        .collect();
    assert!(pressures.len() >= 5, "{svg}");
    assert!(
        pressures.iter().any(|&p| p > 0.6) && pressures.iter().any(|&p| p < 0.4),
        "the pen's pressures are kept: {pressures:?}"
    );
    assert_eq!(
        svg.matches("<path ").count(),
        5,
        "four smiley strokes and the new one: {svg}"
    );

    // The job has the new placement and the drawn pattern.
    let text = std::fs::read_to_string(&job).unwrap();
    let saved: toml::Value = toml::from_str(&text).unwrap();
    assert_eq!(
        saved["pattern"]["file"].as_str(),
        Some("job-pad.svg"),
        "{text}"
    );
    let p = &saved["placement"];
    let num = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap();
    assert_eq!(num(&p["size_mm"]), size, "{text}");
    let point: Vec<f64> = p["anchor"]["point_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(num)
        .collect();
    assert_eq!(point, anchor_mm, "{text}");

    // `robodraw run` of the saved job: cached up to map, the keys the pad showed.
    let shown: Vec<String> = serde_json::from_value(b.eval(
        "return [...document.querySelectorAll('#stages tbody tr td:first-child')].map(t => t.textContent)",
    ))
    .unwrap();
    let stages = run_json(&sb.cache(), &job, "map");
    assert_eq!(stages.len(), 5);
    for s in &stages {
        assert_eq!(s["status"], "cached", "{s}");
        assert!(shown.contains(&s["stage"].as_str().unwrap().to_string()));
    }

    // The 3D view is not blank, and the pen path is drawn over the object
    // (the page's blue, #1d4ed8; the lines are a 2D canvas laid over the
    // WebGL one, hidden where the object's depth is nearer).
    let shot = b.screenshot(&b.find("#view"));
    let spread = luminance_spread(&shot);
    let pen_path = pen_path_pixels(&shot);
    eprintln!(
        "pad_e2e: 3D view luminance standard deviation {spread:.1}, {pen_path} pen-path pixels"
    );
    assert!(
        spread > 8.0,
        "the 3D view looks blank (luminance sd {spread:.1})"
    );
    assert!(
        pen_path > 200,
        "the pen path is not drawn on the 3D view ({pen_path} blue pixels)"
    );

    // Turned half round, the pen path (on the side the anchor was clicked
    // on, facing the camera) is behind the object: hidden by its depth,
    // all but the part over the top of the back that the raised camera
    // still sees (about a sixth: the anchor is high on the body; drawn
    // without the depth, about as many pixels as from the front). Turned
    // back, it shows again.
    turn_view(&b, 280);
    let behind = pen_path_pixels(&b.screenshot(&b.find("#view")));
    turn_view(&b, -280);
    let again = pen_path_pixels(&b.screenshot(&b.find("#view")));
    eprintln!("pad_e2e: pen-path pixels turned half round {behind}, turned back {again}");
    assert!(
        behind * 3 < pen_path,
        "lines behind the object are drawn: {behind} blue pixels from behind, {pen_path} in front"
    );
    assert!(
        again > 200,
        "the pen path is gone after turning the view back ({again} blue pixels)"
    );
}

#[test]
fn slider_to_preview_on_the_stanford_bunny() {
    let test = "slider_to_preview_on_the_stanford_bunny";
    let Some(dir) = std::env::var_os("ROBODRAW_EXTRA_MESHES") else {
        eprintln!("skipped: {test}: ROBODRAW_EXTRA_MESHES is unset");
        return;
    };
    let Some(b) = browser(test) else {
        return;
    };
    let sb = Sandbox::new();
    let text = format!(
        "[object]\nmesh = \"{}\"\nunits = \"m\"\n[pattern]\nfile = \"{}\"\n[placement]\nanchor = {{ point_mm = [-25.3, 126.2, 11.5] }}\nsize_mm = 30\n[pose.fixed]\nposition_mm = [650, -150, 24]\nquaternion = [0.7071067811865476, 0.7071067811865476, 0, 0]\n",
        Path::new(&dir).join("stanford-bunny.obj").display(),
        common::repo().join("examples/smiley.svg").display()
    );
    let job = sb.write("job.toml", &text);
    // segment and flatten cached, as the figure asks.
    run_json(&sb.cache(), &job, "flatten");
    let pad = Pad::start(&job, &sb.cache());
    let t0 = std::time::Instant::now();
    b.goto(&pad.url());
    b.wait_for(
        "return document.body.dataset.mesh === 'ready'",
        120,
        "the mesh",
    );
    eprintln!(
        "pad_e2e: bunny page loaded (load event) in {:.0} ms, mesh shown {:.0} ms after navigation; WebGL renderer {}",
        b.eval("return performance.getEntriesByType('navigation')[0].loadEventEnd")
            .as_f64()
            .unwrap(),
        t0.elapsed().as_secs_f64() * 1e3,
        b.eval("return window.padGlRenderer")
    );
    wait_preview(&b);
    // Sizes that fit at this anchor (the job's 30 mm and around it; at
    // 133 mm the pattern would leave the chart, and the page shows map's
    // refusal instead of a preview, which is not what this test times).
    let latencies = slider_latencies(&b, 10, (20.0, 45.0), |b, target| {
        let error = b.eval("return document.getElementById('error').textContent");
        assert_eq!(
            error, "",
            "the bunny previews without error at ~{target:.0} mm"
        );
    });
    eprintln!("pad_e2e: bunny, slider → preview: {}", latencies.summary());
}
