//! A realistic practice session of underhand throws, with ground truth.
//!
//! # The model
//! A thrower stands at the throwing line (lab origin on the floor, x toward the target, y up) and
//! throws underhand at a wall target 5 m away (plane x = 5 m, centre 1 m high). Five markers —
//! hip (greater trochanter), shoulder, elbow, wrist, index fingertip — and the ball are
//! "digitized" from a side view at 30 frames/s.
//!
//! Segment lengths are fractions of body height H from Drillis & Contini's proportions as
//! reprinted in Winter, *Biomechanics and Motor Control of Human Movement* (4th ed., 2009),
//! Fig. 4.1: greater trochanter 0.530 H, shoulder 0.818 H (trunk marker-to-marker 0.288 H),
//! upper arm 0.186 H, forearm 0.146 H, hand (wrist to fingertip) 0.108 H; H = 1.70 m.
//!
//! Each segment's absolute angle, and the hip's position, follow smooth curves through
//! keyframes — start, top of the backswing, release, follow-through, hold — joined by quintic
//! Hermite pieces (C², zero acceleration at the keys). The release state is chosen first: speed,
//! angle and height per trial; then the arm's angular velocities at release (shoulder swing and
//! wrist snap) are solved so the fingertip moves with exactly that velocity, and the hip is
//! placed so the fingertip is exactly at the release point. The ball sits at the fingertip up to
//! and including the release frame, then flies under g = 9.81 m/s² until it reaches the wall,
//! after which it is missing (out of the picture).
//!
//! Learning: for trial k of N, progress p = k/(N−1). Release speed, angle and height errors are
//! drawn independently with SDs that shrink by 30 % over the session; on top, a share 0.85·p of
//! the vertical miss caused by the speed error is cancelled by a compensating change of release
//! angle and height (half each) — the covariation that Kudo's ICRV measures.
//!
//! Digitizing noise: independent Gaussian noise of `noise_mm` (default 3 mm) SD on every
//! coordinate, ball included. Throws and noise are drawn from two SplitMix64 streams derived
//! from the seed: same seed, same bytes; `noise_mm = 0` gives the same throws without noise.

use std::f64::consts::PI;

use kinanim_core::{LengthUnit, Marker, Trial};
use serde::Serialize;

/// g, exactly.
pub const G_M_PER_S2: f64 = 9.81;

/// Settings of a synthetic session.
#[derive(Clone, Debug)]
pub struct SessionSpec {
    pub trials: usize,
    pub seed: u64,
    pub noise_mm: f64,
    pub sample_rate_hz: f64,
    /// Frames per trial.
    pub frames: usize,
    pub body_height_m: f64,
    /// The wall target: plane x = `target_x_m`, centre at `target_y_m`.
    pub target_x_m: f64,
    pub target_y_m: f64,
    /// Release at a random fraction of a frame (a real ball never leaves on a frame), or
    /// exactly on one.
    pub release_between_frames: bool,
    /// Frames of flight the camera sees after release (a side camera with a narrow view sees
    /// few); `None`: the whole flight to the wall.
    pub visible_flight_frames: Option<usize>,
}

impl Default for SessionSpec {
    fn default() -> Self {
        SessionSpec {
            trials: 150,
            seed: 1,
            noise_mm: 3.0,
            sample_rate_hz: 30.0,
            frames: 72,
            body_height_m: 1.70,
            target_x_m: 5.0,
            target_y_m: 1.0,
            release_between_frames: true,
            visible_flight_frames: None,
        }
    }
}

/// Ground truth of one trial. Angles in degrees (this is a file format's edge).
#[derive(Clone, Debug, Serialize)]
pub struct TrialTruth {
    pub trial: usize,
    pub file: String,
    pub block: usize,
    /// The last frame with the ball in hand, as numbered in the file (1-based).
    pub release_frame: i64,
    /// The instant the ball leaves the hand, seconds from frame 1 (between frame R's time and
    /// the next frame's).
    pub release_time_s: f64,
    pub release_position_m: [f64; 2],
    pub release_velocity_m_per_s: [f64; 2],
    pub release_speed_m_per_s: f64,
    pub release_angle_deg: f64,
    pub release_height_m: f64,
    /// Signed vertical miss at the wall (arrival height − target height), metres.
    pub miss_m: f64,
    pub flight_time_s: f64,
    pub segment_lengths_m: [f64; 4],
    pub joints: Vec<JointTruth>,
    /// Trunk rotation since frame 1, degrees.
    pub root_rotation_deg: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct JointTruth {
    pub name: String,
    /// In (−180, 180].
    pub alpha_deg: Vec<f64>,
    /// Continuous rotation since frame 1.
    pub theta_deg: Vec<f64>,
}

/// The whole session's truth.
#[derive(Clone, Debug, Serialize)]
pub struct SessionTruth {
    pub seed: u64,
    pub noise_mm: f64,
    pub sample_rate_hz: f64,
    pub g_m_per_s2: f64,
    pub target_m: [f64; 2],
    pub trials: Vec<TrialTruth>,
}

pub use kinanim_core::rng::SplitMix64;

/// The release state of a throw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReleaseState {
    pub position_m: [f64; 2],
    pub velocity_m_per_s: [f64; 2],
}

/// Where a projectile from `release` crosses the plane x = `target_x_m`: (height, time of flight).
/// `None` when it never gets there (not moving toward the wall).
pub fn wall_arrival(release: &ReleaseState, target_x_m: f64, g: f64) -> Option<(f64, f64)> {
    let [x0, y0] = release.position_m;
    let [vx, vy] = release.velocity_m_per_s;
    if vx <= 0.0 || x0 >= target_x_m {
        return None;
    }
    let t = (target_x_m - x0) / vx;
    Some((y0 + vy * t - 0.5 * g * t * t, t))
}

/// Release speed that sends a ball from (x0, h) at `angle_rad` through the target centre.
fn speed_to_hit(x0: f64, h: f64, angle_rad: f64, target: [f64; 2]) -> f64 {
    let d = target[0] - x0;
    let (c, tn) = (angle_rad.cos(), angle_rad.tan());
    (G_M_PER_S2 * d * d / (2.0 * c * c * (h + d * tn - target[1]))).sqrt()
}

/// A curve through keys (time, value, rate) with quintic Hermite pieces, zero acceleration at
/// each key, held constant after the last key and before the first.
#[derive(Clone, Debug)]
struct Curve {
    keys: Vec<(f64, f64, f64)>,
}

impl Curve {
    fn at(&self, t: f64) -> f64 {
        let first = self.keys[0];
        if t <= first.0 {
            return first.1;
        }
        for w in self.keys.windows(2) {
            let ((t0, p0, v0), (t1, p1, v1)) = (w[0], w[1]);
            if t <= t1 {
                let d = t1 - t0;
                let s = (t - t0) / d;
                let (s3, s4, s5) = (s * s * s, s * s * s * s, s * s * s * s * s);
                let h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;
                let h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;
                let h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5;
                let h5 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5;
                return p0 * h0 + d * v0 * h1 + d * v1 * h4 + p1 * h5;
            }
        }
        self.keys[self.keys.len() - 1].1
    }
}

/// One generated throw: the trial (noisy markers) and its truth.
pub struct Throw {
    pub trial: Trial,
    pub truth: TrialTruth,
}

fn unit(a: f64) -> [f64; 2] {
    [a.cos(), a.sin()]
}
fn normal_dir(a: f64) -> [f64; 2] {
    [-a.sin(), a.cos()]
}

/// Wraps an angle into (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let w = a - 2.0 * PI * ((a + PI) / (2.0 * PI)).floor();
    if w <= -PI {
        w + 2.0 * PI
    } else if w > PI {
        w - 2.0 * PI
    } else {
        w
    }
}

/// Generates the whole session.
pub fn session(spec: &SessionSpec) -> (Vec<Throw>, SessionTruth) {
    let mut rng = SplitMix64::new(spec.seed);
    // Noise has its own stream, so `noise_mm = 0` gives the same throws without noise.
    let mut noise_rng = SplitMix64::new(spec.seed ^ 0x6E6F_6973_655F_6D6D);
    let h = spec.body_height_m;
    let lengths = [0.288 * h, 0.186 * h, 0.146 * h, 0.108 * h];
    let target = [spec.target_x_m, spec.target_y_m];

    // Nominal posture at release (absolute segment angles) and the hip there.
    let nominal_angle = 38f64.to_radians();
    let nominal = posture(nominal_angle, NOMINAL_UPPER_OFFSET_RAD);
    let hip_nominal = [-0.05, 0.530 * h];
    let finger_nominal = finger_from(hip_nominal, &nominal, &lengths);
    let (x_nominal, h_nominal) = (finger_nominal[0], finger_nominal[1]);
    let v_nominal = speed_to_hit(x_nominal, h_nominal, nominal_angle, target);

    // Sensitivities of the vertical miss at the nominal release, by central differences.
    let miss_of = |v: f64, a: f64, y: f64| {
        let r = ReleaseState { position_m: [x_nominal, y], velocity_m_per_s: [v * a.cos(), v * a.sin()] };
        wall_arrival(&r, target[0], G_M_PER_S2).map_or(f64::NAN, |(y, _)| y - target[1])
    };
    let (dv, da, dh) = (1e-4, 1e-5, 1e-4);
    let m_v = (miss_of(v_nominal + dv, nominal_angle, h_nominal) - miss_of(v_nominal - dv, nominal_angle, h_nominal))
        / (2.0 * dv);
    let m_a = (miss_of(v_nominal, nominal_angle + da, h_nominal) - miss_of(v_nominal, nominal_angle - da, h_nominal))
        / (2.0 * da);
    let m_h = (miss_of(v_nominal, nominal_angle, h_nominal + dh) - miss_of(v_nominal, nominal_angle, h_nominal - dh))
        / (2.0 * dh);

    let mut throws = Vec::with_capacity(spec.trials);
    for k in 0..spec.trials {
        let p = if spec.trials > 1 { k as f64 / (spec.trials - 1) as f64 } else { 0.0 };
        let shrink = 1.0 - 0.3 * p;
        let compensation = 0.85 * p;
        let e_v = 0.30 * shrink * rng.normal();
        let mut e_a = 3.0f64.to_radians() * shrink * rng.normal();
        let mut e_h = 0.03 * shrink * rng.normal();
        let e_x = 0.02 * rng.normal();
        // Cancel a share of the speed error's miss with angle and height, half each.
        let miss_from_v = m_v * e_v;
        e_a -= compensation * 0.5 * miss_from_v / m_a;
        e_h -= compensation * 0.5 * miss_from_v / m_h;
        let speed = v_nominal + e_v;
        let angle = nominal_angle + e_a;
        let release_pos = [x_nominal + e_x, h_nominal + e_h];
        let release_frame_index = 36 + (rng.next_u64() % 4) as usize;
        // The fraction of a frame after frame R at which the ball leaves the hand.
        let fraction = if spec.release_between_frames { rng.uniform() } else { 0.0 };
        let throw =
            throw(spec, k, &lengths, release_pos, speed, angle, (release_frame_index, fraction), &mut noise_rng);
        throws.push(throw);
    }
    let truth = SessionTruth {
        seed: spec.seed,
        noise_mm: spec.noise_mm,
        sample_rate_hz: spec.sample_rate_hz,
        g_m_per_s2: G_M_PER_S2,
        target_m: target,
        trials: throws.iter().map(|t| t.truth.clone()).collect(),
    };
    (throws, truth)
}

/// The wrist's angular velocity at release relative to the forearm, per unit of the shoulder's.
const WRIST_SNAP_RATIO: f64 = 0.5;
/// The upper arm at release sits this far behind the perpendicular to the release velocity.
const NOMINAL_UPPER_OFFSET_RAD: f64 = -0.2;

/// Absolute angles of trunk, upper arm, forearm, hand at release for a release angle, the upper
/// arm offset by `delta` from the perpendicular to the release velocity.
fn posture(release_angle_rad: f64, delta: f64) -> [f64; 4] {
    let trunk = 82f64.to_radians();
    let upper = release_angle_rad - PI / 2.0 + delta;
    let fore = upper + 10f64.to_radians();
    let hand = fore + 6f64.to_radians();
    [trunk, upper, fore, hand]
}

fn finger_from(hip: [f64; 2], psi: &[f64; 4], lengths: &[f64; 4]) -> [f64; 2] {
    let mut p = hip;
    for (a, l) in psi.iter().zip(lengths) {
        let u = unit(*a);
        p = [p[0] + l * u[0], p[1] + l * u[1]];
    }
    p
}

#[allow(clippy::too_many_arguments)]
fn throw(
    spec: &SessionSpec,
    k: usize,
    lengths: &[f64; 4],
    release_pos: [f64; 2],
    speed: f64,
    angle: f64,
    (r, fraction): (usize, f64),
    rng: &mut SplitMix64,
) -> Throw {
    let fs = spec.sample_rate_hz;
    let n = spec.frames.max(r + 2);
    // The release instant: frame R's time plus a fraction of a frame (R stays the last frame
    // with the ball in hand).
    let t_r = (r as f64 + fraction) / fs;
    let velocity = [speed * angle.cos(), speed * angle.sin()];

    // Hip: a forward step centred just before release, lowest at release.
    let (step_m, step_tau_s, step_lead_s) = (0.12, 0.25, 0.1);
    let hip_x_rel =
        |t: f64| step_m * (((t - t_r + step_lead_s) / step_tau_s).tanh() - (step_lead_s / step_tau_s).tanh());
    let hip_vx = step_m / step_tau_s * (1.0 - (step_lead_s / step_tau_s).tanh().powi(2));
    let hip_y_rel = |t: f64| 0.03 * (1.0 - (-((t - t_r) / 0.35).powi(2)).exp());
    let omega_trunk = -0.3;
    let elbow_rate = -1.0;

    // Angular velocities at release: trunk and elbow rates fixed, the wrist snapping at half
    // the shoulder's rate; the upper arm's release angle (an offset δ from the nominal posture)
    // and the shoulder's rate ω are solved by Newton's method so that the fingertip moves with
    // exactly `velocity`.
    let finger_velocity = |delta: f64, omega: f64| -> [f64; 2] {
        let psi = posture(angle, delta);
        let rates = [omega_trunk, omega, omega + elbow_rate, omega + elbow_rate + WRIST_SNAP_RATIO * omega];
        let mut v = [hip_vx, 0.0];
        for ((a, w), l) in psi.iter().zip(rates).zip(lengths) {
            let nd = normal_dir(*a);
            v = [v[0] + l * w * nd[0], v[1] + l * w * nd[1]];
        }
        v
    };
    let (mut delta, mut omega) = (NOMINAL_UPPER_OFFSET_RAD, speed / 0.75);
    for _ in 0..50 {
        let f = finger_velocity(delta, omega);
        let res = [f[0] - velocity[0], f[1] - velocity[1]];
        if res[0].abs().max(res[1].abs()) < 1e-14 {
            break;
        }
        let (hd, ho) = (1e-7, 1e-6);
        let fd = finger_velocity(delta + hd, omega);
        let fo = finger_velocity(delta, omega + ho);
        let j = [[(fd[0] - f[0]) / hd, (fo[0] - f[0]) / ho], [(fd[1] - f[1]) / hd, (fo[1] - f[1]) / ho]];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        delta -= (res[0] * j[1][1] - res[1] * j[0][1]) / det;
        omega -= (j[0][0] * res[1] - j[1][0] * res[0]) / det;
    }
    let psi = posture(angle, delta);
    let omega_upper = omega;
    let snap = WRIST_SNAP_RATIO * omega;
    // The ball leaves with the fingertip's velocity exactly as the curves give it.
    let velocity = finger_velocity(delta, omega);

    // Hip placed so the fingertip is at the release point.
    let finger_rel = finger_from([0.0, 0.0], &psi, lengths);
    let hip_r = [release_pos[0] - finger_rel[0], release_pos[1] - finger_rel[1]];

    // Keyframe times.
    let upper_back = -155f64.to_radians();
    let t_b = t_r - (2.0 * (psi[1] - upper_back) / omega_upper).clamp(0.2, 0.6);
    let t_f = t_r + 0.35;
    let t_end = (n - 1) as f64 / fs;
    let keys = |start: f64, back: f64, rel: f64, rate: f64, follow: f64| Curve {
        keys: vec![
            (0.0, start, 0.0),
            (t_b, back, 0.0),
            (t_r, rel, rate),
            (t_f, follow, 0.0),
            (t_end.max(t_f + 0.01), follow, 0.0),
        ],
    };
    let trunk = keys(85f64.to_radians(), 80f64.to_radians(), psi[0], omega_trunk, 80f64.to_radians());
    let upper = keys(-85f64.to_radians(), upper_back, psi[1], omega_upper, psi[1] + omega_upper * 0.35 / 2.0);
    // Elbow and wrist as relative angles (forearm − upper arm, hand − forearm).
    let elbow = keys(0.2, 0.15, psi[2] - psi[1], elbow_rate, -0.08);
    let wrist = keys(0.1, -0.5, psi[3] - psi[2], snap, psi[3] - psi[2] + snap * 0.35 / 2.0);

    let mut columns: Vec<Vec<[f64; 3]>> = (0..6).map(|_| Vec::with_capacity(n)).collect();
    let mut abs_angles: Vec<[f64; 4]> = Vec::with_capacity(n);
    let noise_m = spec.noise_mm * 1e-3;
    let flight_end = wall_arrival(
        &ReleaseState { position_m: release_pos, velocity_m_per_s: velocity },
        spec.target_x_m,
        G_M_PER_S2,
    );
    for i in 0..n {
        let t = i as f64 / fs;
        let a0 = trunk.at(t);
        let a1 = upper.at(t);
        let a2 = a1 + elbow.at(t);
        let a3 = a2 + wrist.at(t);
        let angles = [a0, a1, a2, a3];
        abs_angles.push(angles);
        let hip = [hip_r[0] + hip_x_rel(t), hip_r[1] + hip_y_rel(t)];
        let mut pts = vec![hip];
        for (a, l) in angles.iter().zip(lengths) {
            let prev = pts[pts.len() - 1];
            let u = unit(*a);
            pts.push([prev[0] + l * u[0], prev[1] + l * u[1]]);
        }
        let ball = if i <= r {
            Some(pts[4])
        } else {
            let dt = t - t_r;
            let b = [release_pos[0] + velocity[0] * dt, release_pos[1] + velocity[1] * dt - 0.5 * G_M_PER_S2 * dt * dt];
            let visible = spec.visible_flight_frames.is_none_or(|k| i <= r + k);
            match flight_end {
                Some((_, tf)) if dt <= tf && visible => Some(b),
                _ => None,
            }
        };
        pts.push(ball.unwrap_or([f64::NAN, f64::NAN]));
        for (col, p) in columns.iter_mut().zip(&pts) {
            let (ex, ey) = if noise_m > 0.0 { (noise_m * rng.normal(), noise_m * rng.normal()) } else { (0.0, 0.0) };
            col.push([p[0] + ex, p[1] + ey, 0.0]);
        }
    }

    let names = ["hip", "shoulder", "elbow", "wrist", "finger", "ball"];
    let markers = names.iter().zip(columns).map(|(name, c)| Marker::from_raw(*name, *name, c)).collect();
    let trial = Trial {
        dims: 2,
        sample_rate_hz: fs,
        frame_numbers: (1..=n as i64).collect(),
        start_time_s: 0.0,
        markers,
        source_unit: LengthUnit::Metre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: Some([spec.target_x_m, spec.target_y_m]),
    };

    let joint_names = ["shoulder", "elbow", "wrist"];
    let joints = (0..3)
        .map(|j| {
            let rel: Vec<f64> = abs_angles.iter().map(|a| a[j + 1] - a[j]).collect();
            JointTruth {
                name: joint_names[j].to_string(),
                alpha_deg: rel.iter().map(|r| wrap_pi(r - PI).to_degrees()).collect(),
                theta_deg: rel.iter().map(|r| (r - rel[0]).to_degrees()).collect(),
            }
        })
        .collect();
    let (arrival, flight) = flight_end.unwrap_or((f64::NAN, f64::NAN));
    let truth = TrialTruth {
        trial: k + 1,
        file: trial_file_name(k),
        block: k / 30 + 1,
        release_frame: r as i64 + 1,
        release_time_s: t_r,
        release_position_m: release_pos,
        release_velocity_m_per_s: velocity,
        release_speed_m_per_s: speed,
        release_angle_deg: angle.to_degrees(),
        release_height_m: release_pos[1],
        miss_m: arrival - spec.target_y_m,
        flight_time_s: flight,
        segment_lengths_m: *lengths,
        joints,
        root_rotation_deg: abs_angles.iter().map(|a| (a[0] - abs_angles[0][0]).to_degrees()).collect(),
    };
    Throw { trial, truth }
}

/// The file name of trial `k` (0-based): `trial_001.csv` …
pub fn trial_file_name(k: usize) -> String {
    format!("trial_{:03}.csv", k + 1)
}

#[cfg(test)]
mod tests;
