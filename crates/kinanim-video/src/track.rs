//! Identities kept through a trial.
//!
//! - **Static spots** go first: a place where detections sit in at least half the frames
//!   with a spread under `static_px` (a lamp, a sticker on the wall) is not a marker; every
//!   detection within 3 px of it is dropped. A marker that never moves is indistinguishable
//!   from such a spot and is dropped too (the error then says so).
//! - **Initial identities** in the start frame: from `--init` (each name's click, the nearest
//!   detection within 12 px), or from the chain's geometry when the first frame holds exactly
//!   the model's markers: markers on one rigid segment keep their distance as the limb moves,
//!   so the chain is the path of least distance variation over the first two seconds, its root
//!   the end that fits the model's segment proportions ([`order_by_motion`]). Otherwise the
//!   error asks for `--init`.
//! - **Each frame**: every track predicts its position (constant velocity from its last two
//!   sightings); one global assignment (the Hungarian method) of tracks to detections
//!   minimizes the sum of costs: the squared distance to the prediction over its spread (σ =
//!   0.15 of a frame's maximum travel + 2 px, times the frames since the track was last seen),
//!   plus, on a chain, how far the detection is from a segment's length (its median so far)
//!   from each neighbour seen last frame, over 15 % of it + 3 px. Each track is free instead
//!   to be missing at one price, above any detection's; a detection is allowed to a track only
//!   within the distance the maximum speed covers since the track was last seen. So a hidden marker is
//!   missing there — its neighbour's detection is its neighbour's — and is picked up again
//!   when it reappears within reach.
//! - **Partly hidden**: a sample whose radius is under 90 % of its track's median (an arm in
//!   front of it) is dropped: its centre would be off.
//! - The start frame may be any frame: tracks run forward from it to the end and backward from
//!   it to the first frame.

use crate::assign::assign;
use crate::detect::Detection;

/// How markers move.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackOptions {
    /// The fastest a marker moves, pixels per second.
    pub max_speed_px_per_s: f64,
    pub rate_hz: f64,
    /// A place whose detections spread less than this (pixels, SD) over at least half the
    /// frames is a static spot.
    pub static_px: f64,
}

/// One tracked sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub u: f64,
    pub v: f64,
    pub quality: f64,
    pub sigma_px: f64,
    pub radius_px: f64,
}

impl Sample {
    fn of(d: &Detection) -> Sample {
        Sample { u: d.u, v: d.v, quality: d.quality, sigma_px: d.sigma_px, radius_px: d.radius_px }
    }
}

/// A named track: one sample (or none) per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    pub name: String,
    pub samples: Vec<Option<Sample>>,
}

/// How the start frame's identities are given.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    /// From the chain's motion from frame 0 on ([`order_by_motion`]): the segments' lengths in
    /// proportion, root first, tell its root.
    Geometry(Vec<f64>),
    /// Clicks: (name, frame, u, v), one frame for all.
    Clicks(Vec<(String, usize, f64, f64)>),
}

/// The static spots among the frames' detections: (u, v) of each.
pub fn static_spots(frames: &[Vec<Detection>], static_px: f64) -> Vec<[f64; 2]> {
    let n = frames.len();
    if n < 4 {
        return Vec::new();
    }
    // Cells of 4 px; each detection counted in its cell.
    let mut cells: std::collections::HashMap<(i64, i64), Vec<[f64; 2]>> = std::collections::HashMap::new();
    for dets in frames {
        for d in dets {
            cells.entry(((d.u / 4.0).floor() as i64, (d.v / 4.0).floor() as i64)).or_default().push([d.u, d.v]);
        }
    }
    let mut keys: Vec<(i64, i64)> = cells.keys().copied().collect();
    keys.sort_unstable();
    let mut spots: Vec<[f64; 2]> = Vec::new();
    for (cx, cy) in keys {
        // The cell and its neighbours: a spot on a cell border counts once.
        let mut pts: Vec<[f64; 2]> = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(p) = cells.get(&(cx + dx, cy + dy)) {
                    pts.extend(p);
                }
            }
        }
        if pts.len() * 2 < n {
            continue;
        }
        let m = [
            pts.iter().map(|p| p[0]).sum::<f64>() / pts.len() as f64,
            pts.iter().map(|p| p[1]).sum::<f64>() / pts.len() as f64,
        ];
        let near: Vec<&[f64; 2]> = pts.iter().filter(|p| (p[0] - m[0]).hypot(p[1] - m[1]) < 3.0).collect();
        if near.len() * 2 < n {
            continue;
        }
        let sd = (near.iter().map(|p| (p[0] - m[0]).powi(2) + (p[1] - m[1]).powi(2)).sum::<f64>() / near.len() as f64)
            .sqrt();
        if sd < static_px && !spots.iter().any(|s| (s[0] - m[0]).hypot(s[1] - m[1]) < 3.0) {
            spots.push(m);
        }
    }
    spots
}

/// The detections less those at a static spot.
pub fn without_static(frames: &[Vec<Detection>], spots: &[[f64; 2]]) -> Vec<Vec<Detection>> {
    frames
        .iter()
        .map(|dets| {
            dets.iter().filter(|d| !spots.iter().any(|s| (s[0] - d.u).hypot(s[1] - d.v) < 3.0)).copied().collect()
        })
        .collect()
}

/// Every ordering of `0..n` (Heap's algorithm), each passed to `visit`.
fn each_ordering(n: usize, mut visit: impl FnMut(&[usize])) {
    let mut perm: Vec<usize> = (0..n).collect();
    let mut c = vec![0usize; n];
    visit(&perm);
    let mut i = 0;
    while i < n {
        if c[i] < i {
            if i % 2 == 0 {
                perm.swap(0, i);
            } else {
                perm.swap(c[i], i);
            }
            visit(&perm);
            c[i] += 1;
            i = 0;
        } else {
            c[i] = 0;
            i += 1;
        }
    }
}

/// The chain among anonymous tracks over their first `k` frames: the path of least summed
/// variation of distance (robust: 1.4826 × median absolute deviation over the median), or why
/// it is not yet clear.
fn chain_in_window(anon: &[Track], n: usize, k: usize, misfit: &dyn Fn(&[usize]) -> f64) -> Result<Vec<usize>, String> {
    let mut cv = vec![vec![f64::INFINITY; n]; n];
    for i in 0..n {
        for j in i + 1..n {
            let mut ds: Vec<f64> = (0..k)
                .filter_map(|f| match (anon[i].samples[f], anon[j].samples[f]) {
                    (Some(a), Some(b)) => Some((a.u - b.u).hypot(a.v - b.v)),
                    _ => None,
                })
                .collect();
            if ds.len() >= 5 {
                ds.sort_by(f64::total_cmp);
                let m = ds[ds.len() / 2];
                let mut dev: Vec<f64> = ds.iter().map(|d| (d - m).abs()).collect();
                dev.sort_by(f64::total_cmp);
                if m > 0.0 {
                    cv[i][j] = 1.4826 * dev[dev.len() / 2] / m;
                    cv[j][i] = cv[i][j];
                }
            }
        }
    }
    let mut best: Vec<(f64, Vec<usize>)> = Vec::new();
    each_ordering(n, |p| {
        // Rigidity along the path plus the fit of its distances to the model's proportions
        // (which also tells the root end).
        let c: f64 = p.windows(2).map(|w| cv[w[0]][w[1]]).sum::<f64>() + misfit(p);
        best.push((c, p.to_vec()));
        best.sort_by(|a, b| a.0.total_cmp(&b.0));
        best.truncate(2);
    });
    let (c, path) = best[0].clone();
    if !c.is_finite() {
        return Err("the markers are not seen together often enough to tell the chain".into());
    }
    let on_path = |i: usize, j: usize| path.windows(2).any(|w| (w[0] == i && w[1] == j) || (w[0] == j && w[1] == i));
    let moved = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .filter(|&(i, j)| !on_path(i, j))
        .any(|(i, j)| cv[i][j] >= 0.05);
    if !moved {
        return Err(
            "the markers hardly move relative to each other in the first two seconds, so the chain cannot be told"
                .into(),
        );
    }
    if let Some((second, _)) = best.get(1) {
        if *second < 1.5 * c {
            return Err(format!("the chain's order is ambiguous (scores {c:.3} and {second:.3})"));
        }
    }
    Ok(path)
}

/// The chain's order among frame 0's detections (indices, root first), from the way they
/// move: markers on one rigid segment keep their distance while every other pair's changes as
/// the joints turn.
///
/// The detections are followed anonymously over the first two seconds; for each pair, the
/// robust coefficient of variation of its distance (1.4826 × the median absolute deviation over
/// the median, over the frames both are seen in, at least 5). The chain is the path through all
/// of them (every ordering, either way round) of least summed variation plus misfit to the
/// model's segment proportions `ratios` (`√(Σ (d − s L)² / Σ (s L)²)` at the best scale `s`,
/// which also tells the root end), taken from the shortest window from the start (10, 13,
/// 16 … frames) where it is unambiguous: the next best scores at least 1.5 times as much, and
/// some pair off the path varies by 5 % or more (the limb moved).
pub fn order_by_motion(frames: &[Vec<Detection>], ratios: &[f64], o: &TrackOptions) -> Result<Vec<usize>, String> {
    let Some(first) = frames.first() else { return Err("no frames".into()) };
    let n = first.len();
    if n < 2 {
        return Ok((0..n).collect());
    }
    if n > 8 {
        return Err(format!("{n} markers are too many to order by their motion alone"));
    }
    if ratios.len() != n - 1 || !ratios.iter().all(|r| r.is_finite() && *r > 0.0) {
        return Err("the model gives no segment proportions to find its chain's root by".into());
    }
    let k_max = frames.len().min(((2.0 * o.rate_hz).ceil() as usize).max(10));
    let mut anon: Vec<Track> = (0..n).map(|i| Track { name: i.to_string(), samples: vec![None; k_max] }).collect();
    for (t, d) in first.iter().enumerate() {
        anon[t].samples[0] = Some(Sample::of(d));
    }
    run(&frames[..k_max], 1..k_max, 0, first, &mut anon, o, false);
    // The shortest window from the start that tells the chain: fast motion later (a release)
    // may confuse anonymous tracks, so the first frames that show enough motion decide.
    let pts: Vec<[f64; 2]> = first.iter().map(|d| [d.u, d.v]).collect();
    let misfit = |p: &[usize]| {
        let ds: Vec<f64> =
            p.windows(2).map(|w| (pts[w[0]][0] - pts[w[1]][0]).hypot(pts[w[0]][1] - pts[w[1]][1])).collect();
        let sll: f64 = ratios.iter().map(|l| l * l).sum();
        let s = ds.iter().zip(ratios).map(|(d, l)| d * l).sum::<f64>() / sll;
        if !(s > 0.0) {
            return f64::INFINITY;
        }
        (ds.iter().zip(ratios).map(|(d, l)| (d - s * l).powi(2)).sum::<f64>() / (s * s * sll)).sqrt()
    };
    let mut why = String::from("too few frames");
    for k in (10.min(k_max)..=k_max).step_by(3) {
        match chain_in_window(&anon, n, k, &misfit) {
            Ok(path) => return Ok(path),
            Err(e) => why = e,
        }
    }
    Err(why)
}

struct State {
    /// Last seen position and frame, and velocity per frame.
    p: [f64; 2],
    seen: usize,
    vel: [f64; 2],
    moving: bool,
}

/// Runs tracks from `start` (one detection index per name, in the start frame) over `order`
/// of frames; fills `tracks`.
fn run(
    frames: &[Vec<Detection>],
    order: impl Iterator<Item = usize>,
    start_frame: usize,
    start: &[Detection],
    tracks: &mut [Track],
    o: &TrackOptions,
    chain: bool,
) {
    let per_frame = o.max_speed_px_per_s / o.rate_hz;
    // A frame's unknown acceleration moves a marker this far from its prediction (1 σ).
    let sigma0 = 0.15 * per_frame + 2.0;
    let mut states: Vec<State> =
        start.iter().map(|d| State { p: [d.u, d.v], seen: start_frame, vel: [0.0, 0.0], moving: false }).collect();
    // Each segment's lengths seen so far (chain neighbours k, k + 1), for its median.
    let mut lengths: Vec<Vec<f64>> = (0..start.len().saturating_sub(1))
        .map(|k| vec![(start[k].u - start[k + 1].u).hypot(start[k].v - start[k + 1].v)])
        .collect();
    let median = |v: &Vec<f64>| {
        let mut w = v.clone();
        w.sort_by(f64::total_cmp);
        w[w.len() / 2]
    };
    let missing = 1e6;
    for f in order {
        let dets = &frames[f];
        let nt = states.len();
        let nd = dets.len();
        let preds: Vec<([f64; 2], f64)> = states
            .iter()
            .map(|s| {
                let gap = f.abs_diff(s.seen) as f64;
                ([s.p[0] + s.vel[0] * gap, s.p[1] + s.vel[1] * gap], gap)
            })
            .collect();
        let seg: Vec<f64> = lengths.iter().map(median).collect();
        // Columns: the detections, then one "missing" column per track.
        let cols = nd + nt;
        let mut cost = vec![f64::INFINITY; nt * cols];
        for (t, s) in states.iter().enumerate() {
            let (pred, gap) = preds[t];
            let reach = per_frame * gap + 2.0;
            let sigma = sigma0 * gap.max(1.0);
            for (k, d) in dets.iter().enumerate() {
                if (d.u - s.p[0]).hypot(d.v - s.p[1]) > reach {
                    continue;
                }
                let mut c = ((d.u - pred[0]).powi(2) + (d.v - pred[1]).powi(2)) / (sigma * sigma);
                // On a chain, a marker stays a segment's length from a neighbour seen last
                // frame: its identity, when it reappears beside another.
                if chain {
                    for (j, l) in [(t.wrapping_sub(1), t.wrapping_sub(1)), (t + 1, t)] {
                        if j < nt && preds[j].1 <= 1.0 {
                            if let Some(&len) = seg.get(l) {
                                let dist = (d.u - preds[j].0[0]).hypot(d.v - preds[j].0[1]);
                                c += ((dist - len) / (0.15 * len + 3.0)).powi(2);
                            }
                        }
                    }
                }
                cost[t * cols + k] = c;
            }
            // One price of missing for every track, above any detection's: a track goes
            // without only when no detection is in its reach or another track's claim on it
            // is better.
            cost[t * cols + nd + t] = missing;
        }
        let a = assign(&cost, nt, cols);
        for (t, s) in states.iter_mut().enumerate() {
            match a[t] {
                Some(k) if k < nd && cost[t * cols + k].is_finite() => {
                    let d = dets[k];
                    let gap = f.abs_diff(s.seen).max(1) as f64;
                    let v = [(d.u - s.p[0]) / gap, (d.v - s.p[1]) / gap];
                    s.vel = if s.moving { [0.5 * s.vel[0] + 0.5 * v[0], 0.5 * s.vel[1] + 0.5 * v[1]] } else { v };
                    s.moving = true;
                    s.p = [d.u, d.v];
                    s.seen = f;
                    tracks[t].samples[f] = Some(Sample::of(&d));
                }
                _ => tracks[t].samples[f] = None,
            }
        }
        if chain {
            for (k, l) in lengths.iter_mut().enumerate() {
                if let (Some(a), Some(b)) = (tracks[k].samples[f], tracks[k + 1].samples[f]) {
                    if l.len() < 200 {
                        l.push((a.u - b.u).hypot(a.v - b.v));
                    }
                }
            }
        }
    }
}

/// The tracks of `names` through the frames' detections (static spots already removed).
pub fn track(
    frames: &[Vec<Detection>],
    names: &[String],
    start: &Start,
    o: &TrackOptions,
) -> Result<Vec<Track>, (usize, String)> {
    let n = frames.len();
    let mut tracks: Vec<Track> = names.iter().map(|nm| Track { name: nm.clone(), samples: vec![None; n] }).collect();
    if n == 0 || names.is_empty() {
        return Ok(tracks);
    }
    let (f0, first): (usize, Vec<Detection>) = match start {
        Start::Geometry(ratios) => {
            let dets = &frames[0];
            if dets.len() != names.len() {
                return Err((
                    0,
                    format!(
                        "{} markers found where the model has {} ({}): give --init with a click per marker",
                        dets.len(),
                        names.len(),
                        names.join(", ")
                    ),
                ));
            }
            let ord = order_by_motion(frames, ratios, o)
                .map_err(|m| (0, format!("{m}: give --init with a click per marker")))?;
            (0, ord.into_iter().map(|k| dets[k]).collect())
        }
        Start::Clicks(clicks) => {
            let f0 = clicks.first().map_or(0, |c| c.1);
            if clicks.iter().any(|c| c.1 != f0) {
                return Err((f0, "--init: every click must be on the same frame".into()));
            }
            if f0 >= n {
                return Err((f0, format!("--init names frame {f0}, but the video has {n} frames")));
            }
            let mut first = Vec::new();
            let mut used = Vec::new();
            for nm in names {
                let Some(c) = clicks.iter().find(|c| c.0.eq_ignore_ascii_case(nm)) else {
                    return Err((f0, format!("--init has no click for {nm}")));
                };
                let near = frames[f0]
                    .iter()
                    .enumerate()
                    .filter(|(k, d)| !used.contains(k) && (d.u - c.2).hypot(d.v - c.3) <= 12.0)
                    .min_by(|a, b| {
                        let da = (a.1.u - c.2).hypot(a.1.v - c.3);
                        let db = (b.1.u - c.2).hypot(b.1.v - c.3);
                        da.total_cmp(&db)
                    });
                let Some((k, d)) = near else {
                    return Err((f0, format!("no marker within 12 px of the click for {nm} at ({}, {})", c.2, c.3)));
                };
                used.push(k);
                first.push(*d);
            }
            (f0, first)
        }
    };
    for (t, d) in first.iter().enumerate() {
        tracks[t].samples[f0] = Some(Sample::of(d));
    }
    run(frames, f0 + 1..n, f0, &first, &mut tracks, o, true);
    run(frames, (0..f0).rev(), f0, &first, &mut tracks, o, true);
    for t in &mut tracks {
        drop_partly_hidden(t);
    }
    Ok(tracks)
}

/// A marker partly covered (an arm passing in front) looks smaller and its centre is off: a
/// sample whose radius is under 90 % of the track's median is dropped (missing).
pub fn drop_partly_hidden(t: &mut Track) {
    let mut r: Vec<f64> = t.samples.iter().flatten().map(|s| s.radius_px).collect();
    if r.len() < 5 {
        return;
    }
    r.sort_by(f64::total_cmp);
    let median = r[r.len() / 2];
    for s in t.samples.iter_mut() {
        if s.is_some_and(|x| x.radius_px < 0.9 * median) {
            *s = None;
        }
    }
}

/// One object (the ball) through its own detections: from the first frame holding any (the
/// one of most contrast there), each frame the detection nearest the prediction within reach.
pub fn track_one(frames: &[Vec<Detection>], name: &str, o: &TrackOptions) -> Track {
    let n = frames.len();
    let mut tr = vec![Track { name: name.to_string(), samples: vec![None; n] }];
    let Some(f0) = frames.iter().position(|d| !d.is_empty()) else { return tr.remove(0) };
    let Some(big) = frames[f0].iter().max_by(|a, b| a.contrast.total_cmp(&b.contrast)) else { return tr.remove(0) };
    tr[0].samples[f0] = Some(Sample::of(big));
    run(frames, f0 + 1..n, f0, &[*big], &mut tr, o, false);
    tr.remove(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(u: f64, v: f64) -> Detection {
        Detection { u, v, radius_px: 4.0, contrast: 100.0, sigma_px: 0.05, roundness: 1.0, quality: 0.8 }
    }

    /// An arm hanging at the side (the hand beside the hip, where the shortest path through
    /// the markers is not the chain) swings forward: rigid segments, joints turning. Detections
    /// shuffled in every frame; the chain comes back root first.
    #[test]
    fn the_chain_is_told_by_its_motion() {
        let o = TrackOptions { max_speed_px_per_s: 6000.0, rate_hz: 30.0, static_px: 0.5 };
        let lengths = [120.0, 70.0, 60.0, 24.0];
        let pose = |f: usize| {
            let t = f as f64 / 30.0;
            // Angles from straight down (v down: +v is down), radians.
            let trunk = std::f64::consts::PI - 0.05 * t;
            let angles = [trunk, 0.1 + 1.2 * t, 0.2 + 2.0 * t, 0.25 + 2.2 * t];
            let mut p = vec![[500.0 + 20.0 * t, 420.0]];
            for (l, a) in lengths.iter().zip(angles) {
                let q = p[p.len() - 1];
                p.push([q[0] + l * a.sin(), q[1] + l * a.cos()]);
            }
            p
        };
        let frames: Vec<Vec<Detection>> = (0..40)
            .map(|f| {
                let p = pose(f);
                [3, 0, 4, 1, 2].iter().map(|&k| det(p[k][0], p[k][1])).collect()
            })
            .collect();
        let ord = order_by_motion(&frames, &[0.52, 0.31, 0.27, 0.11], &o).unwrap();
        assert_eq!(ord, [1, 3, 4, 0, 2], "frame 0 holds the markers as 3, 0, 4, 1, 2");
    }

    /// Two markers cross paths; one is hidden for three frames beside the other: it is missing
    /// there, never given its neighbour's detection, and picked up again.
    #[test]
    fn a_hidden_marker_is_missing_not_swapped() {
        let o = TrackOptions { max_speed_px_per_s: 3000.0, rate_hz: 30.0, static_px: 0.5 };
        let a = |f: usize| det(100.0 + 10.0 * f as f64, 200.0);
        let b = |f: usize| det(100.0 + 10.0 * f as f64, 215.0);
        let frames: Vec<Vec<Detection>> =
            (0..20).map(|f| if (8..11).contains(&f) { vec![a(f)] } else { vec![b(f), a(f)] }).collect();
        let names = vec!["a".to_string(), "b".to_string()];
        let start = Start::Clicks(vec![("a".into(), 0, 100.0, 200.0), ("b".into(), 0, 100.0, 215.0)]);
        let t = track(&frames, &names, &start, &o).unwrap();
        for f in 0..20 {
            let Some(sa) = t[0].samples[f] else { panic!("frame {f}: a missing; b {:?}", t[1].samples[f]) };
            assert!((sa.v - 200.0).abs() < 1e-9, "frame {f}: a at {sa:?}");
            match t[1].samples[f] {
                Some(sb) => assert!(!(8..11).contains(&f) && (sb.v - 215.0).abs() < 1e-9),
                None => assert!((8..11).contains(&f), "frame {f}: b missing"),
            }
        }
    }

    #[test]
    fn a_lamp_is_static() {
        let frames: Vec<Vec<Detection>> =
            (0..30).map(|f| vec![det(50.0, 50.0), det(100.0 + f as f64 * 5.0, 80.0)]).collect();
        let spots = static_spots(&frames, 0.5);
        assert_eq!(spots.len(), 1);
        assert!((spots[0][0] - 50.0).abs() < 1e-9);
        let left = without_static(&frames, &spots);
        assert!(left.iter().all(|d| d.len() == 1 && d[0].v == 80.0));
    }
}
