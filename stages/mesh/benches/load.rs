//! `cargo bench -p robodraw-mesh`: loading + cleaning (the whole `mesh`
//! stage: parse, weld, drop, orient, report).
//!
//! - `bunny_obj`: the Stanford bunny OBJ (2.4 MB, 35,947 vertices, 69,451
//!   faces) from `ROBODRAW_EXTRA_MESHES`; skipped with a message when unset.
//!   Target: ≤ 150 ms.
//! - `rabbit_obj`: `examples/rabbit.obj` (13k vertices, 27k faces).
//! - `bunny_stl_binary`: the cleaned bunny written as binary STL (a triangle
//!   soup of 208k vertices to weld), when the folder is set.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use robodraw_mesh::{LoadOptions, Mesh, MeshFormat, load};

/// Binary STL of `mesh` (metres), written here so the bench needs no other crate.
fn binary_stl(mesh: &Mesh) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(mesh.faces.len() as u32).to_le_bytes());
    for f in &mesh.faces {
        b.extend_from_slice(&[0u8; 12]);
        for &v in f {
            for c in mesh.positions[v as usize] {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

fn bench(c: &mut Criterion) {
    let metres = LoadOptions {
        metres_per_unit: 1.0,
    };
    let mm = LoadOptions {
        metres_per_unit: 0.001,
    };

    let rabbit = include_bytes!("../../../examples/rabbit.obj");
    c.bench_function("rabbit_obj", |b| {
        b.iter(|| load(black_box(rabbit), MeshFormat::Obj, &mm).unwrap())
    });

    let Some(dir) = std::env::var_os("ROBODRAW_EXTRA_MESHES") else {
        eprintln!("skipped: bunny_obj, bunny_stl_binary: ROBODRAW_EXTRA_MESHES is unset");
        return;
    };
    let path = std::path::Path::new(&dir).join("stanford-bunny.obj");
    let bunny = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    c.bench_function("bunny_obj", |b| {
        b.iter(|| load(black_box(&bunny), MeshFormat::Obj, &metres).unwrap())
    });

    let stl = binary_stl(&load(&bunny, MeshFormat::Obj, &metres).unwrap().mesh);
    c.bench_function("bunny_stl_binary", |b| {
        b.iter(|| load(black_box(&stl), MeshFormat::Stl, &metres).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
