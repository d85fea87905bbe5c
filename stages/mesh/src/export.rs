//! Export of a cleaned mesh as OBJ, in the units of the file it came from.
//!
//! Each coordinate is written as the shortest plain decimal (no exponent)
//! that the loader turns back into exactly the same metres value
//! (`parse(text) * metres_per_unit == p`), so `load(write_obj(m, u), u)`
//! gives `m` bit for bit whenever `m` came from a file in those units (every
//! position is then some decimal times `metres_per_unit`). For other meshes
//! such a decimal may not exist (multiplication does not reach every
//! double); the shortest round-trip form of `p / metres_per_unit` is then
//! written, which loads back within an ulp or so.

use std::fmt::Write;

use crate::mesh::Mesh;

/// The mesh as OBJ text: a comment line, `v x y z` in file units (metres
/// divided by `metres_per_unit`), then `f a b c` with 1-based indices.
pub fn write_obj(mesh: &Mesh, metres_per_unit: f64) -> String {
    let mut out = String::with_capacity(40 * mesh.positions.len() + 24 * mesh.faces.len() + 100);
    let _ = writeln!(
        out,
        "# robodraw mesh: {} vertices, {} faces, 1 unit = {metres_per_unit} m",
        mesh.positions.len(),
        mesh.faces.len()
    );
    let mut num = String::with_capacity(32);
    for p in &mesh.positions {
        out.push('v');
        for &c in p {
            out.push(' ');
            decimal(c, metres_per_unit, &mut num);
            out.push_str(&num);
        }
        out.push('\n');
    }
    for [a, b, c] in &mesh.faces {
        let _ = writeln!(out, "f {} {} {}", a + 1, b + 1, c + 1);
    }
    out
}

/// Writes into `buf` the shortest decimal `s` with `parse(s) * mpu == metres`.
fn decimal(metres: f64, mpu: f64, buf: &mut String) {
    buf.clear();
    if metres == 0.0 {
        buf.push('0');
        return;
    }
    let value = metres / mpu;
    if mpu == 1.0 {
        // Display is already the shortest round-trip form.
        let _ = write!(buf, "{value}");
        return;
    }
    // 17 significant digits always suffice for the value itself; below 0.1
    // the leading zeros of the fraction come on top.
    let mut leading = 0;
    let mut a = value.abs();
    while a < 0.1 && leading < 330 {
        a *= 10.0;
        leading += 1;
    }
    for digits in 0..=17 + leading {
        buf.clear();
        let _ = write!(buf, "{value:.digits$}");
        if buf.parse::<f64>().is_ok_and(|v| v * mpu == metres) {
            return;
        }
    }
    buf.clear();
    let _ = write!(buf, "{value}");
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(metres: f64, mpu: f64) -> String {
        let mut s = String::new();
        decimal(metres, mpu, &mut s);
        s
    }

    #[test]
    fn millimetres_come_out_short_and_exact() {
        let m = 12.345 * 0.001;
        assert_eq!(text(m, 0.001), "12.345");
        assert_eq!("12.345".parse::<f64>().unwrap() * 0.001, m);
        assert_eq!(text(-0.0, 0.001), "0");
        assert_eq!(text(0.02, 0.001).parse::<f64>().unwrap() * 0.001, 0.02);
        assert_eq!(text(1e-7, 1.0), "0.0000001");
    }

    #[test]
    fn obj_text_has_header_vertices_and_one_based_faces() {
        let m = Mesh {
            positions: vec![[0.0, 0.0, 0.0], [0.001, 0.0, 0.0], [0.0, 0.002, 0.0]],
            faces: vec![[0, 1, 2]],
        };
        assert_eq!(
            write_obj(&m, 0.001),
            "# robodraw mesh: 3 vertices, 1 faces, 1 unit = 0.001 m\nv 0 0 0\nv 1 0 0\nv 0 2 0\nf 1 2 3\n"
        );
    }
}
