//! `kinanim track` from a user's side: a rendered throw video (kinanim_testkit::video, with its
//! pixel truth and the throw's ground truth) tracked, calibrated and analysed; and the inputs
//! that must fail with one line, exit 2 and nothing written.

mod common;

use std::path::{Path, PathBuf};

use common::{kinanim, scratch, stderr};
use kinanim_testkit::video::{write_throw_video, VideoSpec};

/// A throw of the built-in session (noiseless: its samples and truth are the world), rendered.
fn throw_video(dir: &Path, seed: u64, test: &str) -> Option<(PathBuf, kinanim_synth::Throw)> {
    let ffmpeg = kinanim_testkit::tools::find_or_skip("ffmpeg", test)?;
    let spec = kinanim_synth::SessionSpec { trials: 1, seed, noise_mm: 0.0, ..Default::default() };
    let (mut throws, _) = kinanim_synth::session(&spec);
    let throw = throws.remove(0);
    let path = dir.join(format!("throw_{seed}.mp4"));
    write_throw_video(&throw, &VideoSpec { seed, ..VideoSpec::default() }, &path, &ffmpeg).unwrap();
    Some((path, throw))
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", stderr(out));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The must-show: the tracked, calibrated throw analysed by `analyze` gives the joint angles
/// within 0.5° RMS and the release speed within 0.05 m/s of the throw's ground truth, and its
/// flight passes the gravity self-check.
#[test]
fn a_tracked_throw_analyses_like_the_truth() {
    let test = "a_tracked_throw_analyses_like_the_truth";
    let dir = scratch("track", test);
    for seed in [1, 4] {
        let Some((video, throw)) = throw_video(&dir, seed, test) else { return };
        let csv = dir.join(format!("throw_{seed}.csv"));
        // The generator's camera: 200 px/m, the lab origin at pixel (200, 640).
        let out = kinanim(&[
            "track",
            video.to_str().unwrap(),
            "--scale",
            "200",
            "--origin",
            "200,640",
            "--out",
            csv.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let a = json(&kinanim(&["analyze", csv.to_str().unwrap(), "--target", "5,1", "--json"]));
        let truth = &throw.truth;
        for (j, jt) in a["joints"].as_array().unwrap().iter().zip(&truth.joints) {
            assert_eq!(j["name"], jt.name.as_str());
            let got: Vec<Option<f64>> = j["alpha_deg"].as_array().unwrap().iter().map(|v| v.as_f64()).collect();
            let errs: Vec<f64> = got
                .iter()
                .zip(&jt.alpha_deg)
                .filter_map(|(g, t)| g.map(|g| (g - t + 540.0).rem_euclid(360.0) - 180.0))
                .collect();
            let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
            eprintln!("seed {seed} {}: {} frames, α RMS error {rms:.3}°", jt.name, errs.len());
            // 0.5°: the bound; the markers are good to 0.1 px on segments of 20–60 px.
            assert!(rms <= 0.5 && errs.len() >= 50, "{}: RMS {rms}° over {} frames", jt.name, errs.len());
        }
        let speed = a["release"]["speed_m_per_s"].as_f64().unwrap();
        eprintln!("seed {seed}: release speed {speed:.4} m/s (truth {:.4})", truth.release_speed_m_per_s);
        assert!(
            (speed - truth.release_speed_m_per_s).abs() <= 0.05,
            "release speed {speed} vs {}",
            truth.release_speed_m_per_s
        );
        let g = a["release"]["g_fit_m_per_s2"].as_f64();
        let warnings = a["warnings"].as_array().unwrap();
        assert!(!warnings.iter().any(|w| w.as_str().unwrap_or("").contains("gravity")), "{warnings:?} (g {g:?})");
    }
}

/// Bad input: one line naming the file (and the frame where there is one), exit 2, nothing
/// written.
#[test]
fn bad_videos_fail_with_one_line() {
    let test = "bad_videos_fail_with_one_line";
    let dir = scratch("track", test);
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", test) else { return };
    let out_csv = dir.join("out.csv");
    let run = |input: &Path, extra: &[&str]| {
        let mut args = vec![
            "track",
            input.to_str().unwrap(),
            "--scale",
            "200",
            "--origin",
            "200,640",
            "--out",
            out_csv.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        kinanim(&args)
    };
    let check = |o: &std::process::Output, name: &str, needle: &str| {
        let e = stderr(o);
        assert_eq!(o.status.code(), Some(2), "{name}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{name}: one line: {e}");
        assert!(e.contains(needle), "{name}: {e:?} should say {needle:?}");
        assert!(!out_csv.exists(), "{name}: nothing written");
    };
    // Not a video at all.
    let text = dir.join("notes.mp4");
    std::fs::write(&text, "these are notes, not a video\n").unwrap();
    check(&run(&text, &[]), "text", "notes.mp4");
    // A truncated MP4: a real one cut in half.
    let Some((video, _)) = throw_video(&dir, 2, test) else { return };
    let bytes = std::fs::read(&video).unwrap();
    let cut = dir.join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    check(&run(&cut, &[]), "truncated", "cut.mp4");
    // A video with no markers: grey frames.
    let grey = dir.join("grey.mp4");
    let st = std::process::Command::new(&ffmpeg)
        .args([
            "-loglevel",
            "error",
            "-y",
            "-f",
            "lavfi",
            "-i",
            "color=c=gray:s=320x240:r=30:d=1",
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
        ])
        .arg(&grey)
        .status()
        .unwrap();
    assert!(st.success());
    check(&run(&grey, &[]), "no markers", "no markers");
    // A first frame whose markers cannot be matched to the model: clicks far from any marker.
    let init = dir.join("init.csv");
    std::fs::write(
        &init,
        "name,frame,u,v\nhip,0,10,10\nshoulder,0,20,10\nelbow,0,30,10\nwrist,0,40,10\nfinger,0,50,10\n",
    )
    .unwrap();
    let o = run(&video, &["--init", init.to_str().unwrap()]);
    check(&o, "clicks", "frame 0");
    // The input's own name as output: refused before anything.
    let o = kinanim(&[
        "track",
        video.to_str().unwrap(),
        "--scale",
        "200",
        "--origin",
        "200,640",
        "--out",
        video.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(&video).unwrap(), bytes, "the video is untouched");
}
