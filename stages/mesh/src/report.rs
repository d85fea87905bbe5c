//! The repair report: what was read, what each cleaning step changed, and the
//! topology of the result. It is part of the stage artifact and its
//! [`RepairReport::summary_lines`] are what the engine prints on stderr, so a
//! user sees every repair instead of a silently different mesh.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Mesh file formats the loader reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum MeshFormat {
    /// Wavefront OBJ (text).
    Obj,
    /// STL, ASCII or binary (told apart by content, not by extension).
    Stl,
    /// Stanford PLY, ASCII or binary little/big endian.
    Ply,
}

impl MeshFormat {
    /// The format for a file extension (`"obj"`, `".STL"`, …), case-insensitive;
    /// `None` for anything else.
    pub fn from_extension(ext: &str) -> Option<MeshFormat> {
        let ext = ext.strip_prefix('.').unwrap_or(ext);
        [
            ("obj", MeshFormat::Obj),
            ("stl", MeshFormat::Stl),
            ("ply", MeshFormat::Ply),
        ]
        .into_iter()
        .find(|(name, _)| ext.eq_ignore_ascii_case(name))
        .map(|(_, f)| f)
    }

    /// Upper-case name for messages.
    pub fn name(self) -> &'static str {
        match self {
            MeshFormat::Obj => "OBJ",
            MeshFormat::Stl => "STL",
            MeshFormat::Ply => "PLY",
        }
    }
}

/// How the file stored its numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Encoding {
    /// Text (OBJ, ASCII STL, ASCII PLY).
    Text,
    /// Binary, little-endian (binary STL, `binary_little_endian` PLY).
    BinaryLittleEndian,
    /// Binary, big-endian (`binary_big_endian` PLY).
    BinaryBigEndian,
}

/// What the loader read, before any cleaning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct InputSummary {
    /// The file format; `None` for an in-memory mesh given to [`crate::clean`].
    pub format: Option<MeshFormat>,
    /// Text or binary; `None` for an in-memory mesh.
    pub encoding: Option<Encoding>,
    /// Metres per file unit, applied to every coordinate (the job's `object.units`).
    pub metres_per_unit: f64,
    /// Vertices in the file (for STL: three per triangle, before welding).
    pub vertices: u32,
    /// Faces (polygons) in the file.
    pub polygons: u32,
    /// Polygons with more than three corners, split into triangles.
    pub polygons_split: u32,
    /// Of those, polygons that were not convex and were split by ear clipping
    /// instead of a fan.
    pub nonconvex_polygons: u32,
    /// Triangles after splitting polygons: the input of cleaning.
    pub triangles: u32,
    /// Geometry statements that carry no surface and were skipped: OBJ
    /// lines (`l`), points (`p`) and free-form curves and surfaces.
    pub ignored_elements: u32,
}

/// What cleaning did and what came out. All vertex indices refer to the
/// cleaned [`crate::Mesh`]; counts are exact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RepairReport {
    /// What was read.
    pub input: InputSummary,
    /// Vertices merged into an earlier vertex at exactly the same position
    /// (STL stores a triangle soup; OBJ and PLY are welded the same way).
    pub welded_vertices: u32,
    /// Vertices no kept face uses, dropped (the Stanford bunny has 1,113).
    pub unreferenced_vertices: u32,
    /// Faces dropped because two corners are the same vertex (after welding).
    pub repeated_vertex_faces: u32,
    /// Faces dropped because their area is zero: twice the area at most
    /// [`crate::cleaning::ZERO_AREA_TOLERANCE`] times the squared bounding-box diagonal.
    pub zero_area_faces: u32,
    /// Faces dropped because an earlier face uses the same three vertices
    /// (in any order).
    pub duplicate_faces: u32,
    /// Orientation repairs.
    pub orientation: OrientationReport,
    /// Topology and size of the cleaned mesh.
    pub output: OutputSummary,
}

/// Orientation repairs. A *part* is a set of faces connected through
/// manifold edges (edges with exactly two faces); orientation can only be
/// propagated within a part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct OrientationReport {
    /// Faces whose winding was reversed to agree with their neighbours (each
    /// part keeps the winding of the majority of its faces).
    pub faces_flipped: u32,
    /// Closed parts whose enclosed signed volume was negative and that were
    /// reversed as a whole so their normals point outward.
    pub parts_turned_outward: u32,
    /// Parts that cannot be oriented consistently (Möbius-like); they keep the
    /// winding the propagation gave them.
    pub non_orientable_parts: u32,
    /// Parts in total.
    pub parts: u32,
}

/// The cleaned mesh's topology and size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct OutputSummary {
    /// Vertices.
    pub vertices: u32,
    /// Triangles.
    pub faces: u32,
    /// Undirected edges.
    pub edges: u32,
    /// Connected components (faces connected through shared vertices).
    pub components: u32,
    /// Components without boundary or non-manifold edges.
    pub closed_components: u32,
    /// Euler characteristic V − E + F (2 for one closed genus-0 surface).
    pub euler_characteristic: i64,
    /// Number of edges of each boundary loop (holes and open borders),
    /// ordered by their lowest-numbered edge. Counted without regard to edge
    /// direction, so also right on non-orientable parts; two holes touching
    /// at a vertex count as two loops.
    pub boundary_loops: Vec<u32>,
    /// Edges shared by more than two faces.
    pub non_manifold_edges: u32,
    /// The first few non-manifold edges as vertex pairs `[a, b]`, `a < b`.
    pub non_manifold_edge_examples: Vec<[u32; 2]>,
    /// Vertices whose faces form more than one fan (two surfaces touching at a
    /// point, or a cone through a non-manifold edge's end).
    pub non_manifold_vertices: u32,
    /// The first few non-manifold vertices.
    pub non_manifold_vertex_examples: Vec<u32>,
    /// Bounding-box minimum corner, metres.
    pub bounds_min: [f64; 3],
    /// Bounding-box maximum corner, metres.
    pub bounds_max: [f64; 3],
    /// Surface area, m².
    pub area: f64,
}

impl RepairReport {
    /// Human-readable lines for stderr: what was read, every repair with its
    /// count, and the topology of the result; lines for non-manifold edges
    /// and vertices start with `warning:`.
    pub fn summary_lines(&self) -> Vec<String> {
        let mut lines = vec![self.input_line()];
        lines.push(format!(
            "cleaning: welded {} duplicate vertices, dropped {} unreferenced vertices, \
             {} faces with a repeated vertex, {} zero-area faces, {} duplicate faces",
            group(self.welded_vertices),
            group(self.unreferenced_vertices),
            group(self.repeated_vertex_faces),
            group(self.zero_area_faces),
            group(self.duplicate_faces)
        ));
        let o = &self.orientation;
        lines.push(format!(
            "orientation: {} faces flipped to agree with their neighbours, {} closed parts turned \
             outward, {} non-orientable (of {})",
            group(o.faces_flipped),
            group(o.parts_turned_outward),
            group(o.non_orientable_parts),
            counted(o.parts, "part")
        ));
        let out = &self.output;
        lines.push(format!(
            "result: {} vertices, {} faces, {} ({} closed), {}, Euler characteristic {}",
            group(out.vertices),
            group(out.faces),
            counted(out.components, "component"),
            group(out.closed_components),
            boundary_text(&out.boundary_loops),
            out.euler_characteristic
        ));
        let size = |k: usize| (out.bounds_max[k] - out.bounds_min[k]) * 1000.0;
        lines.push(format!(
            "size: {:.1} × {:.1} × {:.1} mm, area {:.1} cm²",
            size(0),
            size(1),
            size(2),
            out.area * 1e4
        ));
        if out.non_manifold_edges > 0 {
            let ex: Vec<String> = out
                .non_manifold_edge_examples
                .iter()
                .map(|[a, b]| format!("({a}, {b})"))
                .collect();
            lines.push(format!(
                "warning: {} non-manifold edges (more than two faces), e.g. between vertices {}; \
                 they are treated as boundaries",
                group(out.non_manifold_edges),
                ex.join(", ")
            ));
        }
        if out.non_manifold_vertices > 0 {
            let ex: Vec<String> = out
                .non_manifold_vertex_examples
                .iter()
                .map(u32::to_string)
                .collect();
            lines.push(format!(
                "warning: {} non-manifold vertices (surfaces touching at a point), e.g. {}",
                group(out.non_manifold_vertices),
                ex.join(", ")
            ));
        }
        if o.non_orientable_parts > 0 {
            lines.push(format!(
                "warning: {} parts cannot be oriented consistently; their normals are not reliable",
                group(o.non_orientable_parts)
            ));
        }
        lines
    }

    fn input_line(&self) -> String {
        let i = &self.input;
        let what = match (i.format, i.encoding) {
            (Some(f), Some(Encoding::Text)) if f != MeshFormat::Obj => {
                format!("ASCII {}", f.name())
            }
            (Some(f), Some(Encoding::BinaryLittleEndian)) => {
                format!("binary little-endian {}", f.name())
            }
            (Some(f), Some(Encoding::BinaryBigEndian)) => format!("binary big-endian {}", f.name()),
            (Some(f), _) => f.name().to_string(),
            (None, _) => "in-memory mesh".to_string(),
        };
        let mut s = format!(
            "read {what}: {} vertices, {} polygons → {} triangles, 1 unit = {} m",
            group(i.vertices),
            group(i.polygons),
            group(i.triangles),
            i.metres_per_unit
        );
        if i.polygons_split > 0 {
            s += &format!(
                " ({} polygons split: {} as fans, {} non-convex by ear clipping)",
                group(i.polygons_split),
                group(i.polygons_split - i.nonconvex_polygons),
                group(i.nonconvex_polygons)
            );
        }
        if i.ignored_elements > 0 {
            s += &format!(
                "; skipped {} line/point/free-form elements",
                group(i.ignored_elements)
            );
        }
        s
    }
}

/// "no boundary (closed)" or "5 boundary loops of 3, 7, … edges".
fn boundary_text(loops: &[u32]) -> String {
    const SHOWN: usize = 8;
    match loops.len() {
        0 => "no boundary loops".to_string(),
        n => {
            let mut lens: Vec<String> = loops.iter().take(SHOWN).map(u32::to_string).collect();
            if n > SHOWN {
                lens.push("…".to_string());
            }
            let noun = if n == 1 { "loop" } else { "loops" };
            format!("{n} boundary {noun} of {} edges", lens.join(", "))
        }
    }
}

/// "1 part", "2 parts".
fn counted(n: u32, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{} {noun}s", group(n))
    }
}

/// 69451 → "69,451".
fn group(n: u32) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extensions_are_case_insensitive_with_or_without_dot() {
        assert_eq!(MeshFormat::from_extension("obj"), Some(MeshFormat::Obj));
        assert_eq!(MeshFormat::from_extension(".STL"), Some(MeshFormat::Stl));
        assert_eq!(MeshFormat::from_extension("Ply"), Some(MeshFormat::Ply));
        assert_eq!(MeshFormat::from_extension("off"), None);
        assert_eq!(MeshFormat::from_extension(""), None);
    }

    #[test]
    fn thousands_are_grouped() {
        assert_eq!(group(0), "0");
        assert_eq!(group(999), "999");
        assert_eq!(group(1000), "1,000");
        assert_eq!(group(69451), "69,451");
        assert_eq!(group(1234567), "1,234,567");
    }

    #[test]
    fn boundary_text_lists_lengths() {
        assert_eq!(boundary_text(&[]), "no boundary loops");
        assert_eq!(boundary_text(&[4]), "1 boundary loop of 4 edges");
        assert_eq!(boundary_text(&[3, 5]), "2 boundary loops of 3, 5 edges");
    }
}
