//! Prints a fingerprint (hash of the Debug form: every f64 to its last bit)
//! of `map` on the bunny's bench cases and the shared meshes' default
//! placements, so that a speed-up of the search can be checked to find the
//! same placement: `ROBODRAW_EXTRA_MESHES=../shared/meshes cargo run -p
//! robodraw-chart --release --example placement_fingerprint` before and
//! after. A tool for that comparison, not a test: it asserts nothing.

#[path = "../benches/fixtures/mod.rs"]
mod fixtures;

use std::hash::{DefaultHasher, Hash, Hasher};

use robodraw_chart::{Anchor, Placement, map};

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
    let Some(bunny) = fixtures::mesh("stanford-bunny.obj") else {
        eprintln!("set ROBODRAW_EXTRA_MESHES to the folder with stanford-bunny.obj");
        std::process::exit(2);
    };
    let strokes = fixtures::spiral();
    let (whole, one) = fixtures::whole_and_largest(&bunny);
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
    let anchor = fixtures::back_anchor(&bunny);
    let at = Placement {
        anchor: Some(Anchor::Point(anchor)),
        ..Default::default()
    };
    let anchored = fixtures::anchored_atlas(&bunny, anchor, 0.03);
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
        let Some(m) = fixtures::mesh(name) else {
            continue;
        };
        let (atlas, _) = fixtures::whole_and_largest(&m);
        print(
            &format!("{name} atlas, 10k"),
            &map(&m, &atlas, &strokes, &free),
        );
    }
}
