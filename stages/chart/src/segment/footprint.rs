//! The pattern footprint: charts it overlaps are merged (thesis 3.2.2, last
//! paragraph).
//!
//! The footprint is a disc of the given radius around the anchor. We take the
//! *Euclidean-on-surface* disc: the faces connected to the anchor face whose
//! closest point lies within `radius` of the anchor point in space. Euclidean
//! distance never exceeds geodesic distance, so this disc contains the
//! geodesic one: the merged chart covers at least the pattern. Faces also
//! have to be reachable along the surface within 1.2 · `radius` (centroid
//! paths, which overestimate geodesics by up to ~15 %), so that on a thin part, such as an ear, the disc does not wrap
//! around the rim onto the other side, which is near in space but far on the
//! surface. A disc is
//! invariant under the placement's rotation, so rotating the pattern never
//! changes the segmentation.
//!
//! When the disc overlaps several charts, their union becomes one chart if
//! it respects the caps. Otherwise the anchor chart is the disc plus what
//! grows from it, nearest first, inside the union while the normal and size
//! caps hold; the rest of the union stays with its old charts (split into
//! connected pieces later by [`super::constraints`]).

use std::collections::BinaryHeap;

use robodraw_mesh::mesh::{dot, norm, normalize, sub};
use robodraw_mesh::topology::NONE;

use super::geodesic::{Geodesic, Near};

/// How much longer than the radius a centroid path to a disc face may be:
/// such paths overestimate the geodesic distance by up to ~15 %.
const GEODESIC_SLACK: f64 = 1.2;
use super::{Context, add_scaled};
use crate::anchor::{SnappedAnchor, closest_point_on_triangle};

/// Faces of the footprint disc, ascending.
pub(crate) fn disc_faces(
    ctx: &Context,
    anchor: &SnappedAnchor,
    radius: f64,
    geo: &mut Geodesic,
) -> Vec<u32> {
    // The surface path bound: centroid paths overestimate geodesics by up
    // to ~15 % on regular grids, and start at the anchor face's centroid.
    let offset = norm(sub(ctx.graph.centroids[anchor.face as usize], anchor.point));
    let limit = GEODESIC_SLACK * radius + offset;
    geo.run(
        &ctx.graph,
        &[(anchor.face, 0.0)],
        limit,
        |_| true,
        |_, _| true,
    );
    let mut seen = vec![false; ctx.mesh.faces.len()];
    let mut out = vec![anchor.face];
    seen[anchor.face as usize] = true;
    let mut i = 0;
    while i < out.len() {
        let f = out[i];
        i += 1;
        for &g in &ctx.topo.face_neighbors[f as usize] {
            if g == NONE || seen[g as usize] || geo.dist(g) > limit {
                continue;
            }
            seen[g as usize] = true;
            let (q, _) = closest_point_on_triangle(anchor.point, ctx.mesh.corners(g as usize));
            let d = sub(q, anchor.point);
            if dot(d, d) <= radius * radius {
                out.push(g);
            }
        }
    }
    out.sort_unstable();
    out
}

/// Merges the charts the disc overlaps into one; returns the new labels.
/// `fresh` is a label no chart uses yet.
pub(crate) fn merge(ctx: &Context, labels: &mut [u32], disc: &[u32], anchor_face: u32, fresh: u32) {
    let mut touched: Vec<u32> = disc.iter().map(|&f| labels[f as usize]).collect();
    touched.sort_unstable();
    touched.dedup();
    if touched.len() < 2 {
        return;
    }
    let in_union = |l: u32| touched.binary_search(&l).is_ok();
    let union: Vec<u32> = (0..labels.len() as u32)
        .filter(|&f| in_union(labels[f as usize]))
        .collect();
    let keep_whole = union.len() <= ctx.max_faces && ctx.within_cap(&union);
    let anchor_chart = if keep_whole {
        union
    } else {
        grow_from_disc(ctx, labels, disc, anchor_face, &touched)
    };
    for f in anchor_chart {
        labels[f as usize] = fresh;
    }
}

/// The disc plus faces of the touched charts, nearest to the anchor first,
/// while the running mean normal and the face count stay within the caps.
fn grow_from_disc(
    ctx: &Context,
    labels: &[u32],
    disc: &[u32],
    anchor_face: u32,
    touched: &[u32],
) -> Vec<u32> {
    let nf = labels.len();
    let mut taken = vec![false; nf];
    let mut dist = vec![f64::INFINITY; nf];
    let mut sum = [0.0; 3];
    let mut out = Vec::new();
    let mut heap = BinaryHeap::new();
    let take = |f: u32, taken: &mut [bool], sum: &mut [f64; 3], out: &mut Vec<u32>| {
        taken[f as usize] = true;
        out.push(f);
        add_scaled(sum, ctx.areas[f as usize], ctx.normals[f as usize]);
    };
    for &f in disc {
        take(f, &mut taken, &mut sum, &mut out);
    }
    dist[anchor_face as usize] = 0.0;
    heap.push(Near {
        dist: 0.0,
        face: anchor_face,
    });
    while let Some(Near { dist: d, face }) = heap.pop() {
        if d > dist[face as usize] {
            continue;
        }
        if !taken[face as usize] {
            let fits = out.len() < ctx.max_faces
                && dot(ctx.normals[face as usize], normalize(sum)) >= ctx.cos_cap;
            if !fits {
                continue; // a wall: do not grow past a face the cap refuses
            }
            take(face, &mut taken, &mut sum, &mut out);
        }
        for &g in &ctx.topo.face_neighbors[face as usize] {
            if g == NONE || touched.binary_search(&labels[g as usize]).is_err() {
                continue;
            }
            let nd = d + ctx.graph.step(face, g);
            if nd < dist[g as usize] {
                dist[g as usize] = nd;
                heap.push(Near { dist: nd, face: g });
            }
        }
    }
    out.sort_unstable();
    out
}
