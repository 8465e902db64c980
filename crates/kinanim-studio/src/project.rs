//! A studio project: the markers digitized and tracked on one video, its calibration, and
//! what they give — the trial in lab metres, its analysis for the page, and the exports.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use kinanim_core::{LengthUnit, Marker, Provenance, Trial};
use kinanim_pipeline::analysis::{analyze_trial, AnalyzeSettings, ReleaseSettings};
use kinanim_pipeline::Analysis;
use kinanim_video::plane::{Calibration, CalibrationReport, PlaneFile};
use serde::{Deserialize, Serialize};

/// The ball's samples are kept under this name, beside the model's markers.
pub const BALL: &str = "ball";

/// A project: the markers digitized on one video, saved as `VIDEO.kinanim.json` beside it (or
/// under `--project DIR`).
///
/// ```text
/// { "kinanim_project": 1, "revision": n, "video": file name, "model": "arm5" or a TOML
///   model's path inside the folder, "markers": [names],
///   "samples": { name: [[frame, u_px, v_px, "manual" | "tracked"], …] },
///   "calibration": PLANE.json's fields, "release_from": "ball" | "finger",
///   "known_points": [{ "u_px", "v_px", "x_m", "y_m" }, …] (fewer than four) }
/// ```
/// Pixels are the video's: u right, v down, the top-left pixel's centre at (0, 0). `samples`
/// may hold `ball` beside the markers: the ball as tracked (or placed by hand). `revision`
/// counts the saves: a save based on an older revision than the file's is another tab's or
/// program's, and replaces it with a warning (last write wins).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Project {
    pub kinanim_project: u32,
    #[serde(default)]
    pub revision: u64,
    pub video: String,
    pub model: String,
    pub markers: Vec<String>,
    pub samples: BTreeMap<String, Vec<(u64, f64, f64, String)>>,
    /// The plane's calibration, as PLANE.json holds it (`kinanim track --calibration` reads
    /// that file's fields).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<PlaneFile>,
    /// Where the release is found: from the tracked ball (the default; no release without
    /// one) or the finger's peak speed (the paper's way, without a ball).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_from: Option<ReleaseFrom>,
    /// Points of known position clicked so far, kept while there are fewer than the four a
    /// homography needs (the calibration holds them once there are four).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub known_points: Vec<kinanim_video::plane::KnownPoint>,
}

/// Where the release is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReleaseFrom {
    Ball,
    Finger,
}

/// The largest frame number a project may name (a day at 240 frames/s).
const MAX_FRAME: u64 = 240 * 86_400;

impl Project {
    /// Whether it is one this studio writes: version 1, a calibration that calibrates, known
    /// markers, finite pixels, one sample per marker and frame, a known provenance. Returns
    /// what the calibration reports (its scale and uncertainty), if it has one.
    pub fn check(&self) -> Result<Option<CalibrationReport>, String> {
        if self.kinanim_project != 1 {
            return Err(format!("kinanim_project {}: this studio reads version 1", self.kinanim_project));
        }
        let report = match &self.calibration {
            Some(c) => Some(c.calibration().map_err(|e| format!("the calibration: {e}"))?.1),
            None => None,
        };
        if self.known_points.iter().any(|p| ![p.u_px, p.v_px, p.x_m, p.y_m].iter().all(|x| x.is_finite())) {
            return Err("a known point's pixel and position must be numbers".into());
        }
        let names: BTreeSet<&str> = self.markers.iter().map(String::as_str).collect();
        if names.len() != self.markers.len() || names.contains(BALL) {
            return Err("the markers must have different names, none of them `ball`".into());
        }
        for (name, samples) in &self.samples {
            if !(names.contains(name.as_str()) || name == BALL) {
                return Err(format!("samples of {name:?}, which is not one of the markers"));
            }
            let mut frames = BTreeSet::new();
            for (frame, u, v, src) in samples {
                if !(u.is_finite() && v.is_finite()) {
                    return Err(format!("{name}, frame {frame}: the pixel must be two numbers"));
                }
                if !matches!(src.as_str(), "manual" | "tracked") {
                    return Err(format!("{name}, frame {frame}: {src:?} is neither manual nor tracked"));
                }
                if *frame > MAX_FRAME {
                    return Err(format!("{name}, frame {frame}: past any video's end"));
                }
                if !frames.insert(*frame) {
                    return Err(format!("{name}: frame {frame} twice"));
                }
            }
        }
        Ok(report)
    }

    /// The frames a trial of this project spans: the video's, and every sampled frame.
    fn frames(&self, video_frames: Option<usize>) -> usize {
        let last = self.samples.values().flatten().map(|s| s.0.saturating_add(1)).max().unwrap_or(0);
        usize::try_from(last).unwrap_or(usize::MAX).max(video_frames.unwrap_or(0))
    }

    /// The trial in lab metres: frame k of the video is frame k of the trial, at the video's
    /// rate; the model's markers in order, then `ball` if it has samples; each sample `manual`
    /// or `tracked` as the project says, missing where there is none.
    pub fn to_trial(&self, c: &Calibration, rate_hz: f64, video_frames: Option<usize>) -> Result<Trial, String> {
        let n = self.frames(video_frames);
        if n == 0 {
            return Err("nothing digitized yet".into());
        }
        if let Some(have) = video_frames.filter(|&have| n > have) {
            return Err(format!("frame {}: the video has {have} frames", n - 1));
        }
        if n as u64 > MAX_FRAME {
            return Err(format!("frame {}: past any video's end", n - 1));
        }
        let mut names: Vec<&str> = self.markers.iter().map(String::as_str).collect();
        if self.samples.get(BALL).is_some_and(|s| !s.is_empty()) {
            names.push(BALL);
        }
        let markers = names
            .iter()
            .map(|&name| {
                let mut positions = vec![[f64::NAN; 3]; n];
                let mut src = vec![Provenance::Missing; n];
                for (frame, u, v, s) in self.samples.get(name).into_iter().flatten() {
                    let [x, y] = c.to_lab(*u, *v);
                    positions[*frame as usize] = [x, y, 0.0];
                    src[*frame as usize] = if s == "manual" { Provenance::Manual } else { Provenance::Tracked };
                }
                let mut m = Marker::from_raw(name, name, positions);
                for (p, s) in m.provenance.iter_mut().zip(src) {
                    if *p != Provenance::Missing {
                        *p = s;
                    }
                }
                m
            })
            .collect();
        Trial::new(2, rate_hz, (0..n as i64).collect(), 0.0, markers, LengthUnit::Metre)
            .map_err(|e| format!("the project's trial: {e}"))
    }
}

/// A project analysed: what the page shows and the report draws.
pub struct Analysed {
    pub analysis: Analysis,
    pub calibration: Calibration,
}

/// The project's trial analysed with `analyze`'s defaults and the project's model; `video`
/// names the trial (its outputs are named from it).
pub fn analyse(
    project: &Project,
    model: kinanim_kinematics::Model,
    video: &Path,
    rate_hz: f64,
    video_frames: Option<usize>,
) -> Result<Analysed, String> {
    let Some(plane) = &project.calibration else {
        return Err("calibrate first: the stick and its length, and the origin".into());
    };
    let (calibration, _) = plane.calibration()?;
    let trial = project.to_trial(&calibration, rate_hz, video_frames)?;
    let settings = AnalyzeSettings {
        model,
        auto_model: false,
        release: ReleaseSettings {
            from_finger: project.release_from == Some(ReleaseFrom::Finger),
            ..Default::default()
        },
        ..Default::default()
    };
    let analysis = analyze_trial(video, trial, &settings).map_err(|e| e.to_string())?;
    Ok(Analysed { analysis, calibration })
}

fn finite(p: [f64; 2]) -> Option<[f64; 2]> {
    (p[0].is_finite() && p[1].is_finite()).then_some(p)
}

fn opt(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// What the page draws and lists, as JSON: per frame the figure's joints and the ball in the
/// video's pixels, the angles (degrees, null where missing), the release and the ball's flight
/// from it (pixels, to the floor y = 0 or 3 s), and `analyze`'s JSON summary.
pub fn live_json(a: &Analysed) -> Result<serde_json::Value, String> {
    let an = &a.analysis;
    let view = an.view(1).map_err(|e| e.to_string())?;
    let o = &an.chain.orientation();
    let right = if o.flip_x { o.h.map(|c| -c) } else { o.h };
    let up = o.v;
    // The picture plane's (right, up) → lab (x, y) → the video's pixel.
    let to_pixel = |p: [f64; 2]| -> Option<[f64; 2]> {
        let lab = [p[0] * right[0] + p[1] * up[0], p[0] * right[1] + p[1] * up[1]];
        finite(a.calibration.to_pixel(lab[0], lab[1]))
    };
    let ch = &view.character;
    let frames = ch.motion.n_frames();
    let figure: Vec<Option<Vec<[f64; 2]>>> = (0..frames)
        .map(|i| ch.skeleton.world_positions(&ch.motion, i).iter().map(|p| to_pixel([p[0], p[1]])).collect())
        .collect();
    let ball: Option<Vec<Option<[f64; 2]>>> =
        ch.ball_m.as_ref().map(|b| b.iter().map(|p| to_pixel([p[0], p[1]])).collect());
    let series =
        |s: &[Vec<f64>]| -> Vec<Vec<Option<f64>>> { s.iter().map(|j| j.iter().map(|&v| opt(v)).collect()).collect() };
    let (release, flight) = match &an.release {
        Some(r) => {
            let floor = kinanim_ball::Target { x_m: 0.0, y_m: 0.0, plane: kinanim_ball::TargetPlane::Horizontal };
            let g = kinanim_ball::G_M_PER_S2;
            let t_end = kinanim_ball::outcome(&r.state, &floor, g).map_or(3.0, |c| c.flight_time_s.min(3.0));
            let flight: Vec<Option<[f64; 2]>> =
                (0..=60).map(|k| to_pixel(r.state.position_after(t_end * k as f64 / 60.0, g))).collect();
            let release = serde_json::json!({
                "index": r.index,
                "frame": an.trial.frame_numbers.get(r.index),
                "time_s": r.time_s,
                "speed_m_per_s": r.state.speed_m_per_s(),
                "angle_deg": r.state.angle_rad().to_degrees(),
                "height_m": r.state.position_m[1],
                "x_m": r.state.position_m[0],
                "detection": format!("{:?}", r.detection).to_lowercase(),
                "method": format!("{:?}", r.method).to_lowercase(),
                "flight_s": t_end,
            });
            (release, flight)
        }
        None => (serde_json::Value::Null, Vec::new()),
    };
    Ok(serde_json::json!({
        "frames": frames,
        "rate_hz": an.trial.sample_rate_hz,
        "joints": view.joint_names,
        "alpha_deg": series(&view.alpha_deg),
        "flexion_deg": series(&view.flexion_deg),
        "theta_deg": series(&view.theta_deg),
        "segments": view.segment_names,
        "segment_lengths_m": series(&view.segment_lengths_m),
        "figure_px": figure,
        "ball_px": ball,
        "release": release,
        "flight_px": flight,
        "summary": an.report(),
        "warnings": an.warnings(),
    }))
}

/// What the studio exports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Export {
    Csv,
    Trc,
    C3d,
    Report,
}

impl Export {
    pub fn parse(s: &str) -> Option<Export> {
        Some(match s {
            "csv" => Export::Csv,
            "trc" => Export::Trc,
            "c3d" => Export::C3d,
            "report" | "html" => Export::Report,
            _ => return None,
        })
    }

    /// The exported file beside the project: `VIDEO.kinanim.csv` and so on (the video's whole
    /// name, as the project's), a name no other tool writes, so an export never replaces
    /// another tool's file nor another video's export.
    pub fn file(self, folder: &Path, video: &Path) -> PathBuf {
        let stem = video.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "video".into());
        let ext = match self {
            Export::Csv => "csv",
            Export::Trc => "trc",
            Export::C3d => "c3d",
            Export::Report => "html",
        };
        folder.join(format!("{stem}.kinanim.{ext}"))
    }
}

/// The bytes of an export: the trial in metres (CSV with each sample's provenance in
/// `NAME_src`; TRC and C3D in metres, z = 0) or the report with the video under the figure.
pub fn export_bytes(a: &Analysed, what: Export, video: &Path) -> Result<Vec<u8>, String> {
    let trial = &a.analysis.trial;
    Ok(match what {
        Export::Csv => kinanim_io::csv::to_bytes(trial),
        Export::Trc => kinanim_io::trc::to_bytes(trial),
        Export::C3d => kinanim_io::c3d_write::to_bytes(trial),
        Export::Report => report_html(a, video)?.into_bytes(),
    })
}

/// The report of the project's trial, its video under the figure.
pub fn report_html(a: &Analysed, video: &Path) -> Result<String, String> {
    let an = &a.analysis;
    let mut session = kinanim_pipeline::view::session_view(std::slice::from_ref(an), 30).map_err(|e| e.to_string())?;
    let backdrop =
        kinanim_pipeline::pictures::video_backdrop(video, an, &a.calibration, &|_, _| {}).map_err(|e| e.to_string())?;
    if let Some(t) = session.trials.first_mut() {
        t.video = Some(backdrop);
    }
    let name = video.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let options =
        kinanim_render::report::ReportOptions { title: format!("kinanim studio: {name}"), ..Default::default() };
    Ok(kinanim_render::report::report_html(&session, &options))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn project() -> Project {
        let mut samples = BTreeMap::new();
        samples.insert(
            "hip".to_string(),
            vec![(0, 10.0, 20.0, "manual".to_string()), (2, 11.0, 21.0, "tracked".to_string())],
        );
        Project {
            kinanim_project: 1,
            revision: 0,
            video: "a.mp4".into(),
            model: "arm5".into(),
            markers: vec!["hip".into(), "shoulder".into()],
            samples,
            calibration: None,
            release_from: None,
            known_points: Vec::new(),
        }
    }

    #[test]
    fn a_project_checks_what_it_holds() {
        assert_eq!(project().check(), Ok(None));
        let mut p = project();
        p.samples.insert("knee".into(), vec![]);
        assert!(p.check().unwrap_err().contains("knee"));
        let mut p = project();
        p.samples.insert(BALL.into(), vec![(1, 1.0, 1.0, "tracked".into())]);
        assert_eq!(p.check(), Ok(None), "the ball beside the markers");
        let mut p = project();
        p.markers.push(BALL.into());
        assert!(p.check().is_err(), "a marker named ball");
        let mut p = project();
        p.samples.get_mut("hip").unwrap().push((0, 1.0, 1.0, "manual".into()));
        assert!(p.check().unwrap_err().contains("twice"));
        let mut p = project();
        p.samples.get_mut("hip").unwrap()[0].3 = "guessed".into();
        assert!(p.check().is_err());
        let mut p = project();
        p.samples.get_mut("hip").unwrap()[0].0 = u64::MAX;
        assert!(p.check().is_err(), "a frame no trial could hold");
    }

    /// Regression: serde_json's default float parsing is off by one unit in the last place
    /// for some numbers, so a saved click came back moved (`float_roundtrip` is on).
    #[test]
    fn regression_a_project_read_back_holds_every_bit_of_its_clicks() {
        let mut state = 0x5eed_u64;
        let mut p = project();
        let hip = p.samples.get_mut("hip").unwrap();
        hip.clear();
        for frame in 0..20_000 {
            // SplitMix64, two pixels in [0, 2000) with every bit of the mantissa used.
            let mut next = || {
                state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                (z ^ (z >> 31)) as f64 / u64::MAX as f64 * 2000.0
            };
            hip.push((frame, next(), next(), "manual".into()));
        }
        let text = serde_json::to_string(&p).unwrap();
        let back: Project = serde_json::from_str(&text).unwrap();
        assert!(back == p, "a click changed on the way back");
    }

    #[test]
    fn the_trial_keeps_each_samples_provenance_and_the_calibrations_metres() {
        let c = Calibration::similarity(100.0, [0.0, 200.0], [1.0, 0.0]).unwrap();
        let t = project().to_trial(&c, 30.0, Some(4)).unwrap();
        assert_eq!(t.frame_numbers, [0, 1, 2, 3]);
        assert_eq!(t.markers.len(), 2, "no ball without its samples");
        let hip = &t.markers[0];
        assert_eq!(hip.provenance, [Provenance::Manual, Provenance::Missing, Provenance::Tracked, Provenance::Missing]);
        // Pixel (10, 20) is 10 px right of the origin and 180 px above it: 0.1 m, 1.8 m (to
        // the rounding of one division by the scale).
        let [x, y, z] = hip.positions_m[0];
        assert!((x - 0.1).abs() < 1e-15 && (y - 1.8).abs() < 1e-15 && z == 0.0, "{x} {y} {z}");
        assert!(hip.positions_m[1].iter().all(|c| c.is_nan()));
        assert!(project().to_trial(&c, 30.0, None).is_ok_and(|t| t.frame_numbers.len() == 3), "to the last sample");
        let mut empty = project();
        empty.samples.clear();
        assert!(empty.to_trial(&c, 30.0, None).is_err());
        assert!(project().to_trial(&c, 30.0, Some(2)).unwrap_err().contains("frame 2"), "past the video's end");
    }
}
