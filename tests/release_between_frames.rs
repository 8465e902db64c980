//! Releases between frames (issue "Release variables … to the standard a reviewer demands",
//! part 1): throws from the synthetic generator (kinanim-synth, written apart from the release
//! code) released at random fractions of a frame, analysed from their CSV files by the command,
//! against the generator's truth.

mod common;
use std::path::PathBuf;
use std::process::Command;

use kinanim_synth::{session, SessionSpec};
use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    common::scratch("release_between", name)
}

/// Errors of the release (instant s, speed m/s, angle °, height m) and frame misses, per throw.
struct Errors {
    time: Vec<f64>,
    speed: Vec<f64>,
    angle: Vec<f64>,
    height: Vec<f64>,
    frames_wrong: usize,
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn worst(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

fn analyse(spec: &SessionSpec, name: &str, extra: &[&str]) -> Errors {
    let dir = scratch(name);
    let (throws, _) = session(spec);
    for t in &throws {
        kinanim_io::write_trial(&dir.join(&t.truth.file), &t.trial).unwrap();
    }
    let mut args = vec!["analyze", "--json", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = Command::new(env!("CARGO_BIN_EXE_kinanim")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reports: Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut e = Errors { time: vec![], speed: vec![], angle: vec![], height: vec![], frames_wrong: 0 };
    for (r, t) in reports.as_array().unwrap().iter().zip(&throws) {
        let rel = &r["release"];
        let tt = &t.truth;
        e.time.push(rel["time_s"].as_f64().unwrap() - tt.release_time_s);
        e.speed.push(rel["speed_m_per_s"].as_f64().unwrap() - tt.release_speed_m_per_s);
        e.angle.push(rel["angle_deg"].as_f64().unwrap() - tt.release_angle_deg);
        e.height.push(rel["height_m"].as_f64().unwrap() - tt.release_height_m);
        if rel["frame"].as_i64().unwrap() != tt.release_frame {
            e.frames_wrong += 1;
        }
        // frame_time_s is the last in-hand frame's time, at or before the instant (exactly).
        let ft = rel["frame_time_s"].as_f64().unwrap();
        assert!(ft <= rel["time_s"].as_f64().unwrap(), "{}: {ft} after {}", r["file"], rel["time_s"]);
    }
    e
}

/// Regression: on noiseless throws released between frames the frame was wrong in 14 of 40 and
/// the height off by 59 mm RMS, the state being taken at a frame's time.
#[test]
fn noiseless_releases_between_frames_are_located_within_a_millisecond() {
    let spec = SessionSpec { trials: 40, noise_mm: 0.0, seed: 11, ..SessionSpec::default() };
    let e = analyse(&spec, "noiseless", &[]);
    // The bars: 1 ms, 0.01 m/s, 0.1°, 3 mm, at most one frame wrong (an instant within a
    // hair of a frame's time may land on either side).
    assert!(worst(&e.time) < 1e-3, "time {}", worst(&e.time));
    assert!(worst(&e.speed) < 0.01, "speed {}", worst(&e.speed));
    assert!(worst(&e.angle) < 0.1, "angle {}", worst(&e.angle));
    assert!(worst(&e.height) < 3e-3, "height {}", worst(&e.height));
    assert!(e.frames_wrong <= 1, "{} frames wrong", e.frames_wrong);
}

#[test]
fn noisy_releases_between_frames_meet_the_rms_bars() {
    let spec = SessionSpec { trials: 40, noise_mm: 2.0, seed: 5, ..SessionSpec::default() };
    let e = analyse(&spec, "noise2", &[]);
    // With 2 mm digitizing noise: RMS 3 ms, 0.03 m/s, 0.3°, 15 mm (the bars).
    assert!(rms(&e.time) < 3e-3, "time {}", rms(&e.time));
    assert!(rms(&e.speed) < 0.03, "speed {}", rms(&e.speed));
    assert!(rms(&e.angle) < 0.3, "angle {}", rms(&e.angle));
    assert!(rms(&e.height) < 15e-3, "height {}", rms(&e.height));
}

/// Regression: an instant at the very end of a frame interval was reported one rounding before
/// the next frame's time, which it names as the release frame (in 5 of the 300 built-in
/// throws, e.g. time_s 1.2333333333333327 for frame_time_s 1.2333333333333334; found by the
/// numpy peer's check).
#[test]
fn the_instant_is_never_before_its_frames_time() {
    let spec = SessionSpec { trials: 300, ..SessionSpec::default() };
    let e = analyse(&spec, "built_in_300", &[]);
    assert_eq!(e.time.len(), 300);
}

/// Regression: with the ball visible for only five frames after release (a side camera's
/// narrow view), the release was detected two frames early and g fitted as 6.55 m/s².
#[test]
fn five_frames_of_flight_are_enough() {
    let spec =
        SessionSpec { trials: 40, noise_mm: 0.0, seed: 3, visible_flight_frames: Some(5), ..SessionSpec::default() };
    let e = analyse(&spec, "short_flight", &["--gravity", "free"]);
    assert!(e.frames_wrong <= 1, "{} frames wrong", e.frames_wrong);
    // Noiseless, so the noiseless bars hold too (g held at 9.81 with so few samples).
    assert!(worst(&e.time) < 1e-3, "time {}", worst(&e.time));
    assert!(worst(&e.height) < 3e-3, "height {}", worst(&e.height));
    assert!(worst(&e.speed) < 0.01, "speed {}", worst(&e.speed));
}
