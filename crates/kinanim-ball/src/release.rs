//! The whole release analysis of one trial: detection, the three estimators, the outcome and
//! the gravity check.

use crate::{
    finger_estimate, fit_estimate, gravity_check, outcome, paper_estimate, release_from_ball, release_from_finger,
    Gravity, GravityCheck, Outcome, ProjectileFit, ReleaseState, Target, G_M_PER_S2,
};

/// How the release state is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The paper's eqs. (4)–(5), corrected.
    Paper,
    /// A least-squares projectile through the ball's samples R..=R+K.
    Fit,
    /// The finger's central-difference velocity at R.
    Finger,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::Fit => "fit",
            Method::Finger => "finger",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "paper" => Ok(Method::Paper),
            "fit" => Ok(Method::Fit),
            "finger" => Ok(Method::Finger),
            _ => Err(format!("release method {s:?}: expected paper, fit or finger")),
        }
    }
}

/// Where the release frame came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Detection {
    /// The ball's separation from the finger.
    Ball,
    /// `--release-frame`.
    Given,
    /// The finger's peak speed.
    Finger,
    /// A ball alone: its whole track is the flight, from its first sample.
    WholeTrack,
}

impl Detection {
    pub fn name(self) -> &'static str {
        match self {
            Detection::Ball => "ball",
            Detection::Given => "given",
            Detection::Finger => "finger",
            Detection::WholeTrack => "whole track",
        }
    }
}

/// Settings of the release analysis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReleaseOptions {
    /// None: `fit` when a ball is tracked, else `finger`.
    pub method: Option<Method>,
    /// The release frame as a 0-based index, when given.
    pub release_index: Option<usize>,
    /// K: the fit uses frames R..=R+K.
    pub fit_frames: usize,
    pub gravity: Gravity,
    /// The target the outcome is measured at; no outcome without one.
    pub target: Option<Target>,
    /// Locate the instant between frames where the ball leaves the hand (off: the whole track
    /// from the release frame is flight, as for a ball alone).
    pub sub_frame: bool,
}

impl Default for ReleaseOptions {
    fn default() -> Self {
        ReleaseOptions {
            method: None,
            release_index: None,
            fit_frames: 10,
            gravity: Gravity::Fixed(G_M_PER_S2),
            target: None,
            sub_frame: true,
        }
    }
}

/// The planar series the analysis reads.
#[derive(Clone, Copy, Debug)]
pub struct ReleaseInput<'a> {
    pub sample_rate_hz: f64,
    /// The ball's positions, when the trial tracks one.
    pub ball: Option<&'a [[f64; 2]]>,
    /// The finger (the chain's last marker), as analysed (filtered when asked).
    pub finger: &'a [[f64; 2]],
    /// The chain's markers, root first, finger last (as analysed): the hand's path between
    /// frames is rebuilt from its angles; `None` interpolates the finger's coordinates.
    pub chain: Option<&'a [Vec<[f64; 2]>]>,
}

/// Why a release analysis could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ReleaseError {
    #[error("release frame index {index} is outside the trial's {frames} frames")]
    FrameOutOfRange { index: usize, frames: usize },
    #[error("release method {method} needs a tracked ball (a marker named `ball`)")]
    NeedsBall { method: &'static str },
    #[error("no release found: {why}")]
    NotFound { why: String },
    #[error("release method {method} cannot be computed at frame index {index}: {why}")]
    Estimator { method: &'static str, index: usize, why: String },
}

impl ReleaseAnalysis {
    /// When `state` holds, seconds from the first sample: the release instant, except for the
    /// paper's estimator, whose differences are taken at frame R (at `sample_rate_hz`).
    pub fn state_time_s(&self, sample_rate_hz: f64) -> f64 {
        if self.method == Method::Paper {
            self.index as f64 / sample_rate_hz
        } else {
            self.time_s
        }
    }
}

/// The release analysis of one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct ReleaseAnalysis {
    /// The release frame R as a 0-based index (the last frame with the ball in hand).
    pub index: usize,
    /// The release instant, seconds from the first sample: between frame R's time and the
    /// next frame's where the ball's flight locates it ([`crate::release_instant`]), else frame
    /// R's time.
    pub time_s: f64,
    pub detection: Detection,
    pub method: Method,
    /// The chosen estimator's state at [`ReleaseAnalysis::state_time_s`]: the release instant
    /// (the paper's estimator: frame R's time).
    pub state: ReleaseState,
    /// The paper's estimate and which marker it used (`ball` or `finger`).
    pub paper: Option<(ReleaseState, &'static str)>,
    pub fit: Option<ProjectileFit>,
    pub finger: Option<ReleaseState>,
    pub outcome: Option<Outcome>,
    pub gravity: Option<GravityCheck>,
    pub warnings: Vec<String>,
}

/// Runs detection, every estimator that the data allow, the outcome and the gravity check.
pub fn analyze_release(input: &ReleaseInput, options: &ReleaseOptions) -> Result<ReleaseAnalysis, ReleaseError> {
    let n = input.finger.len();
    let fs = input.sample_rate_hz;
    let (index, detection) = match (options.release_index, input.ball) {
        (Some(i), _) if i >= n => return Err(ReleaseError::FrameOutOfRange { index: i, frames: n }),
        (Some(i), _) => (i, Detection::Given),
        (None, Some(ball)) => match release_from_ball(ball, input.finger, fs) {
            Some(i) => (i, Detection::Ball),
            None => {
                return Err(ReleaseError::NotFound {
                    why: "the ball never separates 10 cm from the finger (are the units right? see --units)".into(),
                })
            }
        },
        (None, None) => {
            let v: Vec<[f64; 2]> = {
                let xs: Vec<f64> = input.finger.iter().map(|p| p[0]).collect();
                let ys: Vec<f64> = input.finger.iter().map(|p| p[1]).collect();
                let (vx, vy) = (kinanim_signal::derivative(&xs, fs), kinanim_signal::derivative(&ys, fs));
                vx.into_iter().zip(vy).map(|(a, b)| [a, b]).collect()
            };
            match release_from_finger(&v) {
                Some(i) => (i, Detection::Finger),
                None => return Err(ReleaseError::NotFound { why: "the finger has no velocity anywhere".into() }),
            }
        }
    };
    let mut warnings = Vec::new();
    // The instant between frames, where a tracked flight locates it: around the detected frame,
    // or within the given one.
    // Where the finger is hidden at the frame found (a ball covering it in a tracked video),
    // the separation that found it came late: three frames back are searched too.
    let hidden = !input.finger.get(index).is_some_and(|p| p[0].is_finite() && p[1].is_finite());
    let candidates = match (detection, hidden) {
        (Detection::Given, _) => 0..=0,
        (_, true) => -3..=1,
        _ => -1..=1,
    };
    let instant = input.ball.filter(|_| options.sub_frame).and_then(|ball| {
        crate::release_instant(
            ball,
            input.finger,
            input.chain,
            index,
            fs,
            options.gravity,
            options.fit_frames,
            candidates,
        )
    });
    let index = instant.as_ref().map_or(index, |i| i.frame);
    let time_s = instant.as_ref().map_or(index as f64 / fs, |i| i.time_s);
    let paper = match input.ball {
        Some(ball) => paper_estimate(ball, index, fs, G_M_PER_S2).map(|s| (s, "ball")),
        None => paper_estimate(input.finger, index, fs, G_M_PER_S2).map(|s| (s, "finger")),
    };
    let fit = match &instant {
        Some(i) => Some(i.fit.clone()),
        None => input.ball.and_then(|ball| fit_estimate(ball, index, options.fit_frames, fs, options.gravity)),
    };
    // The finger's state: at the instant where it is known (the hand's path between frames),
    // else the finger's central difference at frame R.
    let finger = instant.as_ref().and_then(|i| i.carried).or_else(|| finger_estimate(input.finger, index, fs));
    let method = options.method.unwrap_or(if input.ball.is_some() { Method::Fit } else { Method::Finger });
    let missing = |why: &str| ReleaseError::Estimator { method: method.name(), index, why: why.into() };
    let state = match method {
        Method::Paper => paper.map(|p| p.0).ok_or_else(|| missing("it needs samples at frames R to R+3"))?,
        Method::Fit => {
            if input.ball.is_none() {
                return Err(ReleaseError::NeedsBall { method: "fit" });
            }
            fit.map(|f| f.state).ok_or_else(|| missing("too few ball samples from frame R on"))?
        }
        Method::Finger => finger.ok_or_else(|| missing("the finger is missing at R or around it"))?,
    };
    let outcome = options.target.as_ref().and_then(|target| {
        let o = outcome(&state, target, G_M_PER_S2);
        if o.is_none() {
            warnings.push("the release state never reaches the target's plane".into());
        }
        o
    });
    let gravity = input.ball.and_then(|ball| gravity_check(ball, index, fs));
    if let Some(w) = gravity.as_ref().and_then(|g| g.warning.clone()) {
        warnings.push(w);
    }
    Ok(ReleaseAnalysis { index, time_s, detection, method, state, paper, fit, finger, outcome, gravity, warnings })
}
