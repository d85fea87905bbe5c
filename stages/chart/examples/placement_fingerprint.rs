//! Prints a fingerprint (hash of the Debug form: every f64 to its last bit)
//! of `map` on the bunny's bench cases and the shared meshes' default
//! placements, so that a speed-up of the search can be checked to find the
//! same placement: `ROBODRAW_EXTRA_MESHES=../shared/meshes cargo run -p
//! robodraw-chart --release --example placement_fingerprint` before and
//! after. A tool for that comparison, not a test: it asserts nothing.

use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::PathBuf;

use robodraw_chart::anchor::closest_point_on_mesh;
use robodraw_chart::{
    Anchor, Atlas, ChartUv, FlattenConfig, Footprint, Placement, SegmentConfig, flatten, map,
    segment,
};
use robodraw_mesh::{LoadOptions, Mesh, MeshFormat, load};
use robodraw_pattern::{Stroke, Strokes};

fn mesh(name: &str) -> Option<Mesh> {
    let dir = PathBuf::from(std::env::var("ROBODRAW_EXTRA_MESHES").ok()?);
    let bytes = std::fs::read(dir.join(name)).ok()?;
    let opts = LoadOptions {
        metres_per_unit: 1.0,
    };
    Some(load(&bytes, MeshFormat::Obj, &opts).ok()?.mesh)
}

/// The map bench's pattern: 100 loops of 100 points.
fn spiral() -> Strokes {
    let strokes = (0..100)
        .map(|s| Stroke {
            points: (0..100)
                .map(|i| {
                    let t = i as f64 / 99.0 * std::f64::consts::TAU;
                    let r = 0.05 + 0.004 * s as f64;
                    [0.5 + r * t.cos(), 0.5 + r * t.sin()]
                })
                .collect(),
            closed: false,
            corners: vec![],
            source: format!("strokes[{s}]"),
        })
        .collect();
    Strokes {
        strokes,
        info: Default::default(),
    }
}

fn print(label: &str, r: &Result<robodraw_chart::SurfaceStrokes, robodraw_chart::MapError>) {
    let text = format!("{r:?}");
    let mut h = DefaultHasher::new();
    text.hash(&mut h);
    match r {
        Ok(s) => eprintln!(
            "{label}: {:016x} chart {} scale {:.17e} centre {:?} width {:.6} mm",
            h.finish(),
            s.chart,
            s.placement.scale,
            s.placement.uv_centre,
            s.fit.width * 1e3
        ),
        Err(e) => eprintln!("{label}: {:016x} error {e}", h.finish()),
    }
}

fn main() {
    let Some(bunny) = mesh("stanford-bunny.obj") else {
        eprintln!("set ROBODRAW_EXTRA_MESHES to the folder with stanford-bunny.obj");
        std::process::exit(2);
    };
    let strokes = spiral();
    let whole = flatten(
        &bunny,
        &segment(&bunny, &SegmentConfig::default()).unwrap(),
        &FlattenConfig::default(),
    )
    .unwrap();
    let largest = whole
        .charts
        .iter()
        .max_by(|a, b| a.metrics.area.total_cmp(&b.metrics.area))
        .unwrap();
    let one = Atlas {
        charts: vec![ChartUv {
            id: 0,
            ..largest.clone()
        }],
    };
    let free = Placement::default();
    print(
        "bunny largest chart, 10k",
        &map(&bunny, &one, &strokes, &free),
    );
    print("bunny atlas, 10k", &map(&bunny, &whole, &strokes, &free));
    let sized = Placement {
        size: Some(0.03),
        ..Default::default()
    };
    print(
        "bunny atlas, 10k, 30 mm",
        &map(&bunny, &whole, &strokes, &sized),
    );
    let (lo, hi) = bunny.bounds().unwrap();
    let probe = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2]];
    let anchor = closest_point_on_mesh(&bunny, probe).point;
    let at = Placement {
        anchor: Some(Anchor::Point(anchor)),
        ..Default::default()
    };
    let cfg = SegmentConfig {
        footprint: Some(Footprint {
            anchor: Anchor::Point(anchor),
            radius: 0.03 * 0.75,
        }),
        ..Default::default()
    };
    let anchored = flatten(
        &bunny,
        &segment(&bunny, &cfg).unwrap(),
        &FlattenConfig::default(),
    )
    .unwrap();
    print(
        "bunny anchored, largest",
        &map(&bunny, &anchored, &strokes, &at),
    );
    let big = Placement {
        size: Some(0.2),
        ..at.clone()
    };
    print(
        "bunny anchored, 200 mm (refused)",
        &map(&bunny, &anchored, &strokes, &big),
    );
    let at30 = Placement {
        size: Some(0.03),
        ..at
    };
    print(
        "bunny anchored, 30 mm",
        &map(&bunny, &anchored, &strokes, &at30),
    );
    for name in ["spot.obj", "fandisk.obj"] {
        let Some(m) = mesh(name) else { continue };
        let atlas = flatten(
            &m,
            &segment(&m, &SegmentConfig::default()).unwrap(),
            &FlattenConfig::default(),
        )
        .unwrap();
        print(
            &format!("{name} atlas, 10k"),
            &map(&m, &atlas, &strokes, &free),
        );
    }
}
