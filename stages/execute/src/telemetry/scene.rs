//! The 3D scene (`foxglove.SceneUpdate`): the object mesh at its true pose,
//! the planned path at the measured one, and the ink as it is laid, one
//! entity per log row holding only the new points (entities persist, so
//! the message stays small and the file grows linearly with the run).

use foxglove::messages::{
    Color, LinePrimitive, Point3, SceneEntity, SceneUpdate, TriangleListPrimitive,
    line_primitive::Type,
};
use nalgebra::Vector3;
use robodraw_mesh::Mesh;

const OBJECT: Color = Color {
    r: 0.75,
    g: 0.72,
    b: 0.68,
    a: 1.0,
};
const PLAN: Color = Color {
    r: 0.1,
    g: 0.45,
    b: 0.95,
    a: 0.8,
};
const INK: Color = Color {
    r: 0.05,
    g: 0.05,
    b: 0.05,
    a: 1.0,
};
/// Line widths, m.
const PLAN_WIDTH: f64 = 0.4e-3;
const INK_WIDTH: f64 = 0.6e-3;

fn point(p: [f64; 3]) -> Point3 {
    Point3 {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

fn entity(frame: &str, id: String, t_s: f64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(super::stamp(t_s)),
        frame_id: frame.into(),
        id,
        ..Default::default()
    }
}

fn strip(points: Vec<Point3>, color: Color, thickness: f64) -> LinePrimitive {
    LinePrimitive {
        r#type: Type::LineStrip as i32,
        thickness,
        points,
        color: Some(color),
        ..Default::default()
    }
}

/// The object mesh (indexed triangles) in `object_true`.
pub fn object(mesh: &Mesh) -> SceneUpdate {
    let mut e = entity("object_true", "object".into(), 0.0);
    e.triangles.push(TriangleListPrimitive {
        points: mesh.positions.iter().map(|p| point(*p)).collect(),
        color: Some(OBJECT),
        indices: mesh.faces.iter().flatten().copied().collect(),
        ..Default::default()
    });
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

/// The planned pen-down path in `object_measured`.
pub fn plan(planned: &[Vec<Vector3<f64>>]) -> SceneUpdate {
    let mut e = entity("object_measured", "plan".into(), 0.0);
    e.lines = planned
        .iter()
        .map(|l| {
            strip(
                l.iter().map(|p| point((*p).into())).collect(),
                PLAN,
                PLAN_WIDTH,
            )
        })
        .collect();
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

/// How much of the ink trace has been sent: the line and point reached,
/// and the count of points sent.
#[derive(Default)]
pub struct InkCursor {
    line: usize,
    point: usize,
    sent: u32,
    entities: u32,
}

impl InkCursor {
    /// The points after the cursor up to `total` as one entity (a strip
    /// per line, each continuing from the last point sent on its line),
    /// or `None` when nothing new was laid.
    pub fn advance<P: Copy + Into<[f64; 3]>>(
        &mut self,
        ink: &[Vec<P>],
        total: u32,
        t_s: f64,
    ) -> Option<SceneUpdate> {
        let mut lines = Vec::new();
        while self.sent < total && self.line < ink.len() {
            let line = &ink[self.line];
            if self.point >= line.len() {
                self.line += 1;
                self.point = 0;
                continue;
            }
            let n = (line.len() - self.point).min((total - self.sent) as usize);
            let from = self.point.saturating_sub(1);
            let points: Vec<Point3> = line[from..self.point + n]
                .iter()
                .map(|p| point((*p).into()))
                .collect();
            if points.len() >= 2 {
                lines.push(strip(points, INK, INK_WIDTH));
            }
            self.point += n;
            self.sent += n as u32;
        }
        if lines.is_empty() {
            return None;
        }
        let mut e = entity("object_true", format!("ink-{}", self.entities), t_s);
        self.entities += 1;
        e.lines = lines;
        Some(SceneUpdate {
            deletions: Vec::new(),
            entities: vec![e],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn xs(update: &SceneUpdate) -> Vec<Vec<f64>> {
        update.entities[0]
            .lines
            .iter()
            .map(|l| l.points.iter().map(|p| p.x).collect())
            .collect()
    }

    #[test]
    fn ink_is_sent_once_each_strip_continuing_from_the_last_point_sent() {
        let p = |x: f64| [x, 0.0, 0.0];
        let mut ink = vec![vec![p(0.0), p(1.0), p(2.0)]];
        let mut c = InkCursor::default();
        // One point is not a line yet; it starts the next strip.
        assert!(c.advance(&ink, 1, 0.0).is_none());
        assert_eq!(
            xs(&c.advance(&ink, 3, 0.01).unwrap()),
            vec![vec![0.0, 1.0, 2.0]]
        );
        assert!(c.advance(&ink, 3, 0.02).is_none());
        ink[0].push(p(3.0));
        ink.push(vec![p(10.0), p(11.0)]);
        let u = c.advance(&ink, 6, 0.03).unwrap();
        assert_eq!(xs(&u), vec![vec![2.0, 3.0], vec![10.0, 11.0]]);
        assert_eq!(u.entities[0].id, "ink-1");
        assert_eq!(u.entities[0].frame_id, "object_true");
    }

    #[test]
    fn the_mesh_is_one_indexed_triangle_list_in_the_true_object_frame() {
        let mesh = Mesh {
            positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            faces: vec![[0, 1, 2]],
        };
        let u = object(&mesh);
        let t = &u.entities[0].triangles[0];
        assert_eq!((t.points.len(), t.indices.clone()), (3, vec![0, 1, 2]));
        assert_eq!(u.entities[0].frame_id, "object_true");
    }
}
