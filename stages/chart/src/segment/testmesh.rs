//! Meshes for the crate's tests, made here, and the real meshes named by
//! `ROBODRAW_EXTRA_MESHES` (loaded and cleaned by `robodraw_mesh::load`).

use std::collections::BTreeMap;

use robodraw_mesh::Mesh;

/// A `nx × ny` grid of squares over `[0, w] × [0, h]` at z = 0, facing +z.
pub(crate) fn grid(nx: usize, ny: usize, w: f64, h: f64) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=ny {
        for i in 0..=nx {
            m.positions
                .push([w * i as f64 / nx as f64, h * j as f64 / ny as f64, 0.0]);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    for j in 0..ny {
        for i in 0..nx {
            m.faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            m.faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    m
}

/// A sheet over x ∈ [−1, 1], y ∈ [0, 1] (`2·nx_half × ny` squares), folded
/// along x = 0 so that the two halves meet at dihedral angle `fold`.
pub(crate) fn folded_sheet(nx_half: usize, ny: usize, fold: f64) -> Mesh {
    let mut m = grid(2 * nx_half, ny, 2.0, 1.0);
    for p in &mut m.positions {
        let x = p[0] - 1.0;
        *p = if x > 0.0 {
            [x * fold.cos(), p[1], x * fold.sin()]
        } else {
            [x, p[1], 0.0]
        };
    }
    m
}

/// The unit cube, each side an `n × n` grid, outward facing.
pub(crate) fn cube(n: usize) -> Mesh {
    let mut m = Mesh::default();
    let mut index: BTreeMap<[usize; 3], u32> = BTreeMap::new();
    let mut vertex = |m: &mut Mesh, c: [usize; 3]| {
        *index.entry(c).or_insert_with(|| {
            m.positions.push(c.map(|x| x as f64 / n as f64));
            (m.positions.len() - 1) as u32
        })
    };
    // (normal axis, side, u axis, v axis) with u × v pointing outward.
    let sides = [
        (0, n, 1, 2),
        (0, 0, 2, 1),
        (1, n, 2, 0),
        (1, 0, 0, 2),
        (2, n, 0, 1),
        (2, 0, 1, 0),
    ];
    for (axis, level, ua, va) in sides {
        for j in 0..n {
            for i in 0..n {
                let at = |di: usize, dj: usize| {
                    let mut c = [0; 3];
                    c[axis] = level;
                    c[ua] = i + di;
                    c[va] = j + dj;
                    c
                };
                let q = [at(0, 0), at(1, 0), at(1, 1), at(0, 1)].map(|c| vertex(&mut m, c));
                m.faces.push([q[0], q[1], q[2]]);
                m.faces.push([q[0], q[2], q[3]]);
            }
        }
    }
    m
}

/// A unit sphere with `nu` longitudes and `nv` latitude bands, outward facing.
pub(crate) fn sphere(nu: usize, nv: usize) -> Mesh {
    use std::f64::consts::PI;
    let mut m = Mesh {
        positions: vec![[0.0, 0.0, 1.0]],
        faces: Vec::new(),
    };
    for j in 1..nv {
        let th = PI * j as f64 / nv as f64;
        for i in 0..nu {
            let ph = 2.0 * PI * i as f64 / nu as f64;
            m.positions
                .push([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
        }
    }
    m.positions.push([0.0, 0.0, -1.0]);
    let south = (m.positions.len() - 1) as u32;
    let ring = |j: usize, i: usize| (1 + (j - 1) * nu + i % nu) as u32;
    for i in 0..nu {
        m.faces.push([0, ring(1, i), ring(1, i + 1)]);
        m.faces.push([south, ring(nv - 1, i + 1), ring(nv - 1, i)]);
    }
    for j in 1..nv - 1 {
        for i in 0..nu {
            m.faces
                .push([ring(j, i), ring(j + 1, i), ring(j + 1, i + 1)]);
            m.faces
                .push([ring(j, i), ring(j + 1, i + 1), ring(j, i + 1)]);
        }
    }
    m
}

/// The meshes in `ROBODRAW_EXTRA_MESHES` (name, mesh), sorted by name, or
/// `None` (after printing the skip notice) when the variable is unset.
pub(crate) fn extra_meshes(test: &str) -> Option<Vec<(String, Mesh)>> {
    let Ok(dir) = std::env::var("ROBODRAW_EXTRA_MESHES") else {
        eprintln!("skipped: {test}: ROBODRAW_EXTRA_MESHES is unset");
        return None;
    };
    let mut out = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .expect("ROBODRAW_EXTRA_MESHES is a folder")
        .flatten()
        .collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.ends_with(".obj") {
            let bytes = std::fs::read(e.path()).expect("readable mesh");
            let opts = robodraw_mesh::LoadOptions {
                metres_per_unit: 1.0,
            };
            let loaded = robodraw_mesh::load(&bytes, robodraw_mesh::MeshFormat::Obj, &opts)
                .unwrap_or_else(|err| panic!("{name}: {err}"));
            out.push((name, loaded.mesh));
        }
    }
    Some(out)
}
