//! Video in: markers tracked from a camera's own frames and calibrated into metres.
//!
//! - [`source`]: frames decoded in order through the system's ffmpeg, with their times;
//! - [`detect`]: round markers (bright, or of a colour) found and refined to a fraction of a
//!   pixel, each with a quality score and a position uncertainty;
//! - [`assign`]: the Hungarian method (a minimum-cost assignment of tracks to detections);
//! - [`track`]: identities kept by a constant-velocity prediction and one global assignment per
//!   frame under a maximum speed; static spots dropped; the ball tracked by its colour;
//! - [`plane`]: planar calibration (a scale, an origin and a direction, or a homography from
//!   four or more known points) from pixels into lab metres.
//!
//! Pixel convention: `u` to the right, `v` down, the centre of the top-left pixel at (0, 0), so
//! a pixel covers `u ± 0.5`, `v ± 0.5`.

pub mod assign;
pub mod detect;
pub mod plane;
pub mod source;
pub mod track;

use std::path::PathBuf;

/// What can go wrong reading and tracking a video. `NoFfmpeg` and `Io` are the machine's; the
/// rest are the input's.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("reading video needs {program} on PATH (install ffmpeg)")]
    NoFfmpeg { program: &'static str },
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    #[error("{}: not a video kinanim can read: {message}", path.display())]
    NotVideo { path: PathBuf, message: String },
    #[error("{}: frame {frame}: {message}", path.display())]
    Decode { path: PathBuf, frame: usize, message: String },
    #[error("{}: frame {frame}: {message}", path.display())]
    Track { path: PathBuf, frame: usize, message: String },
    #[error("{message}")]
    Usage { message: String },
    #[error("{}: {message}", path.display())]
    Calibration { path: PathBuf, message: String },
}

impl VideoError {
    /// Whether the input (the file, the options) is at fault rather than the machine.
    pub fn is_input(&self) -> bool {
        !matches!(self, VideoError::NoFfmpeg { .. } | VideoError::Io { .. })
    }
}

use std::path::Path;

use detect::{DetectOptions, Detection};
use source::{SourceOptions, TimingCheck};
use track::{Start, Track, TrackOptions};

/// Everything `track` needs.
#[derive(Clone, Debug, PartialEq)]
pub struct VideoOptions {
    pub source: SourceOptions,
    pub markers: DetectOptions,
    /// The ball's look (a colour), or no ball.
    pub ball: Option<DetectOptions>,
    /// The model's marker names, root first.
    pub names: Vec<String>,
    pub start: Start,
    /// The fastest a marker or the ball moves, pixels per second (default: the frame's width
    /// twice a second).
    pub max_speed_px_per_s: Option<f64>,
    /// A frame time further than half a frame from the fixed rate is an error unless allowed.
    pub allow_vfr: bool,
    /// Look for markers in the whole of every frame, not only near where they were seen
    /// between whole looks (every 8th frame): for something that may appear anywhere at once.
    pub look_everywhere: bool,
}

/// A tracked video.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracked {
    pub info: source::VideoInfo,
    pub width: u32,
    pub height: u32,
    /// Each frame's presentation time, seconds.
    pub times_s: Vec<f64>,
    /// How far the times stray from the fixed rate.
    pub timing: TimingCheck,
    pub markers: Vec<Track>,
    pub ball: Option<Track>,
    /// The static spots dropped, pixels.
    pub static_spots: Vec<[f64; 2]>,
    pub warnings: Vec<String>,
}

/// Decodes `path`, finds the markers (and the ball) in every frame, drops static spots and
/// keeps the markers' identities. `progress(frames decoded, frames the container states)` after
/// each frame.
pub fn track_video(
    path: &Path,
    o: &VideoOptions,
    progress: &dyn Fn(usize, Option<usize>),
) -> Result<Tracked, VideoError> {
    let info = source::probe(path, &o.source)?;
    let mut frames = source::open(&info)?;
    // Decoding (ffmpeg, and this reader thread on its pipe) runs ahead of detection by a few
    // frames; the frames' buffers come back to be read into again.
    let (tx, rx) = std::sync::mpsc::sync_channel::<Result<source::Frame, VideoError>>(4);
    let (done_tx, done_rx) = std::sync::mpsc::channel::<Vec<u8>>();
    let reader = std::thread::spawn(move || {
        while let Some(f) = frames.next_into(done_rx.try_recv().unwrap_or_default()) {
            let stop = f.is_err();
            if tx.send(f).is_err() || stop {
                break;
            }
        }
    });
    let result = detect_all(path, &info, rx, done_tx, o, progress);
    let _ = reader.join();
    let (times_s, markers, balls, width, height, timing) = result?;
    finish(path, info, o, times_s, markers, balls, width, height, timing)
}

type Detected = (Vec<f64>, Vec<Vec<Detection>>, Vec<Vec<Detection>>, u32, u32, TimingCheck);

fn detect_all(
    path: &Path,
    info: &source::VideoInfo,
    rx: std::sync::mpsc::Receiver<Result<source::Frame, VideoError>>,
    done: std::sync::mpsc::Sender<Vec<u8>>,
    o: &VideoOptions,
    progress: &dyn Fn(usize, Option<usize>),
) -> Result<Detected, VideoError> {
    let mut times_s = Vec::new();
    let mut markers: Vec<Vec<Detection>> = Vec::new();
    let mut balls: Vec<Vec<Detection>> = Vec::new();
    let (mut width, mut height) = (0, 0);
    let mut timing = TimingCheck::default();
    // The white markers and the ball looked for in one pass over each frame.
    let looks: Vec<DetectOptions> = std::iter::once(o.markers).chain(o.ball).collect();
    let mut detector = detect::Detector::new();
    let mut near = Nearby::new(o.max_speed_px_per_s, info.rate_hz);
    for frame in rx {
        let frame = frame?;
        if times_s.is_empty() {
            (width, height) = (frame.width, frame.height);
        }
        let t0 = times_s.first().copied().unwrap_or(frame.time_s);
        timing.add(frame.index, frame.time_s, t0, info.rate_hz);
        if timing.max_deviation_s > 0.5 / info.rate_hz && !o.allow_vfr {
            return Err(VideoError::Decode {
                path: path.to_path_buf(),
                frame: timing.at_frame,
                message: format!(
                    "the frame times stray {:.1} ms from a fixed {:.3} frames/s (more than half a frame): a variable-rate video; give --allow-vfr to track it anyway",
                    1e3 * timing.max_deviation_s,
                    info.rate_hz
                ),
            });
        }
        times_s.push(frame.time_s);
        let (w, h) = (frame.width as usize, frame.height as usize);
        let areas = if o.look_everywhere { None } else { near.areas(w) };
        let found = detector.detect_rgb_within(&frame.rgb, w, h, &looks, areas.as_deref());
        near.push(&found, w);
        let mut found = found.into_iter();
        markers.push(found.next().unwrap_or_default());
        if let Some(b) = found.next() {
            balls.push(b);
        }
        // The reader may have stopped (at the end): the buffer is then simply dropped.
        let _ = done.send(frame.rgb);
        progress(times_s.len(), info.frames);
    }
    Ok((times_s, markers, balls, width, height, timing))
}

/// Where a frame's markers can be: every [`Nearby::EVERY`]th frame looked at whole, the
/// others only near the latest sighting of everything found, as far as it can have moved
/// since (the tracker's fastest speed times the frames since it was seen, plus twice its
/// radius and a margin). Each detection supersedes one sighting of its own look: the youngest
/// sightings take their nearest detections first, so a marker seen in every frame costs one
/// small area and a hidden one keeps an area that grows until it is seen again (at most
/// [`Nearby::KEEP`] frames; then it is found at a whole look, up to 7 frames late, like
/// something new far from every sighting).
struct Nearby {
    max_speed_px_per_s: Option<f64>,
    rate_hz: f64,
    /// Frames looked at since the last whole look (that one included).
    since_whole: usize,
    /// The latest sightings: look, u, v, radius, frames ago.
    sightings: Vec<Sighting>,
}

#[derive(Clone, Copy, Debug)]
struct Sighting {
    look: usize,
    u: f64,
    v: f64,
    radius_px: f64,
    frames_ago: usize,
}

impl Nearby {
    const EVERY: usize = 8;
    const KEEP: usize = Self::EVERY;

    fn new(max_speed_px_per_s: Option<f64>, rate_hz: f64) -> Nearby {
        Nearby { max_speed_px_per_s, rate_hz, since_whole: 0, sightings: Vec::new() }
    }

    /// The tracker's own limit, pixels a frame: without a calibration's speed, the frame's
    /// width twice a second.
    fn step(&self, width: usize) -> f64 {
        self.max_speed_px_per_s.unwrap_or(2.0 * width as f64) / self.rate_hz
    }

    /// How far from a sighting its marker can be in the next frame.
    fn reach(step: f64, s: &Sighting) -> f64 {
        step * (s.frames_ago + 1) as f64 + 2.0 * s.radius_px + 8.0
    }

    /// The next frame's areas, or `None`: look at it whole.
    fn areas(&self, width: usize) -> Option<Vec<[f64; 4]>> {
        let step = self.step(width);
        if self.since_whole == 0 || self.since_whole >= Self::EVERY || !(step.is_finite() && step >= 0.0) {
            return None;
        }
        Some(
            self.sightings
                .iter()
                .map(|s| {
                    let reach = Self::reach(step, s);
                    [s.u - reach, s.v - reach, s.u + reach, s.v + reach]
                })
                .collect(),
        )
    }

    /// What the frame found, per look.
    fn push(&mut self, found: &[Vec<Detection>], width: usize) {
        let step = self.step(width);
        self.since_whole = if self.since_whole >= Self::EVERY { 1 } else { self.since_whole + 1 };
        // Youngest sightings first, each taking its nearest free detection of its look within
        // its reach.
        self.sightings.sort_by_key(|s| s.frames_ago);
        let mut taken: Vec<Vec<bool>> = found.iter().map(|f| vec![false; f.len()]).collect();
        self.sightings.retain(|s| {
            let (Some(dets), Some(used)) = (found.get(s.look), taken.get_mut(s.look)) else { return true };
            let reach = Self::reach(step, s);
            let nearest = (0..dets.len())
                .filter(|&j| !used[j] && (dets[j].u - s.u).abs() <= reach && (dets[j].v - s.v).abs() <= reach)
                .min_by(|&a, &b| {
                    let d = |j: usize| (dets[j].u - s.u).hypot(dets[j].v - s.v);
                    d(a).total_cmp(&d(b))
                });
            match nearest {
                Some(j) => {
                    used[j] = true;
                    false
                }
                None => true,
            }
        });
        self.sightings.retain_mut(|s| {
            s.frames_ago += 1;
            s.frames_ago < Self::KEEP
        });
        for (look, dets) in found.iter().enumerate() {
            self.sightings.extend(dets.iter().map(|d| Sighting {
                look,
                u: d.u,
                v: d.v,
                radius_px: d.radius_px,
                frames_ago: 0,
            }));
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn finish(
    path: &Path,
    info: source::VideoInfo,
    o: &VideoOptions,
    times_s: Vec<f64>,
    markers: Vec<Vec<Detection>>,
    balls: Vec<Vec<Detection>>,
    width: u32,
    height: u32,
    timing: TimingCheck,
) -> Result<Tracked, VideoError> {
    let mut warnings = Vec::new();
    if timing.max_deviation_s > 0.1 / info.rate_hz {
        warnings.push(format!(
            "variable frame rate: frame {} is {:.1} ms off a fixed {:.3} frames/s; the CSV's time_s has each frame's own time",
            timing.at_frame,
            1e3 * timing.max_deviation_s,
            info.rate_hz
        ));
    }
    let max_speed = o.max_speed_px_per_s.unwrap_or(2.0 * width as f64);
    let topts = TrackOptions { max_speed_px_per_s: max_speed, rate_hz: info.rate_hz, static_px: 0.5 };
    let spots = track::static_spots(&markers, topts.static_px);
    let markers = track::without_static(&markers, &spots);
    if markers.iter().all(|d| d.is_empty()) {
        return Err(VideoError::Track {
            path: path.to_path_buf(),
            frame: 0,
            message: if spots.is_empty() {
                "no markers found in any frame (bright round spots; see --marker-color)".into()
            } else {
                format!("no moving markers found (only {} static spot(s))", spots.len())
            },
        });
    }
    let tracks = track::track(&markers, &o.names, &o.start, &topts).map_err(|(frame, message)| VideoError::Track {
        path: path.to_path_buf(),
        frame,
        message,
    })?;
    let ball = o.ball.as_ref().map(|_| {
        let spots = track::static_spots(&balls, topts.static_px);
        track::track_one(&track::without_static(&balls, &spots), "ball", &topts)
    });
    // A marker the ball overlaps, or comes within a pixel of (the blur mixes their colours),
    // is partly hidden: its centre would be off, so it is missing.
    let mut tracks = tracks;
    if let Some(b) = &ball {
        for (f, bs) in b.samples.iter().enumerate() {
            let Some(bs) = bs else { continue };
            for t in tracks.iter_mut() {
                if t.samples[f].is_some_and(|m| (m.u - bs.u).hypot(m.v - bs.v) < bs.radius_px + m.radius_px + 1.0) {
                    t.samples[f] = None;
                }
            }
        }
    }
    Ok(Tracked { info, width, height, times_s, timing, markers: tracks, ball, static_spots: spots, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen(at: &[(f64, f64)]) -> Vec<Vec<Detection>> {
        let d = |&(u, v): &(f64, f64)| Detection {
            u,
            v,
            radius_px: 5.0,
            contrast: 100.0,
            sigma_px: 0.01,
            roundness: 1.0,
            quality: 1.0,
        };
        vec![at.iter().map(d).collect()]
    }

    #[test]
    fn whole_looks_come_every_eighth_frame_and_areas_follow_the_sightings() {
        // 300 px/s at 30 frames/s: 10 px a frame; a reach is 10 px a frame + 2 r + 8 = 28 px
        // a frame ago.
        let mut near = Nearby::new(Some(300.0), 30.0);
        let mut whole = Vec::new();
        for frame in 0..20 {
            let areas = near.areas(1280);
            if areas.is_none() {
                whole.push(frame);
            }
            // Two markers, the second hidden on frames 3 to 5 and 8 (a whole look) to 12,
            // the first close enough to take its place if detections were not one to one.
            let x = 561.0 + 5.0 * frame as f64;
            let hidden = (3..6).contains(&frame) || (8..13).contains(&frame);
            let at: Vec<(f64, f64)> = if hidden { vec![(x, 400.0)] } else { vec![(x, 400.0), (600.0, 400.0)] };
            if let Some(areas) = &areas {
                // Every visible marker lies in an area.
                for &(u, v) in &at {
                    assert!(areas.iter().any(|a| a[0] <= u && u <= a[2] && a[1] <= v && v <= a[3]), "frame {frame}");
                }
                // One area per marker: the earlier sightings were superseded.
                let hidden_for = match frame {
                    4..=6 => frame - 3,
                    9..=13 => frame - 8,
                    _ => 0,
                };
                assert_eq!(areas.len(), 2, "frame {frame}");
                let a = areas.iter().find(|a| ((a[0] + a[2]) / 2.0 - 600.0).abs() < 1e-9).unwrap();
                // The hidden one's area grows by 10 px for each frame it has not been seen,
                // across a whole look (frame 8) too.
                let reach = 10.0 * (hidden_for + 1) as f64 + 18.0;
                assert!(((a[2] - a[0]) / 2.0 - reach).abs() < 1e-9, "frame {frame}: {a:?}, reach {reach}");
            }
            near.push(&seen(&at), 1280);
        }
        assert_eq!(whole, [0, 8, 16]);
        // Without a speed, the frame's width twice a second; a rate that gives no finite
        // step looks at everything.
        let mut free = Nearby::new(None, 30.0);
        free.push(&seen(&[(10.0, 10.0)]), 600);
        let a = free.areas(600).unwrap();
        assert!(((a[0][2] - a[0][0]) / 2.0 - (40.0 + 18.0)).abs() < 1e-9, "{a:?}");
        let mut broken = Nearby::new(Some(300.0), 0.0);
        broken.push(&seen(&[(10.0, 10.0)]), 600);
        assert!(broken.areas(600).is_none());
    }
}
