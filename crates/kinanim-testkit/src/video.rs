//! Side-view videos of the built-in throws with pixel-exact truth, for testing the tracker
//! against the world rather than against itself.
//!
//! The scene: a grey wall with a gradient and faint vertical texture, a floor, the thrower's
//! dark body (trunk, legs, head, the arm's segments as capsules) behind five white markers of
//! 3–8 px radius (the arm passing in front of the hip's; each drawn by exact coverage, 8 × 8 samples per pixel, a little shaded toward
//! its rim, and smeared over a 2 ms exposure), the orange ball (in the hand touching the finger's
//! marker, rolling onto the fingertip 0.3–0.1 s before release and so covering it, then in
//! flight), a static bright lamp on the wall, then optical blur (a Gaussian of σ 0.7 px),
//! sensor noise (Gaussian, σ 2 of 255 per channel, seeded), and H.264 (libx264, yuv420p, CRF
//! as asked) through ffmpeg. The finger's marker can also be hidden behind the body's hand for
//! a few frames.
//!
//! The truth: every marker's and the ball's centre per frame in pixels (u right, v down, the
//! top-left pixel's centre at 0, 0), `None` where it is hidden, and the camera (pixels per
//! metre and the lab origin's pixel). None of this shares code with kinanim-video.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Transform};

/// How the video is made.
#[derive(Clone, Debug, PartialEq)]
pub struct VideoSpec {
    pub width: u32,
    pub height: u32,
    pub px_per_m: f64,
    /// The pixel of the lab origin (the throwing line on the floor).
    pub origin_px: [f64; 2],
    /// A camera not square to the plane of motion: the homography from lab (x, y, 1) to image
    /// (u, v, w), pixels `(u / w, v / w)`, in place of the scale and origin (which still size
    /// the drawing: the markers, the body, the ball).
    pub image_from_lab: Option<[[f64; 3]; 3]>,
    /// The markers' radii, hip to finger, pixels.
    pub marker_radius_px: [f64; 5],
    pub noise_sd: f64,
    pub blur_sigma_px: f64,
    pub crf: u32,
    /// Frames (0-based) where the body's hand hides the finger's marker.
    pub finger_hidden: std::ops::Range<usize>,
    /// A static lamp's pixel and radius.
    pub lamp_px: Option<([f64; 2], f64)>,
    pub seed: u64,
}

impl Default for VideoSpec {
    fn default() -> Self {
        VideoSpec {
            width: 1280,
            height: 720,
            px_per_m: 200.0,
            origin_px: [200.0, 640.0],
            image_from_lab: None,
            marker_radius_px: [7.0, 6.0, 5.0, 4.0, 3.0],
            noise_sd: 2.0,
            blur_sigma_px: 0.7,
            crf: 18,
            finger_hidden: 20..23,
            lamp_px: Some(([1150.0, 110.0], 5.0)),
            seed: 1,
        }
    }
}

/// What was drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct VideoTruth {
    pub names: Vec<String>,
    /// Per marker (hip … finger), per frame: its centre at mid-exposure, pixels; `None` where
    /// any of it is covered (by the arm, the ball or the hand).
    pub markers_px: Vec<Vec<Option<[f64; 2]>>>,
    /// Per marker, per frame: the share of it in view (0 hidden, 1 whole).
    pub visible: Vec<Vec<f64>>,
    pub ball_px: Vec<Option<[f64; 2]>>,
    pub lamp_px: Option<[f64; 2]>,
    pub rate_hz: f64,
    pub px_per_m: f64,
    pub origin_px: [f64; 2],
}

const EXPOSURE_S: f64 = 0.002;
const BALL_RADIUS_M: f64 = 0.035;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        // SplitMix64.
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.next().max(1e-300), self.next());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// A point of the throw at time `t` (seconds from frame 0), linearly between its samples.
fn at(track: &[[f64; 3]], rate: f64, t: f64) -> Option<[f64; 2]> {
    let x = t * rate;
    let i = x.floor().max(0.0) as usize;
    let f = x - i as f64;
    let a = track.get(i)?;
    let b = track.get(i + 1).unwrap_or(a);
    if !(a[0].is_finite() && b[0].is_finite()) {
        return a[0].is_finite().then_some([a[0], a[1]]);
    }
    Some([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])])
}

/// A throw's motion in lab metres (x toward the target, y up), sampled at the video's frames:
/// the five markers hip … finger and the ball (NaN where out of the picture), and the release.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrowMotion {
    pub rate_hz: f64,
    /// hip, shoulder, elbow, wrist, finger: per frame.
    pub chain_m: [Vec<[f64; 3]>; 5],
    pub ball_m: Vec<[f64; 3]>,
    /// The last frame with the ball in hand (0-based) and the instant it leaves, seconds.
    pub release_frame: usize,
    pub release_time_s: f64,
}

/// Writes the throw as an H.264 MP4 at `path` and returns what it drew. The motion should be
/// noiseless: its samples are the truth.
pub fn write_throw_video(
    motion: &ThrowMotion,
    spec: &VideoSpec,
    path: &Path,
    ffmpeg: &Path,
) -> Result<VideoTruth, String> {
    let rate = motion.rate_hz;
    let n = motion.ball_m.len();
    if motion.chain_m.iter().any(|c| c.len() != n) {
        return Err("every marker needs as many frames as the ball".into());
    }
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    let chain: &[Vec<[f64; 3]>] = &motion.chain_m;
    let ball = &motion.ball_m;
    let release_frame = motion.release_frame;
    let t_release = motion.release_time_s;
    let s = spec.px_per_m;
    let px = |p: [f64; 2]| match spec.image_from_lab {
        None => [spec.origin_px[0] + s * p[0], spec.origin_px[1] - s * p[1]],
        Some(h) => {
            let [u, v, w] = h.map(|r| r[0] * p[0] + r[1] * p[1] + r[2]);
            [u / w, v / w]
        }
    };
    let ball_r = BALL_RADIUS_M * s;

    let mut child = Command::new(ffmpeg)
        .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s"])
        .arg(format!("{}x{}", spec.width, spec.height))
        .args(["-r", &format!("{rate}"), "-i", "-", "-c:v", "libx264", "-preset", "veryfast", "-crf"])
        .arg(spec.crf.to_string())
        .args(["-pix_fmt", "yuv420p"])
        .arg(path)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("ffmpeg: {e}"))?;
    let mut stdin = child.stdin.take().ok_or("no stdin")?;
    let mut rng = Rng(spec.seed ^ 0x5eed);
    let mut truth = VideoTruth {
        names: names.iter().map(|s| s.to_string()).collect(),
        markers_px: vec![vec![None; n]; 5],
        visible: vec![vec![0.0; n]; 5],
        ball_px: vec![None; n],
        lamp_px: spec.lamp_px.map(|l| l.0),
        rate_hz: rate,
        px_per_m: s,
        origin_px: spec.origin_px,
    };
    let (w, h) = (spec.width as usize, spec.height as usize);
    let background = background(spec)?;
    for f in 0..n {
        let t = f as f64 / rate;
        let mut pm = background.clone();
        let joints: Vec<[f64; 2]> = chain.iter().map(|c| [c[f][0], c[f][1]]).collect();
        // Back to front: legs, trunk and head; the hip's marker; the arm, which passes in front
        // of the hip; the shoulder's (on top of the shoulder) and the arm's markers; the ball;
        // the lamp.
        draw_trunk(&mut pm, &joints, &px, s);
        let mut img: Vec<f64> =
            pm.data().chunks_exact(4).flat_map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]).collect();
        let arm = arm_capsules(&joints, &px, s);
        let mut centres: Vec<Option<([f64; 2], Vec<[f64; 2]>)>> = Vec::new();
        for c in chain {
            let instants: Vec<[f64; 2]> =
                (0..5).filter_map(|q| at(c, rate, t + EXPOSURE_S * (q as f64 / 4.0 - 0.5)).map(px)).collect();
            centres.push((instants.len() == 5).then(|| {
                let m = [
                    instants.iter().map(|p| p[0]).sum::<f64>() / 5.0,
                    instants.iter().map(|p| p[1]).sum::<f64>() / 5.0,
                ];
                (m, instants)
            }));
        }
        let draw_marker = |img: &mut Vec<f64>, k: usize| {
            if let Some((_, instants)) = &centres[k] {
                if !(k == 4 && spec.finger_hidden.contains(&f)) {
                    disk(img, w, h, instants, spec.marker_radius_px[k], [246.0, 246.0, 244.0], [226.0, 226.0, 222.0]);
                }
            }
        };
        draw_marker(&mut img, 0);
        let mut layer = Pixmap::new(spec.width, spec.height).ok_or("frame size")?;
        draw_arm(&mut layer, &arm);
        composite(&mut img, &layer);
        for k in 1..5 {
            draw_marker(&mut img, k);
        }
        // The ball: in the hand beside the finger's marker, rolling onto it before release;
        // then in flight.
        let finger = px([chain[4][f][0], chain[4][f][1]]);
        let ball_at = if f <= release_frame {
            let wrist = px([chain[3][f][0], chain[3][f][1]]);
            let d = [finger[0] - wrist[0], finger[1] - wrist[1]];
            let l = d[0].hypot(d[1]).max(1e-9);
            // Below the hand (perpendicular, toward +v), touching the marker; the ball rolls
            // onto the fingertip between 0.3 s and 0.1 s before release and leaves from there
            // with the fingertip's velocity (the throw's truth).
            let mut nrm = [-d[1] / l, d[0] / l];
            if nrm[1] < 0.0 {
                nrm = [-nrm[0], -nrm[1]];
            }
            let gap = ball_r + spec.marker_radius_px[4] + 1.0;
            let fade = ((t_release - t - 0.1) / 0.2).clamp(0.0, 1.0);
            Some([finger[0] + nrm[0] * gap * fade, finger[1] + nrm[1] * gap * fade])
        } else {
            at(ball, rate, t).map(px)
        };
        let ball_in_view = ball_at
            .filter(|b| b[0] > -ball_r && b[0] < w as f64 + ball_r && b[1] > -ball_r && b[1] < h as f64 + ball_r);
        if let Some(b) = ball_in_view {
            disk(&mut img, w, h, &[b], ball_r, [250.0, 128.0, 20.0], [220.0, 105.0, 10.0]);
            truth.ball_px[f] = Some(b);
        }
        // What of each marker is in view: the arm covers the hip's, the ball any, the hand the
        // finger's in its hidden frames.
        for (k, c) in centres.iter().enumerate() {
            let Some((m, _)) = c else { continue };
            let r = spec.marker_radius_px[k];
            let hidden_by_hand = k == 4 && spec.finger_hidden.contains(&f);
            let (mut seen, mut all) = (0usize, 0usize);
            for j in 0..24 {
                for i in 0..24 {
                    let p = [m[0] + r * ((i as f64 + 0.5) / 12.0 - 1.0), m[1] + r * ((j as f64 + 0.5) / 12.0 - 1.0)];
                    if (p[0] - m[0]).hypot(p[1] - m[1]) > r {
                        continue;
                    }
                    all += 1;
                    let by_arm = k == 0 && arm.iter().any(|(a, b, cr)| segment_distance(p, *a, *b) <= *cr);
                    let by_ball = ball_in_view.is_some_and(|b| (p[0] - b[0]).hypot(p[1] - b[1]) <= ball_r);
                    if !(by_arm || by_ball || hidden_by_hand) {
                        seen += 1;
                    }
                }
            }
            let share = seen as f64 / all.max(1) as f64;
            truth.visible[k][f] = share;
            truth.markers_px[k][f] = (share >= 1.0).then_some(*m);
        }
        if let Some((l, r)) = spec.lamp_px {
            disk(&mut img, w, h, &[l], r, [255.0, 255.0, 250.0], [250.0, 250.0, 240.0]);
        }
        blur(&mut img, w, h, spec.blur_sigma_px);
        let bytes: Vec<u8> =
            img.iter().map(|v| (v + spec.noise_sd * rng.normal()).round().clamp(0.0, 255.0) as u8).collect();
        if stdin.write_all(&bytes).is_err() {
            break;
        }
    }
    drop(stdin);
    let out = child.wait_with_output().map_err(|e| format!("ffmpeg: {e}"))?;
    if !out.status.success() {
        return Err(format!("ffmpeg failed: {}", String::from_utf8_lossy(&out.stderr)));
    }
    Ok(truth)
}

fn paint(rgb: [u8; 3]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
    p.anti_alias = true;
    p
}

fn background(spec: &VideoSpec) -> Result<Pixmap, String> {
    let (w, h) = (spec.width, spec.height);
    let mut pm = Pixmap::new(w, h).ok_or_else(|| format!("a frame of {w} × {h}"))?;
    let floor_v = spec.origin_px[1];
    for y in 0..h {
        for x in 0..w {
            let (r, g, b) = if (y as f64) < floor_v {
                // The wall: lighter at the top, faint vertical stripes.
                let base = 150.0 - 25.0 * y as f64 / floor_v + 4.0 * ((x as f64) * 0.05).sin();
                (base, base + 2.0, base + 8.0)
            } else {
                (95.0, 82.0, 70.0)
            };
            let i = (y * w + x) as usize * 4;
            let d = pm.data_mut();
            d[i] = r as u8;
            d[i + 1] = g as u8;
            d[i + 2] = b as u8;
            d[i + 3] = 255;
        }
    }
    Ok(pm)
}

const CLOTH: [u8; 3] = [52, 56, 70];
const SKIN: [u8; 3] = [176, 130, 105];

fn capsule(pm: &mut Pixmap, a: [f64; 2], b: [f64; 2], r_px: f64, rgb: [u8; 3]) {
    let mut pb = PathBuilder::new();
    // tiny-skia's pixel (i, j) spans [i, i + 1]: our pixel centres sit at + 0.5.
    pb.move_to((a[0] + 0.5) as f32, (a[1] + 0.5) as f32);
    pb.line_to((b[0] + 0.5) as f32, (b[1] + 0.5) as f32);
    if let Some(path) = pb.finish() {
        let st =
            tiny_skia::Stroke { width: (2.0 * r_px) as f32, line_cap: tiny_skia::LineCap::Round, ..Default::default() };
        pm.stroke_path(&path, &paint(rgb), &st, Transform::identity(), None);
    }
}

/// The body behind every marker: legs to the floor, the trunk, the head.
fn draw_trunk(pm: &mut Pixmap, joints: &[[f64; 2]], px: &dyn Fn([f64; 2]) -> [f64; 2], s: f64) {
    let hip = joints[0];
    capsule(pm, px(hip), px([hip[0] - 0.08, 0.05]), 0.075 * s, [45, 48, 60]);
    capsule(pm, px(hip), px([hip[0] + 0.1, 0.05]), 0.075 * s, CLOTH);
    capsule(pm, px(joints[0]), px(joints[1]), 0.12 * s, CLOTH);
    // The head above the shoulder, along the trunk.
    let d = [joints[1][0] - joints[0][0], joints[1][1] - joints[0][1]];
    let l = d[0].hypot(d[1]).max(1e-9);
    let c = px([joints[1][0] + d[0] / l * 0.24, joints[1][1] + d[1] / l * 0.24]);
    if let Some(circle) = PathBuilder::from_circle((c[0] + 0.5) as f32, (c[1] + 0.5) as f32, (0.1 * s) as f32) {
        pm.fill_path(&circle, &paint(SKIN), FillRule::Winding, Transform::identity(), None);
    }
}

/// The arm's segments in pixels with their radii: upper arm (sleeve), forearm, hand.
fn arm_capsules(joints: &[[f64; 2]], px: &dyn Fn([f64; 2]) -> [f64; 2], s: f64) -> Vec<([f64; 2], [f64; 2], f64)> {
    [(1, 2, 0.05), (2, 3, 0.04), (3, 4, 0.03)].iter().map(|&(a, b, r)| (px(joints[a]), px(joints[b]), r * s)).collect()
}

fn draw_arm(layer: &mut Pixmap, arm: &[([f64; 2], [f64; 2], f64)]) {
    for (k, (a, b, r)) in arm.iter().enumerate() {
        capsule(layer, *a, *b, *r, if k == 0 { CLOTH } else { SKIN });
    }
}

/// `layer` (premultiplied RGBA) over the image.
fn composite(img: &mut [f64], layer: &Pixmap) {
    for (px, q) in img.chunks_exact_mut(3).zip(layer.data().chunks_exact(4)) {
        let a = q[3] as f64 / 255.0;
        if a > 0.0 {
            for c in 0..3 {
                px[c] = px[c] * (1.0 - a) + q[c] as f64;
            }
        }
    }
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// Adds a disk of radius `r` swept through `instants` (the exposure), by exact coverage (8 × 8
/// samples per pixel), shaded from `centre` colour to `rim` colour.
fn disk(img: &mut [f64], w: usize, h: usize, instants: &[[f64; 2]], r: f64, centre: [f64; 3], rim: [f64; 3]) {
    let (mut u0, mut u1, mut v0, mut v1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in instants {
        u0 = u0.min(p[0] - r - 1.0);
        u1 = u1.max(p[0] + r + 1.0);
        v0 = v0.min(p[1] - r - 1.0);
        v1 = v1.max(p[1] + r + 1.0);
    }
    let (xa, xb) = (u0.floor().max(0.0) as usize, (u1.ceil().max(0.0) as usize).min(w.saturating_sub(1)));
    let (ya, yb) = (v0.floor().max(0.0) as usize, (v1.ceil().max(0.0) as usize).min(h.saturating_sub(1)));
    let k = instants.len() as f64;
    for y in ya..=yb {
        for x in xa..=xb {
            let (mut cover, mut col) = (0.0, [0.0; 3]);
            for j in 0..8 {
                for i in 0..8 {
                    let su = x as f64 - 0.5 + (i as f64 + 0.5) / 8.0;
                    let sv = y as f64 - 0.5 + (j as f64 + 0.5) / 8.0;
                    for p in instants {
                        let d = (su - p[0]).hypot(sv - p[1]);
                        if d <= r {
                            let a = d / r;
                            cover += 1.0 / (64.0 * k);
                            for c in 0..3 {
                                col[c] += (centre[c] + (rim[c] - centre[c]) * a * a) / (64.0 * k);
                            }
                        }
                    }
                }
            }
            if cover > 0.0 {
                let i = (y * w + x) * 3;
                for c in 0..3 {
                    img[i + c] = img[i + c] * (1.0 - cover) + col[c];
                }
            }
        }
    }
}

/// A separable Gaussian blur of σ pixels (kernel to ±3σ), edges clamped.
fn blur(img: &mut [f64], w: usize, h: usize, sigma: f64) {
    if sigma <= 0.0 {
        return;
    }
    let rad = (3.0 * sigma).ceil() as i64;
    let mut k: Vec<f64> = (-rad..=rad).map(|d| (-(d * d) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f64 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    // Along rows (a step of one pixel), then along columns (a step of a row).
    let pass = |src: &[f64], dst: &mut [f64], len: usize, step: usize, other: usize, other_step: usize| {
        for o in 0..other {
            for i in 0..len {
                for c in 0..3 {
                    let mut acc = 0.0;
                    for (j, kv) in k.iter().enumerate() {
                        let ii = (i as i64 + j as i64 - rad).clamp(0, len as i64 - 1) as usize;
                        acc += kv * src[(o * other_step + ii * step) * 3 + c];
                    }
                    dst[(o * other_step + i * step) * 3 + c] = acc;
                }
            }
        }
    };
    let mut tmp = vec![0.0; img.len()];
    pass(img, &mut tmp, w, 1, h, w);
    pass(&tmp, img, h, w, w, 1);
}
