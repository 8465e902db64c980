//! Release and ball flight, the paper's §3.2 done so a biomechanist can trust it.
//!
//! Positions are planar (the picture plane: x toward the target, y up, metres); frames are
//! indexed from 0 at the trial's rate. The release frame R is the last frame with the ball in
//! hand; the release state is taken at R's time.

pub mod release;

/// Standard gravity used for every ballistic prediction, m/s².
pub const G_M_PER_S2: f64 = 9.81;

/// A fitted g more than this fraction away from 9.81 m/s² gets a warning.
pub const GRAVITY_TOLERANCE: f64 = 0.10;

/// A position and velocity in the picture plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReleaseState {
    pub position_m: [f64; 2],
    pub velocity_m_per_s: [f64; 2],
}

impl ReleaseState {
    pub fn speed_m_per_s(&self) -> f64 {
        self.velocity_m_per_s[0].hypot(self.velocity_m_per_s[1])
    }
    /// Angle above the horizontal (toward +x), radians: `atan2(v_y, v_x)`.
    pub fn angle_rad(&self) -> f64 {
        self.velocity_m_per_s[1].atan2(self.velocity_m_per_s[0])
    }
    /// The state of a ball thrown with `speed` at `angle` from `position`.
    pub fn from_polar(position_m: [f64; 2], speed_m_per_s: f64, angle_rad: f64) -> ReleaseState {
        ReleaseState {
            position_m,
            velocity_m_per_s: [speed_m_per_s * angle_rad.cos(), speed_m_per_s * angle_rad.sin()],
        }
    }
    /// Where a projectile from this state is `t_s` later.
    pub fn position_after(&self, t_s: f64, g_m_per_s2: f64) -> [f64; 2] {
        let [x, y] = self.position_m;
        let [vx, vy] = self.velocity_m_per_s;
        [x + vx * t_s, y + vy * t_s - 0.5 * g_m_per_s2 * t_s * t_s]
    }
}

/// Gravity in a projectile fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gravity {
    Fixed(f64),
    Free,
}

impl std::str::FromStr for Gravity {
    type Err = String;
    /// `fixed` (9.81 m/s², [`G_M_PER_S2`]) or `free`.
    fn from_str(s: &str) -> Result<Gravity, String> {
        match s.to_ascii_lowercase().as_str() {
            "fixed" => Ok(Gravity::Fixed(G_M_PER_S2)),
            "free" => Ok(Gravity::Free),
            _ => Err(format!("{s:?}: expected fixed or free")),
        }
    }
}

/// A least-squares projectile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProjectileFit {
    /// Position and velocity at the reference time.
    pub state: ReleaseState,
    pub g_m_per_s2: f64,
    /// RMS of the Euclidean residuals, metres.
    pub rms_residual_m: f64,
    pub samples: usize,
}

/// Solves a small symmetric positive-definite system by Gaussian elimination with partial
/// pivoting; `None` when singular.
fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let piv = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..N {
            let f = a[row][col] / a[col][col];
            for k in col..N {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

/// Least-squares polynomial of degree `D − 1` through (τ, y); coefficients lowest first.
fn polyfit<const D: usize>(tau: &[f64], y: &[f64]) -> Option<[f64; D]> {
    let mut ata = [[0.0; D]; D];
    let mut aty = [0.0; D];
    for (&t, &v) in tau.iter().zip(y) {
        let mut p = [1.0; D];
        for k in 1..D {
            p[k] = p[k - 1] * t;
        }
        for i in 0..D {
            aty[i] += p[i] * v;
            for j in 0..D {
                ata[i][j] += p[i] * p[j];
            }
        }
    }
    solve(ata, aty)
}

/// Fits x linear and y quadratic in time (or y + ½gτ² linear, g fixed) through samples
/// `(t_s, position)`, returning the state at `t_ref_s`. Needs two samples with g fixed, three
/// with g free.
pub fn fit_projectile(samples: &[(f64, [f64; 2])], t_ref_s: f64, gravity: Gravity) -> Option<ProjectileFit> {
    let need = if gravity == Gravity::Free { 3 } else { 2 };
    if samples.len() < need {
        return None;
    }
    let tau: Vec<f64> = samples.iter().map(|s| s.0 - t_ref_s).collect();
    let xs: Vec<f64> = samples.iter().map(|s| s.1[0]).collect();
    let [x0, vx] = polyfit::<2>(&tau, &xs)?;
    let (y0, vy, g) = match gravity {
        Gravity::Fixed(g) => {
            let ys: Vec<f64> = samples.iter().zip(&tau).map(|(s, t)| s.1[1] + 0.5 * g * t * t).collect();
            let [y0, vy] = polyfit::<2>(&tau, &ys)?;
            (y0, vy, g)
        }
        Gravity::Free => {
            let ys: Vec<f64> = samples.iter().map(|s| s.1[1]).collect();
            let [y0, vy, c2] = polyfit::<3>(&tau, &ys)?;
            (y0, vy, -2.0 * c2)
        }
    };
    let state = ReleaseState { position_m: [x0, y0], velocity_m_per_s: [vx, vy] };
    let sq: f64 = samples
        .iter()
        .zip(&tau)
        .map(|(s, &t)| {
            let p = state.position_after(t, g);
            (p[0] - s.1[0]).powi(2) + (p[1] - s.1[1]).powi(2)
        })
        .sum();
    Some(ProjectileFit {
        state,
        g_m_per_s2: g,
        rms_residual_m: (sq / samples.len() as f64).sqrt(),
        samples: samples.len(),
    })
}

fn present(p: &[f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// The release frame from a tracked ball: the first frame after which the ball separates from
/// the finger and keeps separating.
///
/// Rule, robust to digitizing noise:
/// 1. The flight is the contiguous run of ball samples that holds the largest ball–finger
///    distance (which must reach 10 cm, else there is no release).
/// 2. The noise level σ and a first g come from a free projectile fit through the last third of
///    that run (at least six samples), surely in flight.
/// 3. Walking back from the end of the run, each earlier sample is predicted by a projectile
///    with that g fitted to the (up to 13) samples after it; the first that misses its
///    prediction by more than 4σ (and 1 mm) is still carried by the hand. F is the earliest
///    sample on the projectile. The walk is done twice, the second time with g fitted to the
///    whole flight the first walk found, so the rule does not depend on the units or the frame
///    rate being right (the gravity check tells those).
/// 4. At F the ball is either still at the finger (release on the frame: R = F) or already
///    separated (release between frames: R = F − 1). "At the finger" means within 4σ, and at
///    least 1 cm, of the median distance the ball kept from the finger over the five frames
///    before F.
///
/// `None` when the ball never gets 10 cm from the finger or the two are never present together.
pub fn release_from_ball(ball: &[[f64; 2]], finger: &[[f64; 2]], sample_rate_hz: f64) -> Option<usize> {
    let d: Vec<f64> = ball
        .iter()
        .zip(finger)
        .map(|(b, f)| if present(b) && present(f) { (b[0] - f[0]).hypot(b[1] - f[1]) } else { f64::NAN })
        .collect();
    let mut m = None;
    for (i, v) in d.iter().enumerate() {
        if v.is_finite() && m.is_none_or(|k: usize| *v > d[k]) {
            m = Some(i);
        }
    }
    let m = m?;
    if d[m] < 0.10 {
        return None;
    }
    // The contiguous run of ball samples around m.
    let mut start = m;
    while start > 0 && present(&ball[start - 1]) {
        start -= 1;
    }
    let mut end = m;
    while end + 1 < ball.len() && present(&ball[end + 1]) {
        end += 1;
    }
    let t = |i: usize| i as f64 / sample_rate_hz;
    let fit_over = |from: usize| {
        let samples: Vec<(f64, [f64; 2])> = (from..=end).map(|i| (t(i), ball[i])).collect();
        fit_projectile(&samples, t(end), Gravity::Free)
    };
    // The noise level and a first g, from the last third of the run (surely in flight); a
    // short run (a side camera that sees five frames of flight) gives its last four samples and
    // g held at 9.81 m/s², since a free g over samples partly in hand is no g at all.
    let run = end - start + 1;
    // Surely in flight: the last third of the run (at least six samples) where the trailing
    // samples clearly away from the finger (a third of the greatest separation, at least 5 cm)
    // are that many; else, a short flight, just those (at least three).
    let away = (start..=end).rev().take_while(|&i| d[i].is_finite() && d[i] >= (0.3 * d[m]).max(0.05)).count();
    let tail = if away >= MIN_SAMPLES_FOR_FREE_G { run.min((run / 3).max(6)) } else { away.max(3).min(run) };
    let tail_fit = if tail >= MIN_SAMPLES_FOR_FREE_G {
        fit_over(end + 1 - tail)
    } else {
        let samples: Vec<(f64, [f64; 2])> = (end + 1 - tail..=end).map(|i| (t(i), ball[i])).collect();
        fit_projectile(&samples, t(end), Gravity::Fixed(G_M_PER_S2))
    };
    let noise = tail_fit.map_or(0.0, |f| f.rms_residual_m);
    let threshold = (4.0 * noise).max(0.001);
    let plausible = |g: f64| if g.is_finite() && g > 0.0 { g } else { G_M_PER_S2 };
    let walk = |g: f64| {
        let mut first = end.saturating_sub(3).max(start);
        while first > start {
            let later: Vec<(f64, [f64; 2])> = (first..=end.min(first + 12)).map(|i| (t(i), ball[i])).collect();
            let Some(fit) = fit_projectile(&later, t(first - 1), Gravity::Fixed(g)) else { break };
            let p = fit.state.position_m;
            let q = ball[first - 1];
            if (p[0] - q[0]).hypot(p[1] - q[1]) > threshold {
                break;
            }
            first -= 1;
        }
        first
    };
    // Two passes: g from the tail, then g from the whole flight the first pass found.
    let first_pass = walk(plausible(tail_fit.map_or(G_M_PER_S2, |f| f.g_m_per_s2)));
    let g_flight =
        if end + 1 - first_pass >= MIN_SAMPLES_FOR_FREE_G { fit_over(first_pass).map(|f| f.g_m_per_s2) } else { None };
    let first = match g_flight {
        Some(g) => walk(plausible(g)),
        None => first_pass,
    };
    // In hand before F: the typical ball–finger distance there.
    let before: Vec<f64> = (first.saturating_sub(5)..first).map(|i| d[i]).filter(|v| v.is_finite()).collect();
    let carried = if before.is_empty() {
        0.0
    } else {
        let mut b = before.clone();
        b.sort_by(f64::total_cmp);
        b[b.len() / 2]
    };
    let at_finger = d[first].is_finite() && d[first] - carried <= threshold.max(0.01);
    Some(if at_finger || first == 0 { first } else { first - 1 })
}

/// The release frame from the finger's kinematics alone: the frame of the finger's greatest
/// speed. An underhand throw releases the ball near the bottom of the arc, where the swing is
/// fastest; the synthetic session measures how close this lands (see the tests and README).
pub fn release_from_finger(finger_velocity: &[[f64; 2]]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, v) in finger_velocity.iter().enumerate() {
        if present(v) {
            let s = v[0].hypot(v[1]);
            if best.is_none_or(|(_, b)| s > b) {
                best = Some((i, s));
            }
        }
    }
    best.map(|b| b.0)
}

/// The paper's eqs. (4)–(5), corrected: the mean of the velocities over frames R→R+1 and
/// R+2→R+3, differences times the frame rate, plus g·t at the intervals' midpoints
/// (t₁ = 0.5/fs, t₃ = 2.5/fs) to undo gravity's slowing. Exact for a noiseless projectile
/// released at frame R. Position: the sample at R.
pub fn paper_estimate(positions: &[[f64; 2]], r: usize, sample_rate_hz: f64, g_m_per_s2: f64) -> Option<ReleaseState> {
    let p = |k: usize| positions.get(r + k).copied().filter(present);
    let (p0, p1, p2, p3) = (p(0)?, p(1)?, p(2)?, p(3)?);
    let fs = sample_rate_hz;
    let (t1, t3) = (0.5 / fs, 2.5 / fs);
    let vx = ((p1[0] - p0[0]) * fs + (p3[0] - p2[0]) * fs) / 2.0;
    let vy = ((p1[1] - p0[1]) * fs + g_m_per_s2 * t1 + (p3[1] - p2[1]) * fs + g_m_per_s2 * t3) / 2.0;
    Some(ReleaseState { position_m: p0, velocity_m_per_s: [vx, vy] })
}

/// A least-squares projectile through the present samples of frames R..=R+K, state at R.
pub fn fit_estimate(
    positions: &[[f64; 2]],
    r: usize,
    k: usize,
    sample_rate_hz: f64,
    gravity: Gravity,
) -> Option<ProjectileFit> {
    let end = r.saturating_add(k).saturating_add(1).min(positions.len());
    let samples: Vec<(f64, [f64; 2])> =
        (r..end).filter(|&i| present(&positions[i])).map(|i| ((i - r) as f64 / sample_rate_hz, positions[i])).collect();
    fit_projectile(&samples, 0.0, gravity)
}

/// The finger's central-difference velocity at R (one-sided at a run's end), position at R.
pub fn finger_estimate(finger: &[[f64; 2]], r: usize, sample_rate_hz: f64) -> Option<ReleaseState> {
    let p0 = finger.get(r).copied().filter(present)?;
    let prev = r.checked_sub(1).and_then(|i| finger.get(i)).copied().filter(present);
    let next = finger.get(r + 1).copied().filter(present);
    let fs = sample_rate_hz;
    let v = match (prev, next) {
        (Some(a), Some(b)) => [(b[0] - a[0]) * fs / 2.0, (b[1] - a[1]) * fs / 2.0],
        (None, Some(b)) => [(b[0] - p0[0]) * fs, (b[1] - p0[1]) * fs],
        (Some(a), None) => [(p0[0] - a[0]) * fs, (p0[1] - a[1]) * fs],
        (None, None) => return None,
    };
    Some(ReleaseState { position_m: p0, velocity_m_per_s: v })
}

/// The target's plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TargetPlane {
    /// A wall at x = target x: the miss is vertical (arrival height − target height).
    #[default]
    Vertical,
    /// A floor (or table) at y = target y: the miss is horizontal (landing x − target x).
    Horizontal,
}

impl std::str::FromStr for TargetPlane {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "vertical" | "wall" => Ok(TargetPlane::Vertical),
            "horizontal" | "floor" => Ok(TargetPlane::Horizontal),
            _ => Err(format!("target plane {s:?}: expected vertical or horizontal")),
        }
    }
}

/// Where the ball is aimed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub x_m: f64,
    pub y_m: f64,
    pub plane: TargetPlane,
}

impl Default for Target {
    /// The synthetic session's wall target: plane x = 5 m, centre 1 m high.
    fn default() -> Self {
        Target { x_m: 5.0, y_m: 1.0, plane: TargetPlane::Vertical }
    }
}

/// Where the flight meets the target's plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Signed miss, metres (positive: above the centre on a wall, beyond it on a floor).
    pub miss_m: f64,
    pub flight_time_s: f64,
    pub crossing_m: [f64; 2],
}

/// The projectile from `release` to the target's plane; `None` when it never gets there.
pub fn outcome(release: &ReleaseState, target: &Target, g_m_per_s2: f64) -> Option<Outcome> {
    let [x0, y0] = release.position_m;
    let [vx, vy] = release.velocity_m_per_s;
    let t = match target.plane {
        TargetPlane::Vertical => {
            if vx <= 0.0 || x0 > target.x_m {
                return None;
            }
            (target.x_m - x0) / vx
        }
        TargetPlane::Horizontal => {
            // y0 + vy t − g t²/2 = y_target, the later (descending) root.
            let (a, b, c) = (0.5 * g_m_per_s2, -vy, target.y_m - y0);
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 || a <= 0.0 {
                return None;
            }
            let t = (-b + disc.sqrt()) / (2.0 * a);
            if t <= 0.0 {
                return None;
            }
            t
        }
    };
    let p = release.position_after(t, g_m_per_s2);
    let miss_m = match target.plane {
        TargetPlane::Vertical => p[1] - target.y_m,
        TargetPlane::Horizontal => p[0] - target.x_m,
    };
    Some(Outcome { miss_m, flight_time_s: t, crossing_m: p })
}

/// A free-g fit of the tracked flight.
#[derive(Clone, Debug, PartialEq)]
pub struct GravityCheck {
    pub g_fit_m_per_s2: f64,
    pub samples: usize,
    /// Set when the fitted g is more than 10 % from 9.81 m/s².
    pub warning: Option<String>,
}

/// Fits g freely to the ball's contiguous flight after the release frame (frames R+1 on, up to
/// the first missing sample); needs four samples. A g far from 9.81 m/s² means a wrong scale,
/// a wrong frame rate or slow-motion video.
pub fn gravity_check(ball: &[[f64; 2]], r: usize, sample_rate_hz: f64) -> Option<GravityCheck> {
    let samples: Vec<(f64, [f64; 2])> = (r + 1..ball.len())
        .take_while(|&i| present(&ball[i]))
        .map(|i| ((i - r) as f64 / sample_rate_hz, ball[i]))
        .collect();
    if samples.len() < 4 {
        return None;
    }
    let fit = fit_projectile(&samples, 0.0, Gravity::Free)?;
    let g = fit.g_m_per_s2;
    let warning = ((g - G_M_PER_S2).abs() > GRAVITY_TOLERANCE * G_M_PER_S2).then(|| {
        format!(
            "the ball's flight implies g = {g:.3} m/s², more than {:.0} % from 9.81: check the units (--units), the frame rate (--rate-hz) or slow-motion video",
            GRAVITY_TOLERANCE * 100.0
        )
    });
    Some(GravityCheck { g_fit_m_per_s2: g, samples: samples.len(), warning })
}

#[cfg(test)]
mod tests;

/// Where the ball leaves the hand between two frames, and its state there.
#[derive(Clone, Debug, PartialEq)]
pub struct ReleaseInstant {
    /// The instant, seconds from the trial's first sample (index 0).
    pub time_s: f64,
    /// The last frame with the ball in hand: the frame at or before the instant.
    pub frame: usize,
    /// The ball's fitted flight, its state at the instant.
    pub fit: ProjectileFit,
    /// The ball as the hand carries it at the instant (the chain's path between the frames and
    /// the ball's offset from the finger): the `finger` estimator's state.
    pub carried: Option<ReleaseState>,
}

/// Flight samples below which g is held at 9.81 m/s² even when asked free: too short a flight
/// does not fit a g worth having.
pub const MIN_SAMPLES_FOR_FREE_G: usize = 8;

/// The Lagrange node sets tried around frame r, in order: cubic through r − 1 … r + 2, then
/// quadratics, then the line through r and r + 1 — the first whose samples all exist.
const NODE_SETS: [&[isize]; 4] = [&[-1, 0, 1, 2], &[-1, 0, 1], &[0, 1, 2], &[0, 1]];

/// A quantity's values at the nodes around frame r (see [`NODE_SETS`]), found once and then
/// evaluated at any fraction u between r and r + 1.
struct Nodes<T> {
    ks: &'static [isize],
    vals: Vec<T>,
}

impl<T: Copy> Nodes<T> {
    /// The first node set whose values `at(k)` (frame r + k) all exist.
    fn find(at: impl Fn(isize) -> Option<T>) -> Option<Nodes<T>> {
        NODE_SETS.into_iter().find_map(|ks| {
            let vals: Option<Vec<T>> = ks.iter().map(|&k| at(k)).collect();
            vals.map(|vals| Nodes { ks, vals })
        })
    }

    /// The Lagrange weights at u and their derivatives, node by node.
    fn weights(&self, u: f64) -> impl Iterator<Item = (f64, f64, T)> + '_ {
        let ks = self.ks;
        ks.iter().zip(&self.vals).enumerate().map(move |(j, (&kj, &v))| {
            let xj = kj as f64;
            let (mut w, mut dw) = (1.0, 0.0);
            for (m, &km) in ks.iter().enumerate() {
                if m != j {
                    let xm = km as f64;
                    // d/du of the product: sum over factors of the others' product.
                    dw = dw * (u - xm) / (xj - xm) + w / (xj - xm);
                    w *= (u - xm) / (xj - xm);
                }
            }
            (w, dw, v)
        })
    }
}

impl Nodes<f64> {
    /// The value at u and its rate per second.
    fn at(&self, u: f64, fs: f64) -> (f64, f64) {
        let (mut p, mut d) = (0.0, 0.0);
        for (w, dw, v) in self.weights(u) {
            p += w * v;
            d += dw * v * fs;
        }
        (p, d)
    }
}

impl Nodes<[f64; 2]> {
    /// A track's nodes around frame r (present samples only).
    fn of_track(track: &[[f64; 2]], r: usize) -> Option<Nodes<[f64; 2]>> {
        Nodes::find(|k| {
            let i = usize::try_from(r as isize + k).ok()?;
            track.get(i).copied().filter(present)
        })
    }

    /// The point at u and its velocity per second.
    fn at(&self, u: f64, fs: f64) -> ([f64; 2], [f64; 2]) {
        let (mut p, mut d) = ([0.0; 2], [0.0; 2]);
        for (w, dw, v) in self.weights(u) {
            for a in 0..2 {
                p[a] += w * v[a];
                d[a] += dw * v[a] * fs;
            }
        }
        (p, d)
    }
}

/// The chain's last marker between frames r and r + 1, rebuilt from the root's position and
/// each segment's angle and length, each interpolated in time: a turning arm is smooth in its
/// angles, not in its end point's coordinates (a 0.75 m arm at 9 rad/s moves 3 cm off a straight
/// line in one frame at 30 Hz). The nodes are found once for frame r ([`ChainPath::new`]), then
/// evaluated at any u ([`ChainPath::at`]).
struct ChainPath {
    root: Nodes<[f64; 2]>,
    /// Per segment: its angle (unwrapped about frame r's) and its length.
    segments: Vec<(Nodes<f64>, Nodes<f64>)>,
}

impl ChainPath {
    fn new(chain: &[Vec<[f64; 2]>], r: usize) -> Option<ChainPath> {
        let root = Nodes::of_track(chain.first()?, r)?;
        let mut segments = Vec::with_capacity(chain.len().saturating_sub(1));
        for w in chain.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let vec_at = |k: isize| -> Option<[f64; 2]> {
                let i = usize::try_from(r as isize + k).ok()?;
                let (pa, pb) = (a.get(i).copied().filter(present)?, b.get(i).copied().filter(present)?);
                Some([pb[0] - pa[0], pb[1] - pa[1]])
            };
            let base = vec_at(0)?;
            let base_angle = base[1].atan2(base[0]);
            let ang = Nodes::find(|k| {
                let d = vec_at(k)?;
                let raw = d[1].atan2(d[0]) - base_angle;
                Some(base_angle + raw - std::f64::consts::TAU * (raw / std::f64::consts::TAU).round())
            })?;
            let len = Nodes::find(|k| vec_at(k).map(|d| (d[0] * d[0] + d[1] * d[1]).sqrt()))?;
            segments.push((ang, len));
        }
        Some(ChainPath { root, segments })
    }

    /// The point, its velocity, and the last segment's angle and angular rate at u.
    fn at(&self, u: f64, fs: f64) -> ([f64; 2], [f64; 2], f64, f64) {
        let (mut p, mut v) = self.root.at(u, fs);
        let (mut angle, mut rate) = (0.0, 0.0);
        for (ang, len) in &self.segments {
            let (psi, psi_rate) = ang.at(u, fs);
            let (l, l_rate) = len.at(u, fs);
            let (sn, cs) = psi.sin_cos();
            p = [p[0] + l * cs, p[1] + l * sn];
            v = [v[0] + l_rate * cs - l * psi_rate * sn, v[1] + l_rate * sn + l * psi_rate * cs];
            angle = psi;
            rate = psi_rate;
        }
        (p, v, angle, rate)
    }
}

/// The release instant from a tracked ball and the finger (and, where given, the marker before
/// the finger, whose segment turns the ball's offset from the finger).
///
/// Rule: for each candidate last-in-hand frame R near `r_guess` (R − 1 to R + 1), fit the
/// projectile to the ball's samples after R (up to `fit_frames`; g free only with
/// [`MIN_SAMPLES_FOR_FREE_G`] samples or more), and model the ball still in hand between frames
/// R and R + 1 as the finger's path interpolated across them (cubic through R − 1 … R + 2, the
/// finger being tracked on both sides of the release) plus the ball's offset from the finger at
/// frame R, turned with the hand; where the finger is missing at R (a tracked video's ball in
/// the hand hides it), the ball's own in-hand path, the parabola through its samples at
/// R − 2, R − 1 and R. The instant is where the flight leaves that path: the time
/// in [t_R, t_(R+1)] that minimizes |B(t) − C(t)|² + (|B′(t) − C′(t)| / fs)², position and
/// velocity together (the ball leaves with the hand's velocity, and in position alone it
/// separates only quadratically). The candidate with the least misfit (that, plus the fit's
/// mean squared residual) wins; the frame is the one at or before the instant.
pub fn release_instant(
    ball: &[[f64; 2]],
    finger: &[[f64; 2]],
    chain: Option<&[Vec<[f64; 2]>]>,
    r_guess: usize,
    sample_rate_hz: f64,
    gravity: Gravity,
    fit_frames: usize,
    candidates: std::ops::RangeInclusive<isize>,
) -> Option<ReleaseInstant> {
    let fs = sample_rate_hz;
    if !(fs.is_finite() && fs > 0.0) {
        return None;
    }
    let t = |i: f64| i / fs;
    let mut best: Option<(f64, ReleaseInstant)> = None;
    for dr in candidates {
        let r = r_guess as isize + dr;
        if r < 0 || r as usize + 1 >= ball.len() {
            continue;
        }
        let r = r as usize;
        let end = r.saturating_add(fit_frames).saturating_add(1).min(ball.len() - 1);
        let samples: Vec<(f64, [f64; 2])> =
            (r + 1..=end).filter(|&i| present(&ball[i])).map(|i| (t(i as f64), ball[i])).collect();
        if samples.len() < 3 {
            continue;
        }
        let g = match gravity {
            Gravity::Free if samples.len() >= MIN_SAMPLES_FOR_FREE_G => Gravity::Free,
            Gravity::Free => Gravity::Fixed(G_M_PER_S2),
            fixed => fixed,
        };
        let Some(fit) = fit_projectile(&samples, t(r as f64), g) else { continue };
        // The ball's offset from the finger at R, and the hand's direction there.
        let Some(ball_r) = ball.get(r).copied().filter(present) else { continue };
        let finger_r = finger.get(r).copied().filter(present);
        // A finger the ball hides at R (a tracked video): the ball's own path in the hand
        // carries it, the parabola through its last three in-hand samples.
        let in_hand = (r >= 2)
            .then(|| (ball.get(r - 2).copied().filter(present), ball.get(r - 1).copied().filter(present)))
            .and_then(|(a, b)| Some((a?, b?)));
        if finger_r.is_none() && in_hand.is_none() {
            continue;
        }
        // Carried by its own path, R must still be in the hand: off the flight's parabola by
        // more than the fit's noise (a hand's acceleration is not gravity's).
        if finger_r.is_none() {
            let b = fit.state.position_m;
            let off = (b[0] - ball_r[0]).hypot(b[1] - ball_r[1]);
            if off <= (3.0 * fit.rms_residual_m).max(0.003) {
                continue;
            }
        }
        let offset = finger_r.map_or([0.0, 0.0], |f| [ball_r[0] - f[0], ball_r[1] - f[1]]);
        // The finger and the hand's direction between the frames: from the chain's angles where
        // it is given (two or more markers), else the finger's own coordinates; their nodes
        // found once for this R.
        let path = chain.filter(|c| c.len() >= 2).and_then(|c| ChainPath::new(c, r));
        let finger_nodes = if path.is_none() { Nodes::of_track(finger, r) } else { None };
        let carrier = |u: f64| -> Option<([f64; 2], [f64; 2], Option<(f64, f64)>)> {
            if finger_r.is_none() {
                let (a, b) = in_hand?;
                let c = ball_r;
                let path = |k: usize| {
                    let (d1, d2) = (c[k] - b[k], c[k] - 2.0 * b[k] + a[k]);
                    (c[k] + u * (d1 + d2 / 2.0) + u * u * d2 / 2.0, (d1 + d2 / 2.0 + u * d2) * fs)
                };
                let ((x, vx), (y, vy)) = (path(0), path(1));
                return Some(([x, y], [vx, vy], None));
            }
            match (&path, &finger_nodes) {
                (Some(c), _) => {
                    let (p, v, a, w) = c.at(u, fs);
                    Some((p, v, Some((a, w))))
                }
                (None, Some(f)) => {
                    let (p, v) = f.at(u, fs);
                    Some((p, v, None))
                }
                (None, None) => None,
            }
        };
        let a0 = carrier(0.0).and_then(|c| c.2).map(|a| a.0);
        let carried_at = |u: f64| -> Option<([f64; 2], [f64; 2])> {
            let (f, fd, hand) = carrier(u)?;
            let (o, od) = match (a0, hand) {
                (Some(a0), Some((a, w))) => {
                    let (s, c) = (a - a0).sin_cos();
                    let o = [c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]];
                    (o, [-w * o[1], w * o[0]])
                }
                _ => (offset, [0.0, 0.0]),
            };
            Some(([f[0] + o[0], f[1] + o[1]], [fd[0] + od[0], fd[1] + od[1]]))
        };
        let misfit = |u: f64| -> Option<f64> {
            let (carried, carried_v) = carried_at(u)?;
            let tau = u / fs;
            let gg = fit.g_m_per_s2;
            let s = &fit.state;
            let b = s.position_after(tau, gg);
            let bv = [s.velocity_m_per_s[0], s.velocity_m_per_s[1] - gg * tau];
            let dp = (b[0] - carried[0]).powi(2) + (b[1] - carried[1]).powi(2);
            let dv = ((bv[0] - carried_v[0]).powi(2) + (bv[1] - carried_v[1]).powi(2)) / (fs * fs);
            Some(dp + dv)
        };
        // Dense search over the frame interval, then a golden-section refinement.
        let steps = 64;
        let mut u_best = None;
        for k in 0..=steps {
            let u = k as f64 / steps as f64;
            if let Some(m) = misfit(u) {
                if u_best.is_none_or(|(_, b)| m < b) {
                    u_best = Some((u, m));
                }
            }
        }
        let Some((u0, _)) = u_best else { continue };
        let (mut lo, mut hi) = ((u0 - 1.0 / steps as f64).max(0.0), (u0 + 1.0 / steps as f64).min(1.0));
        let phi = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..60 {
            let (a, b) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
            match (misfit(a), misfit(b)) {
                (Some(fa), Some(fb)) if fa <= fb => hi = b,
                (Some(_), Some(_)) => lo = a,
                _ => break,
            }
        }
        let u = 0.5 * (lo + hi);
        let Some(m) = misfit(u) else { continue };
        let cost = m + fit.rms_residual_m * fit.rms_residual_m;
        // The state at the instant.
        let tau = u / fs;
        let gg = fit.g_m_per_s2;
        let state = ReleaseState {
            position_m: fit.state.position_after(tau, gg),
            velocity_m_per_s: [fit.state.velocity_m_per_s[0], fit.state.velocity_m_per_s[1] - gg * tau],
        };
        let carried = carried_at(u).map(|(p, v)| ReleaseState { position_m: p, velocity_m_per_s: v });
        // The frame at or before the instant (an instant at the interval's end is the next
        // frame's time: the ball was still in hand there).
        let frame = if u >= 1.0 - 1e-9 { r + 1 } else { r };
        // Never before that frame's time: t_R + u/fs can round one ulp below t_(R+1).
        let time_s = (t(r as f64) + tau).max(t(frame as f64));
        let instant = ReleaseInstant { time_s, frame, fit: ProjectileFit { state, ..fit.clone() }, carried };
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, instant));
        }
    }
    best.map(|(_, i)| i)
}
