//! One trial's analysis and its JSON form (degrees at this edge, radians inside).

use std::path::{Path, PathBuf};

use kinanim_ball::release::{analyze_release, ReleaseAnalysis, ReleaseInput, ReleaseOptions};
use kinanim_ball::Gravity;
use kinanim_core::Trial;
use kinanim_io::ReadOptions;
use kinanim_kinematics::{Chain, Kinematics, Model, Options, Summary, Want};
use kinanim_signal::trial::{clean, Cleaning, CleaningReport, Cutoff};
use serde::ser::SerializeSeq;
use serde::{Serialize, Serializer};

/// What `analyze` needs to know besides the file.
#[derive(Clone, Debug)]
pub struct AnalyzeSettings {
    pub read: ReadOptions,
    pub model: Model,
    /// `--model auto` (the default): a file with a single marker is a ball (`Model::ball`),
    /// any other goes to `model` (arm5).
    pub auto_model: bool,
    pub kinematics: Options,
    pub cleaning: Cleaning,
    pub release: ReleaseSettings,
    /// Read (a C3D file: decode) and clean only the markers the model uses and the ball;
    /// `analyze` sets it. Pictures and exports, which draw or write every marker, do not.
    pub model_markers_only: bool,
}

impl Default for AnalyzeSettings {
    /// `analyze`'s defaults: the file's own rate and units, `--model auto` (arm5, or the ball
    /// for a single marker), the plane from the data, no filtering or gap filling (the paper's
    /// angles), the release found from a tracked ball by the `fit` estimator.
    fn default() -> Self {
        AnalyzeSettings {
            read: ReadOptions::default(),
            model: Model::arm5(),
            auto_model: true,
            kinematics: Options::default(),
            cleaning: Cleaning::default(),
            release: ReleaseSettings::default(),
            model_markers_only: false,
        }
    }
}

/// When and how the release is analysed.
#[derive(Clone, Debug, Default)]
pub struct ReleaseSettings {
    /// The release frame as numbered in the file.
    pub frame: Option<i64>,
    /// Find the release from the finger's peak speed where no ball is tracked.
    pub from_finger: bool,
    /// The plane of a target the file names.
    pub target_plane: kinanim_ball::TargetPlane,
    /// `options.release_index` is set per trial from `frame`.
    pub options: ReleaseOptions,
}

/// A trial with its kinematics.
pub struct Analysis {
    pub path: PathBuf,
    /// The names of every marker in the file, read or not (see
    /// [`AnalyzeSettings::model_markers_only`]).
    pub file_markers: Vec<String>,
    /// The trial as analysed (gap-filled and filtered when asked).
    pub trial: Trial,
    pub cleaning: CleaningReport,
    pub cutoff: Cutoff,
    /// The chain found and the plane chosen: the series are computed from `trial` when they
    /// are written ([`Analysis::report`], [`Analysis::write_angles_csv`]) or kept on demand
    /// ([`Analysis::kinematics`]), so a long trial's analysis holds little more than its markers.
    pub chain: Chain,
    /// Segment lengths, angle ranges, the reconstruction's error, the kinematics' warnings.
    pub summary: Summary,
    pub release: Option<ReleaseAnalysis>,
    /// The tracked ball in the picture plane, when the trial has one.
    pub ball_m: Option<Vec<[f64; 2]>>,
    pub release_options: ReleaseOptions,
    pub release_warnings: Vec<String>,
}

/// An input problem (exit code 2) with the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error(transparent)]
    Read(#[from] kinanim_io::ReadError),
    #[error("{}: {source}", path.display())]
    Kinematics { path: PathBuf, source: Box<kinanim_kinematics::KinematicsError> },
    #[error(transparent)]
    Model(Box<kinanim_kinematics::ModelError>),
    #[error("{}: {source}", path.display())]
    Release { path: PathBuf, source: kinanim_ball::release::ReleaseError },
    #[error("{}: {source}", path.display())]
    Signal { path: PathBuf, source: kinanim_signal::SignalError },
    #[error("{}: {message}", path.display())]
    Usage { path: PathBuf, message: String },
    #[error(transparent)]
    Output(kinanim_io::WriteError),
    #[error("{failed} of {total} files failed (listed above)")]
    Batch { failed: usize, total: usize },
}

impl From<kinanim_kinematics::ModelError> for InputError {
    fn from(e: kinanim_kinematics::ModelError) -> InputError {
        InputError::Model(Box::new(e))
    }
}

pub fn analyze_file(path: &Path, settings: &AnalyzeSettings) -> Result<Analysis, InputError> {
    if !settings.model_markers_only {
        let trial = kinanim_io::read_trial(path, &settings.read)?;
        return analyze_trial(path, trial, settings);
    }
    // The chain is found among the whole file's labels (found among the kept ones alone, a
    // label the file repeats would no longer be repeated), its indices then moved to the kept.
    let chain = std::sync::Mutex::new(None);
    let select = |names: &[String], labels: &[String]| {
        let (keep, resolved) = model_markers(settings, names, labels);
        if let Ok(mut c) = chain.lock() {
            *c = resolved.map(|r| (r, keep.clone()));
        }
        keep
    };
    let (trial, file_markers) = kinanim_io::read_trial_selecting(path, &settings.read, &select)?;
    let resolved = chain.into_inner().ok().flatten().and_then(|(r, keep)| kept_chain(&r, &keep));
    let mut analysis = analyze_trial_with(path, trial, settings, resolved)?;
    analysis.file_markers = file_markers;
    Ok(analysis)
}

/// The chain `r` (indices among all markers) as indices among those `keep` kept.
fn kept_chain(r: &kinanim_kinematics::Resolved, keep: &[bool]) -> Option<kinanim_kinematics::Resolved> {
    let kept_before = |k: usize| keep.iter().take(k).filter(|&&b| b).count();
    let indices: Option<Vec<usize>> =
        r.indices.iter().map(|&k| keep.get(k).copied().unwrap_or(false).then(|| kept_before(k))).collect();
    indices.map(|indices| kinanim_kinematics::Resolved { indices, side: r.side })
}

/// The markers `settings`' model takes from a file with these names and labels, and the ball:
/// every marker where the model is the ball's or does not find its chain (the analysis then
/// says why, naming the file's markers).
fn model_markers(
    settings: &AnalyzeSettings,
    names: &[String],
    labels: &[String],
) -> (Vec<bool>, Option<kinanim_kinematics::Resolved>) {
    let all = vec![true; names.len()];
    if settings.model.is_ball() || (settings.auto_model && names.len() == 1) {
        return (all, None);
    }
    // Resolving the chain needs only the names and labels: a trial of no frames.
    let markers = names.iter().zip(labels).map(|(n, l)| kinanim_core::Marker::from_raw(n, l, Vec::new())).collect();
    let bare = Trial::new(3, 1.0, Vec::new(), 0.0, markers, kinanim_core::LengthUnit::Metre);
    let Some(resolved) = bare.ok().and_then(|t| settings.model.resolve_side(&t, settings.kinematics.side).ok()) else {
        return (all, None);
    };
    let mut keep = vec![false; names.len()];
    for &k in &resolved.indices {
        if let Some(c) = keep.get_mut(k) {
            *c = true;
        }
    }
    for (k, (name, label)) in names.iter().zip(labels).enumerate() {
        if is_ball(name, label) {
            keep[k] = true;
        }
    }
    (keep, Some(resolved))
}

/// The trial's ball marker (a name or label `ball`, any case), if any.
fn ball_index(trial: &Trial) -> Option<usize> {
    trial.markers.iter().position(|m| is_ball(&m.name, &m.label))
}

/// Whether a marker of this name or label is the ball.
fn is_ball(name: &str, label: &str) -> bool {
    use kinanim_kinematics::model::normalize_name;
    normalize_name(label) == "ball" || normalize_name(name) == "ball"
}

/// With [`AnalyzeSettings::model_markers_only`] the trial's other markers are set aside first,
/// as [`analyze_file`] leaves them unread.
pub fn analyze_trial(path: &Path, mut trial: Trial, settings: &AnalyzeSettings) -> Result<Analysis, InputError> {
    if !settings.model_markers_only {
        return analyze_trial_with(path, trial, settings, None);
    }
    let names: Vec<String> = trial.markers.iter().map(|m| m.name.clone()).collect();
    let labels: Vec<String> = trial.markers.iter().map(|m| m.label.clone()).collect();
    let (keep, resolved) = model_markers(settings, &names, &labels);
    let resolved = resolved.and_then(|r| kept_chain(&r, &keep));
    trial.keep_markers(&keep);
    let mut analysis = analyze_trial_with(path, trial, settings, resolved)?;
    analysis.file_markers = names;
    Ok(analysis)
}

/// [`analyze_trial`] with the chain found beforehand (see
/// [`kinanim_kinematics::analyze_resolved`]).
fn analyze_trial_with(
    path: &Path,
    mut trial: Trial,
    settings: &AnalyzeSettings,
    resolved: Option<kinanim_kinematics::Resolved>,
) -> Result<Analysis, InputError> {
    let ball = ball_index(&trial);
    let mut cleaning = settings.cleaning.clone();
    if let Some(b) = ball {
        // The ball's flight has a kink at release that a low-pass would smear: gaps only.
        cleaning.unfiltered.push(trial.markers[b].name.clone());
    }
    let report =
        clean(&mut trial, &cleaning).map_err(|source| InputError::Signal { path: path.to_path_buf(), source })?;
    let kin_err = |source| InputError::Kinematics { path: path.to_path_buf(), source: Box::new(source) };
    if settings.model.is_ball() || (settings.auto_model && trial.markers.len() == 1) {
        let ball_settings = AnalyzeSettings { model: Model::ball(), ..settings.clone() };
        return analyze_ball(path, trial, report, &ball_settings);
    }
    let chain = Chain::new(&trial, &settings.model, &settings.kinematics, resolved).map_err(kin_err)?;
    let summary = chain.summary(&trial).map_err(kin_err)?;
    let ball_m: Option<Vec<[f64; 2]>> =
        ball.map(|b| kinanim_kinematics::plane::project_track(chain.orientation(), &trial.markers[b].positions_m));
    // The target: as given, else as the file names it.
    let target = settings.release.options.target.or_else(|| {
        trial.target_m.map(|t| kinanim_ball::Target { x_m: t[0], y_m: t[1], plane: settings.release.target_plane })
    });
    // A trial is a throw only when the data hold a ball or the user says so.
    let wants_release =
        ball.is_some() || settings.release.frame.is_some() || settings.release.from_finger || target.is_some();
    let mut release = None;
    let mut options = settings.release.options;
    options.target = target;
    if wants_release {
        if let Some(f) = settings.release.frame {
            options.release_index = Some(frame_index(path, &trial, f)?);
        }
        // The release reads the chain's points whole (a throw's few seconds).
        let points = chain.points_m(&trial);
        let finger = points.last().map(Vec::as_slice).unwrap_or(&[]);
        let input = ReleaseInput {
            sample_rate_hz: trial.sample_rate_hz,
            ball: ball_m.as_deref(),
            finger,
            chain: Some(&points),
        };
        release = Some(
            analyze_release(&input, &options)
                .map_err(|source| InputError::Release { path: path.to_path_buf(), source })?,
        );
    }
    let release_warnings = release.as_ref().map(|r| r.warnings.clone()).unwrap_or_default();
    Ok(Analysis {
        path: path.to_path_buf(),
        file_markers: trial.markers.iter().map(|m| m.name.clone()).collect(),
        trial,
        cleaning: report,
        cutoff: settings.cleaning.cutoff,
        chain,
        summary,
        release,
        ball_m,
        release_options: options,
        release_warnings,
    })
}

/// The `ball` model: one marker whose whole track is flight unless a release frame is given.
fn analyze_ball(
    path: &Path,
    trial: Trial,
    cleaning: CleaningReport,
    settings: &AnalyzeSettings,
) -> Result<Analysis, InputError> {
    let kin_err = |source| InputError::Kinematics { path: path.to_path_buf(), source: Box::new(source) };
    trial.check().map_err(|e| kin_err(e.into()))?;
    let resolved = settings.model.resolve_side(&trial, None).map_err(|e| kin_err(e.into()))?;
    let k = resolved.indices[0];
    let (orientation, plane_rule) =
        kinanim_kinematics::project_with_rule(&trial, &[k], &settings.kinematics).map_err(kin_err)?;
    let ball = kinanim_kinematics::plane::project_track(&orientation, &trial.markers[k].positions_m);
    let first = ball.iter().position(|p| p[0].is_finite()).ok_or_else(|| InputError::Usage {
        path: path.to_path_buf(),
        message: format!("marker {:?} has no samples", trial.markers[k].name),
    })?;
    let mut options = settings.release.options;
    options.target = settings.release.options.target.or_else(|| {
        trial.target_m.map(|t| kinanim_ball::Target { x_m: t[0], y_m: t[1], plane: settings.release.target_plane })
    });
    options.release_index = Some(first);
    if let Some(f) = settings.release.frame {
        options.release_index = Some(frame_index(path, &trial, f)?);
    }
    // The whole track from the release on is flight.
    options.fit_frames = ball.len();
    options.sub_frame = false;
    let input = ReleaseInput { sample_rate_hz: trial.sample_rate_hz, ball: Some(&ball), finger: &ball, chain: None };
    let mut release =
        analyze_release(&input, &options).map_err(|source| InputError::Release { path: path.to_path_buf(), source })?;
    release.finger = None;
    if settings.release.frame.is_none() {
        release.detection = kinanim_ball::release::Detection::WholeTrack;
    }
    // The gravity check over the whole flight, as the fit sees it (not from the sample after
    // the release frame, which for a ball alone is the first of the flight).
    let whole: Vec<(f64, [f64; 2])> = (release.index..ball.len())
        .filter(|&i| ball[i][0].is_finite() && ball[i][1].is_finite())
        .map(|i| (i as f64 / trial.sample_rate_hz, ball[i]))
        .collect();
    if let (Some(g), Some(fit)) = (
        release.gravity.as_mut(),
        kinanim_ball::fit_projectile(&whole, release.index as f64 / trial.sample_rate_hz, kinanim_ball::Gravity::Free),
    ) {
        g.g_fit_m_per_s2 = fit.g_m_per_s2;
        g.samples = whole.len();
    }
    let mut release_warnings = release.warnings.clone();
    if release.gravity.as_ref().is_some_and(|g| g.g_fit_m_per_s2 < 0.0) {
        release_warnings.push("y points down (the flight curves upward, as in image coordinates): use --flip-y".into());
    }
    let chain = Chain::single(&trial, k, &settings.model.name, orientation, plane_rule);
    let summary = chain.summary(&trial).map_err(kin_err)?;
    Ok(Analysis {
        path: path.to_path_buf(),
        file_markers: trial.markers.iter().map(|m| m.name.clone()).collect(),
        trial,
        cleaning,
        cutoff: settings.cleaning.cutoff,
        chain,
        summary,
        release: Some(release),
        ball_m: Some(ball),
        release_options: options,
        release_warnings,
    })
}

/// The index of the frame the file numbers `f`.
fn frame_index(path: &Path, trial: &Trial, f: i64) -> Result<usize, InputError> {
    trial.frame_numbers.iter().position(|&n| n == f).ok_or_else(|| InputError::Usage {
        path: path.to_path_buf(),
        message: format!(
            "--release-frame {f} is not a frame of this trial (frames {} to {})",
            trial.frame_numbers.first().copied().unwrap_or(0),
            trial.frame_numbers.last().copied().unwrap_or(0)
        ),
    })
}

fn opt(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn deg(x: f64) -> Option<f64> {
    opt(x.to_degrees())
}

#[derive(Serialize)]
pub struct Report<'a> {
    pub file: String,
    pub frames: usize,
    pub sample_rate_hz: f64,
    pub source_unit: String,
    pub markers: Vec<String>,
    pub model: String,
    /// The body side the chain was taken from (`left`, `right`), null for unsided labels.
    pub side: Option<&'static str>,
    /// The file labels of the chain's markers, root first.
    pub chain_labels: Vec<String>,
    pub plane: PlaneJson,
    pub segments: Vec<SegmentJson<'a>>,
    pub joints: Vec<JointJson<'a>>,
    pub root: RootJson<'a>,
    pub reconstruction_rms_m: serde_json::Map<String, serde_json::Value>,
    pub filter: FilterJson,
    pub release: Option<ReleaseJson>,
    pub outcome: Option<OutcomeJson>,
    pub warnings: Vec<String>,
}

#[derive(Serialize)]
pub struct FilterJson {
    /// `none`, `auto`, `fixed` or `gcv`.
    pub mode: &'static str,
    pub convention: Option<&'static str>,
    /// Per marker, per coordinate (`x`, `y`[, `z`]), Hz; null where not filtered. For `gcv`, the
    /// spline's equivalent cutoff (where its gain is ½).
    pub cutoffs_hz: serde_json::Map<String, serde_json::Value>,
    /// For `gcv` only: per marker, per coordinate, the spline's λ and degrees of freedom.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gcv: Option<serde_json::Map<String, serde_json::Value>>,
    pub filled_gaps: Vec<GapJson>,
    pub unfilled_gaps: Vec<GapJson>,
}

#[derive(Serialize)]
pub struct GapJson {
    pub marker: String,
    pub first_frame: i64,
    pub last_frame: i64,
    pub frames: usize,
}

#[derive(Serialize)]
pub struct EstimateJson {
    pub speed_m_per_s: f64,
    pub angle_deg: f64,
    pub height_m: f64,
    pub x_m: f64,
    pub velocity_m_per_s: [f64; 2],
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl EstimateJson {
    fn new(s: &kinanim_ball::ReleaseState) -> EstimateJson {
        EstimateJson {
            speed_m_per_s: s.speed_m_per_s(),
            angle_deg: s.angle_rad().to_degrees(),
            height_m: s.position_m[1],
            x_m: s.position_m[0],
            velocity_m_per_s: s.velocity_m_per_s,
            extra: serde_json::Map::new(),
        }
    }
    fn with(mut self, key: &str, value: impl Into<serde_json::Value>) -> EstimateJson {
        self.extra.insert(key.to_string(), value.into());
        self
    }
}

#[derive(Serialize)]
pub struct ReleaseJson {
    /// The last frame with the ball in hand, as numbered in the file.
    pub frame: i64,
    /// The release instant (seconds, the file's clock): between `frame_time_s` and the next
    /// frame's, where the ball's flight leaves the hand's path; frame R's time without a flight.
    pub time_s: f64,
    /// Frame R's time.
    pub frame_time_s: f64,
    /// How the frame was found: `ball`, `given` or `finger`.
    pub detection: &'static str,
    pub method: &'static str,
    /// g fitted freely to the tracked flight after release (the gravity check), when there is one.
    pub g_fit_m_per_s2: Option<f64>,
    #[serde(flatten)]
    pub chosen: EstimateJson,
    pub estimators: EstimatorsJson,
    /// A 3-D trial's ball flight in space (the estimates above are in the picture plane).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flight_3d: Option<Flight3dJson>,
}

/// A 3-D flight fit's RMS residual above which the release is warned about: a ball tracked to
/// a few millimetres fits a projectile to well under this.
const FLIGHT_3D_MAX_RMS_M: f64 = 0.01;

/// The ball's release in space: a projectile fitted to its 3-D positions in the frames after
/// release that the plane's release instant uses (R+1 to R+K+1), gravity known (9.81 m/s² down
/// the lab's up axis: the file's, else y), at the release instant. `elevation_deg` and
/// `height_m` are measured along that axis.
#[derive(Serialize)]
pub struct Flight3dJson {
    /// Lab axes, metres and metres per second.
    pub position_m: [f64; 3],
    pub velocity_m_per_s: [f64; 3],
    pub speed_m_per_s: f64,
    /// Above the horizontal.
    pub elevation_deg: f64,
    /// In the horizontal plane, from the picture's right (the throwing direction) toward the
    /// viewer (the plane's normal): 0° when the ball flies in the picture plane.
    pub azimuth_deg: f64,
    /// Along the lab's up axis.
    pub height_m: f64,
    /// The frames fitted and the RMS distance of their positions from the projectile, metres.
    pub samples: usize,
    pub rms_residual_m: f64,
    /// Where the flight meets the target's plane, when there is a target (its centre lies in
    /// the picture plane through the lab origin).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outcome: Option<Outcome3dJson>,
}

/// The 3-D flight at the target's plane.
#[derive(Serialize)]
pub struct Outcome3dJson {
    /// The crossing, lab axes, metres; the time from release to it, seconds.
    pub crossing_m: [f64; 3],
    pub flight_time_s: f64,
    /// In the target's plane: the miss as the plane's analysis measures it (a wall: arrival
    /// height − target height; a floor: landing distance along the picture's right − target's),
    /// and the miss across the picture plane (toward the viewer positive).
    pub miss_m: f64,
    pub lateral_miss_m: f64,
    /// The distance from the target's centre.
    pub distance_m: f64,
}

#[derive(Serialize)]
pub struct EstimatorsJson {
    pub paper: Option<EstimateJson>,
    pub fit: Option<EstimateJson>,
    pub finger: Option<EstimateJson>,
}

#[derive(Serialize)]
pub struct OutcomeJson {
    pub miss_m: Option<f64>,
    pub flight_time_s: Option<f64>,
    pub g_fit_m_per_s2: Option<f64>,
    pub target: TargetJson,
}

#[derive(Serialize)]
pub struct TargetJson {
    pub x_m: f64,
    pub y_m: f64,
    pub plane: &'static str,
}

#[derive(Serialize)]
pub struct PlaneJson {
    /// The lab axes `H,V` of the picture's right and up (`x,z`, `-x,z` …), null when the plane
    /// is not axis-aligned.
    pub axes: Option<String>,
    /// How the plane was chosen.
    pub rule: String,
    /// The picture's right, in lab coordinates.
    pub h: [f64; 3],
    /// The picture's up.
    pub v: [f64; 3],
    pub normal: [f64; 3],
    pub flip_x: bool,
}

#[derive(Serialize)]
pub struct SegmentJson<'a> {
    pub name: String,
    pub from: String,
    pub to: String,
    pub length_mean_m: Option<f64>,
    pub length_sd_m: Option<f64>,
    /// Per frame: the direction of the segment vector (proximal → distal marker),
    /// counterclockwise from the picture's right, unwrapped.
    pub angle_deg: Frames<'a>,
    /// A 3-D trial's length in space (`length_mean_m` is the plane's projection's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length_3d_mean_m: Option<Option<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length_3d_sd_m: Option<Option<f64>>,
}

#[derive(Serialize)]
pub struct JointJson<'a> {
    pub name: String,
    /// The clinical angle's zero: `straight` or `aligned`.
    pub neutral: &'static str,
    /// Its positive sense in the picture: `clockwise` or `counterclockwise`.
    pub flexion_sense: &'static str,
    pub alpha_deg: Frames<'a>,
    pub theta_deg: Frames<'a>,
    /// The clinical angle per frame: zero at the neutral posture, positive in flexion.
    pub flexion_deg: Frames<'a>,
    /// A 3-D trial's included angle in space per frame, 0–180° (180° straight).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub included_deg: Option<Frames<'a>>,
}

#[derive(Serialize)]
pub struct RootJson<'a> {
    pub marker: String,
    pub translation_m: Frames<'a>,
    pub rotation_deg: Frames<'a>,
}

impl Analysis {
    pub fn warnings(&self) -> Vec<String> {
        let mut w: Vec<String> = self
            .trial
            .warnings
            .iter()
            .chain(&self.cleaning.warnings)
            .chain(&self.summary.warnings)
            .chain(&self.release_warnings)
            .cloned()
            .collect();
        // A ball whose 3-D positions after release are no projectile: its release (and the
        // plane's) rests on positions that are wrong somewhere.
        if let Some(f) = self.flight_3d().filter(|f| f.rms_residual_m > FLIGHT_3D_MAX_RMS_M) {
            w.push(format!(
                "the ball's 3-D positions after release miss a projectile by {:.1} cm RMS over {} frames: the release is unreliable (is the ball tracked outside the calibrated volume, or by too few cameras?)",
                100.0 * f.rms_residual_m,
                f.samples
            ));
        }
        w
    }

    fn filter_json(&self) -> FilterJson {
        let axes = ["x", "y", "z"];
        let mut cutoffs_hz = serde_json::Map::new();
        for c in &self.cleaning.cutoffs {
            let mut per = serde_json::Map::new();
            for (d, hz) in c.cutoff_hz.iter().enumerate() {
                per.insert(axes[d].to_string(), hz.map_or(serde_json::Value::Null, serde_json::Value::from));
            }
            cutoffs_hz.insert(c.marker.clone(), serde_json::Value::Object(per));
        }
        let gcv = (self.cutoff == Cutoff::Gcv).then(|| {
            self.cleaning
                .cutoffs
                .iter()
                .map(|c| {
                    let per: serde_json::Map<String, serde_json::Value> = c
                        .spline
                        .iter()
                        .enumerate()
                        .map(|(d, s)| {
                            let v = s.as_ref().map_or(serde_json::Value::Null, |s| {
                                serde_json::json!({
                                    "half_order": s.half_order.get(),
                                    "lambda_per_sample": s.lambda_per_sample,
                                    "equivalent_cutoff_hz": s.equivalent_cutoff_hz,
                                    "effective_dof": s.effective_dof,
                                    "gcv": s.gcv,
                                    "at_search_edge": s.at_search_edge,
                                })
                            });
                            (axes[d].to_string(), v)
                        })
                        .collect();
                    (c.marker.clone(), serde_json::Value::Object(per))
                })
                .collect()
        });
        let gaps = |g: &[kinanim_signal::trial::GapReport]| {
            g.iter()
                .map(|g| GapJson {
                    marker: g.marker.clone(),
                    first_frame: g.first_frame,
                    last_frame: g.last_frame,
                    frames: g.frames,
                })
                .collect()
        };
        FilterJson {
            mode: match self.cutoff {
                Cutoff::None => "none",
                Cutoff::Auto => "auto",
                Cutoff::Hz(_) => "fixed",
                Cutoff::Gcv => "gcv",
            },
            convention: self.cleaning.convention.map(|c| c.name()),
            cutoffs_hz,
            gcv,
            filled_gaps: gaps(&self.cleaning.filled_gaps),
            unfilled_gaps: gaps(&self.cleaning.unfilled_gaps),
        }
    }

    /// The ball's flight in space for a 3-D trial with a tracked ball and a release: see
    /// [`Flight3dJson`].
    pub fn flight_3d(&self) -> Option<Flight3dJson> {
        let r = self.release.as_ref()?;
        if self.trial.dims != 3 {
            return None;
        }
        let ball = &self.trial.markers[ball_index(&self.trial)?];
        let o = self.chain.orientation();
        // Gravity is down the lab's up axis (the file's, else y), whatever the picture plane.
        let up = self.trial.up_axis.as_ref().map_or(kinanim_core::SignedAxis::Y, |(a, _)| *a).unit();
        let right = if o.flip_x { o.h.map(|c| -c) } else { o.h };
        let toward = [
            right[1] * up[2] - right[2] * up[1],
            right[2] * up[0] - right[0] * up[2],
            right[0] * up[1] - right[1] * up[0],
        ];
        let g = kinanim_ball::G_M_PER_S2;
        // The frames the plane's release instant fits: R+1 to R+K+1.
        let last = (r.index + self.release_options.fit_frames.max(2) + 1).min(self.trial.n_frames().saturating_sub(1));
        // (t from the release instant, position) for each present sample after R.
        let samples: Vec<(f64, [f64; 3])> = (r.index + 1..=last)
            .filter(|&i| ball.is_present(i))
            .map(|i| (i as f64 / self.trial.sample_rate_hz - r.time_s, ball.positions_m[i]))
            .collect();
        if samples.len() < 3 {
            return None;
        }
        // Per axis: p(t) + ½ g up t² = p0 + v t, by least squares.
        let n = samples.len() as f64;
        let (st, stt) = samples.iter().fold((0.0, 0.0), |(a, b), (t, _)| (a + t, b + t * t));
        let det = n * stt - st * st;
        if !(det.abs() > 1e-15) {
            return None;
        }
        let mut p0 = [0.0; 3];
        let mut v = [0.0; 3];
        for k in 0..3 {
            let y = |t: f64, p: &[f64; 3]| p[k] + 0.5 * g * up[k] * t * t;
            let (sy, sty) = samples.iter().fold((0.0, 0.0), |(a, b), (t, p)| (a + y(*t, p), b + t * y(*t, p)));
            v[k] = (n * sty - st * sy) / det;
            p0[k] = (sy - v[k] * st) / n;
        }
        let rms = (samples
            .iter()
            .map(|(t, p)| (0..3).map(|k| (p0[k] + v[k] * t - 0.5 * g * up[k] * t * t - p[k]).powi(2)).sum::<f64>())
            .sum::<f64>()
            / n)
            .sqrt();
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let speed = dot(v, v).sqrt();
        let at = |t: f64| -> [f64; 3] { std::array::from_fn(|k| p0[k] + v[k] * t - 0.5 * g * up[k] * t * t) };
        let outcome = self.release_options.target.and_then(|target| {
            // The crossing: the first t > 0 where the flight reaches the plane.
            let t = match target.plane {
                kinanim_ball::TargetPlane::Vertical => {
                    // Flying toward the wall, from before it.
                    let (x0, vx) = (dot(p0, right), dot(v, right));
                    let t = (target.x_m - x0) / vx;
                    (vx > 0.0 && x0 < target.x_m && t > 0.0).then_some(t)?
                }
                kinanim_ball::TargetPlane::Horizontal => {
                    // y0 + vy t − ½ g t² = target y, the later root (coming down).
                    let (y0, vy) = (dot(p0, up), dot(v, up));
                    let disc = vy * vy + 2.0 * g * (y0 - target.y_m);
                    (disc >= 0.0).then_some(())?;
                    let t = (vy + disc.sqrt()) / g;
                    (t > 0.0).then_some(t)?
                }
            };
            let c = at(t);
            let (along, height, lateral) = (dot(c, right), dot(c, up), dot(c, toward));
            let miss = match target.plane {
                kinanim_ball::TargetPlane::Vertical => height - target.y_m,
                kinanim_ball::TargetPlane::Horizontal => along - target.x_m,
            };
            Some(Outcome3dJson {
                crossing_m: c,
                flight_time_s: t,
                miss_m: miss,
                lateral_miss_m: lateral,
                distance_m: miss.hypot(lateral),
            })
        });
        Some(Flight3dJson {
            outcome,
            position_m: p0,
            velocity_m_per_s: v,
            speed_m_per_s: speed,
            elevation_deg: (dot(v, up) / speed).clamp(-1.0, 1.0).asin().to_degrees(),
            azimuth_deg: dot(v, toward).atan2(dot(v, right)).to_degrees(),
            height_m: dot(p0, up),
            samples: samples.len(),
            rms_residual_m: rms,
        })
    }

    fn release_json(&self) -> Option<(ReleaseJson, Option<OutcomeJson>)> {
        let r = self.release.as_ref()?;
        let filtered = self.cutoff != Cutoff::None;
        let gravity = if self.release_options.gravity == Gravity::Free { "free" } else { "fixed" };
        let release = ReleaseJson {
            flight_3d: self.flight_3d(),
            frame: self.trial.frame_numbers[r.index],
            time_s: self.trial.start_time_s + r.time_s,
            frame_time_s: self.trial.time_s(r.index),
            detection: r.detection.name(),
            method: r.method.name(),
            g_fit_m_per_s2: r.gravity.as_ref().map(|g| g.g_fit_m_per_s2),
            chosen: EstimateJson::new(&r.state),
            estimators: EstimatorsJson {
                paper: r.paper.map(|(s, marker)| EstimateJson::new(&s).with("marker", marker)),
                fit: r.fit.map(|f| {
                    EstimateJson::new(&f.state)
                        .with("gravity", gravity)
                        .with("g_m_per_s2", f.g_m_per_s2)
                        .with("rms_residual_m", f.rms_residual_m)
                        .with("samples", f.samples)
                }),
                finger: r
                    .finger
                    .map(|s| EstimateJson::new(&s).with("positions", if filtered { "filtered" } else { "raw" })),
            },
        };
        let outcome = self.release_options.target.map(|t| OutcomeJson {
            miss_m: r.outcome.map(|o| o.miss_m),
            flight_time_s: r.outcome.map(|o| o.flight_time_s),
            g_fit_m_per_s2: r.gravity.as_ref().map(|g| g.g_fit_m_per_s2),
            target: TargetJson {
                x_m: t.x_m,
                y_m: t.y_m,
                plane: match t.plane {
                    kinanim_ball::TargetPlane::Vertical => "vertical",
                    kinanim_ball::TargetPlane::Horizontal => "horizontal",
                },
            },
        });
        Some((release, outcome))
    }

    pub fn report(&self) -> Report<'_> {
        let c = &self.chain;
        let o = c.orientation();
        let (release, outcome) = match self.release_json() {
            Some((r, o)) => (Some(r), o),
            None => (None, None),
        };
        let mut rms = serde_json::Map::new();
        for (name, e) in c.names().iter().zip(&self.summary.reconstruction_rms_m) {
            rms.insert(name.clone(), opt(*e).map_or(serde_json::Value::Null, serde_json::Value::from));
        }
        let frames = |which| Frames { chain: c, trial: &self.trial, which };
        let in_space = self.trial.dims == 3;
        Report {
            file: self.path.display().to_string(),
            frames: self.trial.n_frames(),
            sample_rate_hz: self.trial.sample_rate_hz,
            source_unit: self.trial.source_unit.symbol().to_string(),
            markers: self.file_markers.clone(),
            model: c.model().to_string(),
            side: c.side().map(|s| s.name()),
            chain_labels: c.labels().to_vec(),
            plane: PlaneJson {
                axes: kinanim_kinematics::plane::axes_name(o),
                rule: c.plane_rule().to_string(),
                h: o.h,
                v: o.v,
                normal: o.normal,
                flip_x: o.flip_x,
            },
            segments: c
                .segments()
                .iter()
                .zip(&self.summary.segments)
                .enumerate()
                .map(|(s, (name, st))| SegmentJson {
                    name: name.clone(),
                    from: c.names().get(s).cloned().unwrap_or_default(),
                    to: c.names().get(s + 1).cloned().unwrap_or_default(),
                    length_mean_m: opt(st.length_m.0),
                    length_sd_m: opt(st.length_m.1),
                    angle_deg: frames(Which::Direction(s)),
                    length_3d_mean_m: st.length_3d_m.map(|l| opt(l.0)),
                    length_3d_sd_m: st.length_3d_m.map(|l| opt(l.1)),
                })
                .collect(),
            joints: c
                .clinical()
                .iter()
                .enumerate()
                .map(|(j, rule)| JointJson {
                    name: c.joint_name(j).to_string(),
                    neutral: match rule.neutral {
                        kinanim_kinematics::Neutral::Straight => "straight",
                        kinanim_kinematics::Neutral::Aligned => "aligned",
                        kinanim_kinematics::Neutral::Perpendicular => "perpendicular",
                    },
                    flexion_sense: match rule.flexion {
                        kinanim_kinematics::Turn::Clockwise => "clockwise",
                        kinanim_kinematics::Turn::Counterclockwise => "counterclockwise",
                    },
                    alpha_deg: frames(Which::Alpha(j)),
                    theta_deg: frames(Which::Theta(j)),
                    flexion_deg: frames(Which::Flexion(j)),
                    included_deg: in_space.then(|| frames(Which::Included(j))),
                })
                .collect(),
            root: RootJson {
                marker: c.chain().first().cloned().unwrap_or_default(),
                translation_m: frames(Which::Translation),
                rotation_deg: frames(Which::Rotation),
            },
            reconstruction_rms_m: rms,
            filter: self.filter_json(),
            release,
            outcome,
            warnings: self.warnings(),
        }
    }

    /// Every series of the kinematics kept (for pictures and exports; the report and the
    /// angles CSV compute them as they write them).
    pub fn kinematics(&self) -> Result<Kinematics, InputError> {
        self.chain
            .kinematics(&self.trial)
            .map_err(|source| InputError::Kinematics { path: self.path.clone(), source: Box::new(source) })
    }

    /// The animation character of this trial: skeleton, motion, the ball's path, the markers.
    pub fn character(&self) -> Result<kinanim_export::Character, InputError> {
        self.character_of(&self.kinematics()?)
    }

    /// [`Analysis::character`] from the kinematics kept.
    fn character_of(&self, k: &Kinematics) -> Result<kinanim_export::Character, InputError> {
        if k.segments.is_empty() {
            return Err(InputError::Usage {
                path: self.path.clone(),
                message: format!("model {:?} has no segments: nothing to animate (analyze it instead)", k.model),
            });
        }
        let (skeleton, motion) = kinanim_export::from_kinematics(k, self.trial.sample_rate_hz)
            .map_err(|e| InputError::Usage { path: self.path.clone(), message: e.to_string() })?;
        let finger = k.points_m.last().map(Vec::as_slice).unwrap_or(&[]);
        // A 3-D trial's ball in depth: the tracked ball's, the finger's, the flight's.
        let o = &k.orientation;
        let ball_depth: Option<Vec<f64>> = ball_index(&self.trial).filter(|_| self.trial.dims == 3).map(|b| {
            self.trial.markers[b].positions_m.iter().map(|&p| kinanim_kinematics::plane::depth_point(o, p)).collect()
        });
        let flight = self.flight_3d();
        let ball_m = self.release.as_ref().map(|r| {
            let fs = self.trial.sample_rate_hz;
            let state_time_s = r.state_time_s(fs);
            let depth = match (&k.depth_m, &flight) {
                (Some(d), Some(f)) => {
                    let vz = kinanim_kinematics::plane::depth_point(o, f.velocity_m_per_s);
                    // The flight's position is at the release instant; the state's time may be R's.
                    let dt = state_time_s - r.time_s;
                    d.last().map(|finger_m| kinanim_export::BallDepth {
                        finger_m,
                        tracked_m: ball_depth.as_deref(),
                        at_release_m: kinanim_kinematics::plane::depth_point(o, f.position_m) + vz * dt,
                        velocity_m_per_s: vz,
                    })
                }
                // No flight in space (the finger's release, no tracked ball): the finger's depth
                // and its depth velocity (central difference) at the release frame.
                (Some(d), None) => d.last().map(|finger_m| {
                    let z = kinanim_export::hold(finger_m);
                    let i = r.index.min(z.len().saturating_sub(1));
                    let (a, b) = (i.saturating_sub(1), (i + 1).min(z.len().saturating_sub(1)));
                    let vz = if b > a { (z[b] - z[a]) * fs / (b - a) as f64 } else { 0.0 };
                    kinanim_export::BallDepth {
                        finger_m,
                        tracked_m: ball_depth.as_deref(),
                        at_release_m: z[i] + vz * (state_time_s - i as f64 / fs),
                        velocity_m_per_s: vz,
                    }
                }),
                _ => None,
            };
            kinanim_export::ball_track(
                finger,
                self.ball_m.as_deref(),
                r.index,
                &r.state,
                state_time_s,
                fs,
                self.release_options.target.as_ref(),
                depth.as_ref(),
            )
        });
        let markers_m = kinanim_export::chain_markers(k, &skeleton);
        let name = self.path.file_stem().and_then(|s| s.to_str()).unwrap_or("trial").to_string();
        Ok(kinanim_export::Character {
            name,
            skeleton,
            motion,
            ball_m,
            release_index: self.release.as_ref().map(|r| r.index),
            markers_m,
        })
    }

    /// Per-frame angles as CSV, after a `# kinanim angles` line:
    /// `frame,time_s,<joint>_alpha_deg,<joint>_theta_deg,<joint>_flexion_deg,…,<segment>_angle_deg,…,root_dx_m,root_dy_m,root_rotation_deg`.
    pub fn angles_csv(&self) -> String {
        let mut bytes = Vec::new();
        // Writing to memory cannot fail.
        let _ = self.write_angles_csv(&mut bytes);
        String::from_utf8(bytes).unwrap_or_default()
    }

    /// [`Analysis::angles_csv`] written as it is computed, a block of frames at a time.
    pub fn write_angles_csv(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        let c = &self.chain;
        let n_joint = c.n_joints();
        let mut s = String::from("# kinanim angles\nframe,time_s");
        for name in (0..n_joint).map(|j| c.joint_name(j)) {
            s.push_str(&format!(",{0}_alpha_deg,{0}_theta_deg,{0}_flexion_deg", name));
        }
        for g in c.segments() {
            s.push_str(&format!(",{}_angle_deg", g));
        }
        s.push_str(",root_dx_m,root_dy_m,root_rotation_deg\n");
        w.write_all(s.as_bytes())?;
        let width = 3 * n_joint + c.segments().len() + 3;
        let fill = |b: &kinanim_kinematics::Block, out: &mut Vec<f64>| {
            for k in 0..b.len() {
                for j in 0..n_joint {
                    out.extend([b.alpha_rad(j)[k], b.theta_rad(j)[k], b.flexion_rad(j)[k]].map(f64::to_degrees));
                }
                out.extend((0..c.segments().len()).map(|g| b.direction_rad(g)[k].to_degrees()));
                let t = b.translation_m()[k];
                out.extend([t[0], t[1], b.rotation_rad()[k].to_degrees()]);
            }
        };
        let mut i = 0;
        c.values_ahead(&self.trial, Want::ALL, fill, |values| {
            s.clear();
            for row in values.chunks_exact(width) {
                s.push_str(&format!("{},{}", self.trial.frame_numbers[i], kinanim_io::fmt_f64(self.trial.time_s(i))));
                for v in row {
                    s.push(',');
                    s.push_str(&kinanim_io::fmt_f64(*v));
                }
                s.push('\n');
                i += 1;
            }
            w.write_all(s.as_bytes())
        })
    }
}

/// A per-frame series of the report, computed from the trial as it is written.
#[derive(Clone, Copy, Debug)]
enum Which {
    Direction(usize),
    Alpha(usize),
    Theta(usize),
    Flexion(usize),
    Included(usize),
    Translation,
    Rotation,
}

/// One series of [`Report`]: degrees per frame (the translation in metres, `[x, y]`), null
/// where missing; serialized straight from [`Chain::blocks`], never held.
pub struct Frames<'a> {
    chain: &'a Chain,
    trial: &'a Trial,
    which: Which,
}

impl Serialize for Frames<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let want = match self.which {
            Which::Direction(s) => Want::NONE.direction(s),
            Which::Alpha(j) | Which::Theta(j) | Which::Flexion(j) => Want::NONE.joint(j),
            Which::Included(_) => Want::NONE.in_space(),
            Which::Translation => Want::NONE,
            Which::Rotation => Want::NONE.rotation(),
        };
        let mut seq = serializer.serialize_seq(Some(self.chain.n_frames()))?;
        let which = self.which;
        let fill = |b: &kinanim_kinematics::Block, out: &mut Vec<f64>| match which {
            Which::Direction(s) => out.extend_from_slice(b.direction_rad(s)),
            Which::Alpha(j) => out.extend_from_slice(b.alpha_rad(j)),
            Which::Theta(j) => out.extend_from_slice(b.theta_rad(j)),
            Which::Flexion(j) => out.extend_from_slice(b.flexion_rad(j)),
            Which::Included(j) => out.extend_from_slice(b.included_rad(j)),
            Which::Rotation => out.extend_from_slice(b.rotation_rad()),
            Which::Translation => out.extend(b.translation_m().iter().flatten()),
        };
        self.chain.values_ahead(self.trial, want, fill, |values| match which {
            Which::Translation => values.chunks_exact(2).try_for_each(|t| {
                seq.serialize_element(&(t[0].is_finite() && t[1].is_finite()).then_some([t[0], t[1]]))
            }),
            _ => values.iter().try_for_each(|a| seq.serialize_element(&deg(*a))),
        })?;
        seq.end()
    }
}

/// The target of a set of trials: the first one's that has one.
pub fn session_target(analyses: &[Analysis]) -> Option<kinanim_ball::Target> {
    analyses.iter().find_map(|a| a.release_options.target)
}

impl Analysis {
    /// The picture's axes in the lab, in words: `right = -x, up = +z, seen from +y`.
    pub fn plane_words(&self) -> String {
        let o = self.chain.orientation();
        let axis = |u: [f64; 3]| -> String {
            match (0..3).find(|&a| u[a].abs() == 1.0) {
                Some(a) => format!("{}{}", if u[a] < 0.0 { "-" } else { "+" }, ["x", "y", "z"][a]),
                None => format!("({:.3}, {:.3}, {:.3})", u[0], u[1], u[2]),
            }
        };
        let h = if o.flip_x { o.h.map(|c| -c) } else { o.h };
        format!("right = {}, up = {}, seen from {}", axis(h), axis(o.v), axis(o.normal))
    }

    /// What pictures need of this trial; `block` is its practice block (1-based).
    pub fn view(&self, block: usize) -> Result<kinanim_render::TrialView, InputError> {
        let k = &self.kinematics()?;
        Ok(kinanim_render::TrialView {
            character: self.character_of(k)?,
            block,
            sample_rate_hz: self.trial.sample_rate_hz,
            joint_names: k.joints.iter().map(|j| j.name.clone()).collect(),
            theta_deg: k.joints.iter().map(|j| j.theta_rad.iter().map(|v| v.to_degrees()).collect()).collect(),
            alpha_deg: k.joints.iter().map(|j| j.alpha_rad.iter().map(|v| v.to_degrees()).collect()).collect(),
            flexion_deg: k.joints.iter().map(|j| j.flexion_rad.iter().map(|v| v.to_degrees()).collect()).collect(),
            segment_names: k.segments.iter().map(|s| s.name.clone()).collect(),
            segment_lengths_m: k.segments.iter().map(|s| s.lengths_m.clone()).collect(),
            release: self.release.as_ref().map(|r| kinanim_render::ReleaseView {
                index: r.index,
                frame: self.trial.frame_numbers[r.index],
                speed_m_per_s: r.state.speed_m_per_s(),
                angle_deg: r.state.angle_rad().to_degrees(),
                height_m: r.state.position_m[1],
                x_m: r.state.position_m[0],
                miss_m: r.outcome.map_or(f64::NAN, |o| o.miss_m),
                flight_time_s: r.outcome.map_or(f64::NAN, |o| o.flight_time_s),
            }),
            video: None,
        })
    }
}
