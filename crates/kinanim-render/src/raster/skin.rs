//! The body drawn as a silhouette: tapered capsules along the segments, the head, path helpers.
#![allow(unused_imports)]

use super::*;

/// The head drawn on top of a trunk: its centre this far along the trunk beyond the shoulder,
/// and its radius, metres.
pub(super) const HEAD_OFFSET_M: f64 = 0.24;
pub(super) const HEAD_RADIUS_M: f64 = 0.11;

/// The head above arm5's trunk (hip → shoulder, pointing up): centre and radius in metres. Other
/// models get none (a leg chain's "trunk" rib → hip points down: a head there would sit on the
/// knee).
pub(super) fn head(trial: &TrialView, joints: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if trial.character.skeleton.name != "arm5" {
        return None;
    }
    let k = trial.character.skeleton.joints.iter().position(|j| j.segment.as_deref() == Some("trunk"))?;
    let (a, b) = (joints.get(k)?, joints.get(k + 1)?);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = dx.hypot(dy);
    if l.is_nan() || l <= 1e-9 {
        return None;
    }
    Some(([b[0] + dx / l * HEAD_OFFSET_M, b[1] + dy / l * HEAD_OFFSET_M], HEAD_RADIUS_M))
}

/// Half-widths of a segment at its near and far joint, metres: arm5's trunk as drawn before (a
/// torso seen from the side), every other segment by body proportion as the .glb sizes it (a
/// thigh thicker than a shank whatever their lengths), a little wider for the picture.
pub(super) fn segment_radii(name: Option<&str>, length_m: f64) -> (f64, f64) {
    match name {
        Some("trunk") => (0.13, 0.11),
        other => {
            let (a, b) = kinanim_skeleton::body::capsule_radii(other, length_m);
            (1.2 * a, 1.2 * b)
        }
    }
}

/// The silhouette: one path of capsules (a circle at each end and the outer tangents between),
/// all wound the same way so a non-zero fill paints their union once.
pub(super) fn skin_path(cam: &Camera, trial: &TrialView, joints: &[[f64; 2]]) -> Option<Path> {
    let s = cam.scale_px_per_m;
    let mut pb = PathBuilder::new();
    let mut capsule = |a: [f64; 2], b: [f64; 2], ra: f64, rb: f64| {
        let (Some(pa), Some(pb_)) = (cam.project_pt(a), cam.project_pt(b)) else { return };
        let (ra, rb) = ((ra * s) as f32, (rb * s) as f32);
        push_circle(&mut pb, pa, ra);
        push_circle(&mut pb, pb_, rb);
        let (dx, dy) = (pb_.0 - pa.0, pb_.1 - pa.1);
        let l = dx.hypot(dy);
        if l <= (ra - rb).abs() || l < 1e-3 {
            return;
        }
        let (d, n) = ((dx / l, dy / l), (-dy / l, dx / l));
        let sin = (ra - rb) / l;
        let cos = (1.0 - sin * sin).max(0.0).sqrt();
        let u1 = (n.0 * cos - d.0 * sin, n.1 * cos - d.1 * sin);
        let u2 = (-n.0 * cos - d.0 * sin, -n.1 * cos - d.1 * sin);
        let quad = [
            (pa.0 + ra * u1.0, pa.1 + ra * u1.1),
            (pb_.0 + rb * u1.0, pb_.1 + rb * u1.1),
            (pb_.0 + rb * u2.0, pb_.1 + rb * u2.1),
            (pa.0 + ra * u2.0, pa.1 + ra * u2.1),
        ];
        push_polygon_positive(&mut pb, &quad);
    };
    let names = &trial.character.skeleton.joints;
    for k in 0..joints.len().saturating_sub(1) {
        let (a, b) = (joints[k], joints[k + 1]);
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        let (ra, rb) = segment_radii(names.get(k).and_then(|j| j.segment.as_deref()), length);
        capsule(a, b, ra, rb);
    }
    if let Some((c, r)) = head(trial, joints) {
        if let Some(k) = names.iter().position(|j| j.segment.as_deref() == Some("trunk")) {
            if let Some(neck) = joints.get(k + 1) {
                capsule(*neck, c, 0.05, 0.045);
            }
        }
        if let Some(pc) = cam.project_pt(c) {
            push_circle(&mut pb, pc, (r * s) as f32);
        }
    }
    pb.finish()
}

/// A circle of four cubic arcs, wound with a positive shoelace area in pixel coordinates.
pub(super) fn push_circle(pb: &mut PathBuilder, c: (f32, f32), r: f32) {
    if !(r > 0.0 && c.0.is_finite() && c.1.is_finite()) {
        return;
    }
    let k = 0.552_284_8 * r;
    let (x, y) = c;
    pb.move_to(x + r, y);
    pb.cubic_to(x + r, y + k, x + k, y + r, x, y + r);
    pb.cubic_to(x - k, y + r, x - r, y + k, x - r, y);
    pb.cubic_to(x - r, y - k, x - k, y - r, x, y - r);
    pb.cubic_to(x + k, y - r, x + r, y - k, x + r, y);
    pb.close();
}

pub(super) fn push_polygon_positive(pb: &mut PathBuilder, pts: &[(f32, f32)]) {
    if pts.len() < 3 || !pts.iter().all(|p| p.0.is_finite() && p.1.is_finite()) {
        return;
    }
    let area: f32 = (0..pts.len())
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum();
    let ordered: Vec<(f32, f32)> = if area >= 0.0 { pts.to_vec() } else { pts.iter().rev().copied().collect() };
    pb.move_to(ordered[0].0, ordered[0].1);
    for p in &ordered[1..] {
        pb.line_to(p.0, p.1);
    }
    pb.close();
}

pub(super) fn circle_path(c: (f32, f32), r: f32) -> Option<Path> {
    let mut pb = PathBuilder::new();
    push_circle(&mut pb, c, r);
    pb.finish()
}

pub(super) fn fill_circle(pm: &mut Pixmap, c: (f32, f32), r: f32, rgb: Rgb, alpha: f32) {
    if let Some(path) = circle_path(c, r) {
        pm.fill_path(&path, &paint(rgb, alpha), FillRule::Winding, Transform::identity(), None);
    }
}

/// An open path through the points (none for fewer than two).
pub(crate) fn polyline(pts: &[(f32, f32)]) -> Option<Path> {
    path_through(pts, false)
}

/// The path through the finite points of `pts`, closed or open.
fn path_through(pts: &[(f32, f32)], closed: bool) -> Option<Path> {
    let mut it = pts.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
    let first = it.next()?;
    let mut pb = PathBuilder::new();
    pb.move_to(first.0, first.1);
    for p in it {
        pb.line_to(p.0, p.1);
    }
    if closed {
        pb.close();
    }
    pb.finish()
}

/// The closed polygon through `pts` (the non-finite ones left out).
pub(crate) fn polygon(pts: &[(f32, f32)]) -> Option<Path> {
    path_through(pts, true)
}

/// The convex hull of `pts` (Andrew's monotone chain), counterclockwise in pixel axes.
pub(crate) fn convex_hull(pts: &[(f32, f32)]) -> Vec<(f32, f32)> {
    let mut p: Vec<(f32, f32)> = pts.iter().copied().filter(|q| q.0.is_finite() && q.1.is_finite()).collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f32, f32), a: (f32, f32), b: (f32, f32)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f32, f32)> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let points: Box<dyn Iterator<Item = &(f32, f32)>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in points {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

pub(crate) fn color(rgb: Rgb, alpha: f32) -> tiny_skia::Color {
    tiny_skia::Color::from_rgba8(rgb[0], rgb[1], rgb[2], (alpha.clamp(0.0, 1.0) * 255.0).round() as u8)
}

pub(crate) fn paint(rgb: Rgb, alpha: f32) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(color(rgb, alpha));
    p.anti_alias = true;
    p
}

pub(crate) fn stroke(width: f32) -> Stroke {
    Stroke { width: width.max(0.1), line_cap: LineCap::Round, line_join: LineJoin::Round, ..Stroke::default() }
}

/// The colour mixed toward black: `f` = 1 keeps it.
pub(crate) fn darker(c: Rgb, f: f32) -> Rgb {
    c.map(|v| (v as f32 * f).round() as u8)
}

/// The silhouette's shape for a trial, as [`skin_path`] draws it: per segment (joint k to k + 1)
/// its radii at both ends, metres; and the head (arm5), the joint it sits beyond, its distance
/// along the trunk and its radius, with the neck's radii. The report draws the same shape.
pub struct SkinShape {
    pub radii_m: Vec<(f64, f64)>,
    /// (trunk's first joint, centre offset beyond its second along the trunk, radius).
    pub head: Option<(usize, f64, f64)>,
    pub neck_radii_m: (f64, f64),
}

pub fn skin_shape(trial: &TrialView) -> SkinShape {
    let joints = &trial.character.skeleton.joints;
    let radii_m = (0..joints.len().saturating_sub(1))
        .map(|k| {
            let o = joints[k + 1].rest_offset_m;
            segment_radii(joints[k].segment.as_deref(), o[0].hypot(o[1]))
        })
        .collect();
    let head = (trial.character.skeleton.name == "arm5")
        .then(|| joints.iter().position(|j| j.segment.as_deref() == Some("trunk")))
        .flatten()
        .map(|k| (k, HEAD_OFFSET_M, HEAD_RADIUS_M));
    SkinShape { radii_m, head, neck_radii_m: (0.05, 0.045) }
}
