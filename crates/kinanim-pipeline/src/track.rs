//! `kinanim track`: a video's markers (and ball) tracked and calibrated into a trial in metres,
//! or written in pixels.
//!
//! The trial: one marker per model marker (root first) and `ball`, frame numbers from 0 (the
//! video's frame index), each sample `tracked` with the tracker's quality, missing where the
//! marker was not seen. Lab axes from the calibration (x toward the target, y up). The CSV
//! carries each frame's own presentation time in `time_s`.

use std::path::{Path, PathBuf};

use kinanim_core::{LengthUnit, Marker, Provenance, Trial};
use kinanim_video::plane::{Calibration, CalibrationReport};
use kinanim_video::{Tracked, VideoError, VideoOptions};

use crate::analysis::InputError;

/// arm5's segments in proportion (trunk marker to marker, upper arm, forearm, hand: fractions
/// of body height from Drillis & Contini, as Winter reprints them), which tell its chain's
/// root in the first frame.
pub const ARM5_PROPORTIONS: [f64; 4] = [0.288, 0.186, 0.146, 0.108];

/// How a video becomes a trial.
#[derive(Clone, Debug)]
pub struct TrackSettings {
    pub video: VideoOptions,
    /// Pixels into metres; none with `pixels`.
    pub calibration: Option<(Calibration, CalibrationReport)>,
    /// Write image coordinates (`NAME_u`, `NAME_v`) instead of metres.
    pub pixels: bool,
}

/// A tracked video and what it gives.
#[derive(Clone, Debug)]
pub struct TrackRun {
    pub path: PathBuf,
    pub tracked: Tracked,
    /// In metres (none for `pixels`).
    pub trial: Option<Trial>,
    pub calibration: Option<CalibrationReport>,
}

/// Why tracking failed.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    #[error("{0}")]
    Video(#[from] VideoError),
    #[error("{0}")]
    Input(#[from] InputError),
}

/// Tracks `path` and calibrates it.
/// `progress(frames decoded, frames the container states)` after each frame.
pub fn track(
    path: &Path,
    settings: &TrackSettings,
    progress: &dyn Fn(usize, Option<usize>),
) -> Result<TrackRun, TrackError> {
    if settings.calibration.is_none() && !settings.pixels {
        return Err(InputError::Usage {
            path: "--scale".into(),
            message: "no calibration: give --scale PX_PER_M --origin U,V, or --calibration PLANE.json, or --pixels for image coordinates".into(),
        }
        .into());
    }
    let tracked = kinanim_video::track_video(path, &settings.video, progress)?;
    let trial = match (&settings.calibration, settings.pixels) {
        (Some((c, _)), false) => Some(to_trial(&tracked, c)?),
        _ => None,
    };
    Ok(TrackRun {
        path: path.to_path_buf(),
        tracked,
        trial,
        calibration: settings.calibration.as_ref().map(|c| c.1.clone()),
    })
}

fn all_tracks(t: &Tracked) -> impl Iterator<Item = &kinanim_video::track::Track> {
    t.markers.iter().chain(t.ball.iter())
}

/// The tracked samples in lab metres.
pub fn to_trial(t: &Tracked, c: &Calibration) -> Result<Trial, InputError> {
    let n = t.times_s.len();
    let markers = all_tracks(t)
        .map(|tr| {
            let positions: Vec<[f64; 3]> = tr
                .samples
                .iter()
                .map(|s| match s {
                    Some(s) => {
                        let p = c.to_lab(s.u, s.v);
                        [p[0], p[1], 0.0]
                    }
                    None => [f64::NAN; 3],
                })
                .collect();
            let mut m = Marker::from_raw(tr.name.clone(), tr.name.clone(), positions);
            for p in m.provenance.iter_mut() {
                if *p == Provenance::Raw {
                    *p = Provenance::Tracked;
                }
            }
            m.quality = Some(tr.samples.iter().map(|s| s.map_or(f64::NAN, |s| s.quality)).collect());
            m
        })
        .collect();
    let mut trial = Trial::new(
        2,
        t.info.rate_hz,
        (0..n as i64).collect(),
        t.times_s.first().copied().unwrap_or(0.0),
        markers,
        LengthUnit::Metre,
    )
    .map_err(|e| InputError::Usage { path: t.info.path.clone(), message: format!("the tracked trial: {e}") })?;
    trial.warnings = t.warnings.clone();
    Ok(trial)
}

impl TrackRun {
    /// The CSV: metres (`NAME_x`, `NAME_y`, `NAME_q`, `NAME_src`), or pixels (`NAME_u`,
    /// `NAME_v`, `NAME_q`), each frame's time in `time_s`.
    pub fn csv(&self) -> Vec<u8> {
        match &self.trial {
            Some(trial) => kinanim_io::csv::to_bytes_timed(trial, Some(&self.tracked.times_s)),
            None => pixels_csv(&self.tracked),
        }
    }

    /// What `track` prints.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let t = &self.tracked;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{}: {} frames at {:.3} frames/s, {}×{} ({})",
            self.path.display(),
            t.times_s.len(),
            t.info.rate_hz,
            t.width,
            t.height,
            t.info.codec
        );
        let rot = t.info.rotation_deg;
        if rot.abs() > 0.5 {
            let way = if rot > 0.0 { "counterclockwise" } else { "clockwise" };
            let _ = writeln!(out, "  rotated {}° {way}, as the container's display matrix says", rot.abs());
        }
        if let Some(c) = &self.calibration {
            match (c.kind, c.px_per_m_sd, c.residual_rms_m) {
                ("homography", _, Some(rms)) => {
                    let _ = writeln!(
                        out,
                        "  calibration: homography, {:.2} px/m at the origin, known points' residual RMS {:.1} mm",
                        c.px_per_m,
                        1e3 * rms
                    );
                }
                (_, Some(sd), _) => {
                    let _ = writeln!(out, "  calibration: {:.3} ± {:.3} px/m", c.px_per_m, sd);
                }
                _ => {
                    let _ = writeln!(out, "  calibration: {:.3} px/m", c.px_per_m);
                }
            }
        }
        for tr in all_tracks(t) {
            let seen = tr.samples.iter().flatten().count();
            let q: Vec<f64> = tr.samples.iter().flatten().map(|s| s.quality).collect();
            let mean_q = if q.is_empty() { f64::NAN } else { q.iter().sum::<f64>() / q.len() as f64 };
            let sigma: Vec<f64> = tr.samples.iter().flatten().map(|s| s.sigma_px).collect();
            let mean_s = if sigma.is_empty() { f64::NAN } else { sigma.iter().sum::<f64>() / sigma.len() as f64 };
            let _ = writeln!(
                out,
                "  {:<10} {seen:>5} of {} frames, quality {mean_q:.2}, σ {mean_s:.3} px",
                tr.name,
                tr.samples.len()
            );
        }
        if !t.static_spots.is_empty() {
            let spots: Vec<String> = t.static_spots.iter().map(|s| format!("({:.0}, {:.0})", s[0], s[1])).collect();
            let _ = writeln!(out, "  static spots dropped: {}", spots.join(", "));
        }
        out
    }
}

/// Image coordinates: `frame,time_s,NAME_u,NAME_v,NAME_q` (u right, v down, the top-left
/// pixel's centre at 0, 0; empty where missing).
pub fn pixels_csv(t: &Tracked) -> Vec<u8> {
    use std::fmt::Write;
    let f = kinanim_io::fmt_f64;
    let mut out = format!("# kinanim pixels sample_rate_hz={}\nframe,time_s", f(t.info.rate_hz));
    for tr in all_tracks(t) {
        let _ = write!(out, ",{0}_u,{0}_v,{0}_q", tr.name);
    }
    out.push('\n');
    for (i, time) in t.times_s.iter().enumerate() {
        let _ = write!(out, "{i},{}", f(*time));
        for tr in all_tracks(t) {
            match tr.samples.get(i).copied().flatten() {
                Some(s) => {
                    let _ = write!(out, ",{},{},{}", f(s.u), f(s.v), f(s.quality));
                }
                None => out.push_str(",,,"),
            }
        }
        out.push('\n');
    }
    out.into_bytes()
}

/// A trial's markers in pixels, to draw over its video: each sample's video frame index and,
/// per marker, its samples (none where missing).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PixelTrial {
    pub frames: Vec<i64>,
    pub markers: Vec<PixelMarker>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PixelMarker {
    pub name: String,
    pub samples: Vec<Option<PixelSample>>,
}

/// A marker in one frame, pixels (u right, v down), with its quality where known and whether
/// it was placed by hand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelSample {
    pub u_px: f64,
    pub v_px: f64,
    pub quality: Option<f64>,
    pub manual: bool,
}

/// Whether `bytes` are a `--pixels` CSV (its first line `# kinanim pixels …`).
pub fn is_pixel_csv(bytes: &[u8]) -> bool {
    bytes.starts_with(b"# kinanim pixels")
}

/// A `--pixels` CSV (`bytes`, read from `path`) read back ([`pixels_csv`]'s layout:
/// `frame,time_s`, then per marker `NAME_u,NAME_v` and optionally `NAME_q`; empty where
/// missing).
pub fn read_pixel_csv(path: &Path, bytes: &[u8]) -> Result<PixelTrial, InputError> {
    let bad = |line: usize, message: String| InputError::Usage {
        path: path.to_path_buf(),
        message: format!("line {line}: {message}"),
    };
    let text = std::str::from_utf8(bytes).map_err(|e| bad(1, format!("not UTF-8 text ({e})")))?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let Some((h, header)) = lines.next() else { return Err(bad(1, "no header line".into())) };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    if cols.first() != Some(&"frame") {
        return Err(bad(h + 1, format!("expected the header frame,time_s,NAME_u,NAME_v…, found {header:?}")));
    }
    // Each marker: its u, v and (if any) q columns.
    let mut markers: Vec<(String, usize, usize, Option<usize>)> = Vec::new();
    for (i, c) in cols.iter().enumerate() {
        if let Some(name) = c.strip_suffix("_u") {
            let v = cols.iter().position(|d| *d == format!("{name}_v"));
            let Some(v) = v else { return Err(bad(h + 1, format!("{c} has no {name}_v column"))) };
            markers.push((name.to_string(), i, v, cols.iter().position(|d| *d == format!("{name}_q"))));
        }
    }
    if markers.is_empty() {
        return Err(bad(h + 1, "no NAME_u, NAME_v columns: not a --pixels CSV".into()));
    }
    let mut trial = PixelTrial {
        frames: Vec::new(),
        markers: markers.iter().map(|(name, ..)| PixelMarker { name: name.clone(), samples: Vec::new() }).collect(),
    };
    for (n, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != cols.len() {
            return Err(bad(n + 1, format!("{} cells, the header has {}", cells.len(), cols.len())));
        }
        let frame: i64 =
            cells[0].parse().map_err(|_| bad(n + 1, format!("frame {:?} is not a whole number", cells[0])))?;
        let num = |i: usize| -> Result<Option<f64>, InputError> {
            match cells[i] {
                "" => Ok(None),
                c => c
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(Some)
                    .ok_or_else(|| bad(n + 1, format!("{}: {c:?} is not a number", cols[i]))),
            }
        };
        trial.frames.push(frame);
        for ((_, u, v, q), m) in markers.iter().zip(trial.markers.iter_mut()) {
            let quality = match q {
                Some(q) => num(*q)?,
                None => None,
            };
            m.samples.push(match (num(*u)?, num(*v)?) {
                (Some(u_px), Some(v_px)) => Some(PixelSample { u_px, v_px, quality, manual: false }),
                _ => None,
            });
        }
    }
    Ok(trial)
}

/// `--init FILE`: CSV `name,frame,u,v` (a header line, then one click per marker).
pub fn read_init(path: &Path) -> Result<Vec<(String, usize, f64, f64)>, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::Usage { path: path.to_path_buf(), message: e.to_string() })?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || (n == 0 && l.to_ascii_lowercase().starts_with("name")) {
            continue;
        }
        let bad = |what: &str| InputError::Usage {
            path: path.to_path_buf(),
            message: format!("line {}: {what}: {l:?}", n + 1),
        };
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        let [name, frame, u, v] = cells.as_slice() else { return Err(bad("expected name,frame,u,v")) };
        let frame = frame.parse::<usize>().map_err(|_| bad("the frame is not a whole number"))?;
        let (u, v) = match (u.parse::<f64>(), v.parse::<f64>()) {
            (Ok(u), Ok(v)) if u.is_finite() && v.is_finite() => (u, v),
            _ => return Err(bad("u and v must be numbers (pixels)")),
        };
        out.push((name.to_string(), frame, u, v));
    }
    if out.is_empty() {
        return Err(InputError::Usage {
            path: path.to_path_buf(),
            message: "no clicks (expected name,frame,u,v lines)".into(),
        });
    }
    Ok(out)
}
