//! Helpers shared by the command-line test files (each includes this with `mod common;`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the built `kinanim` with `args`.
pub fn kinanim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_kinanim")).args(args).output().expect("run kinanim")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh, empty folder `group/name` under the target's temporary folder.
pub fn scratch(group: &str, name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(group).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A synthetic throw's motion for the test videos (kinanim_testkit::video).
pub fn motion(throw: &kinanim_synth::Throw) -> kinanim_testkit::video::ThrowMotion {
    let track =
        |name: &str| throw.trial.markers.iter().find(|m| m.name == name).map(|m| m.positions_m.clone()).unwrap();
    kinanim_testkit::video::ThrowMotion {
        rate_hz: throw.trial.sample_rate_hz,
        chain_m: ["hip", "shoulder", "elbow", "wrist", "finger"].map(track),
        ball_m: track("ball"),
        release_frame: (throw.truth.release_frame - 1) as usize,
        release_time_s: throw.truth.release_time_s,
    }
}

/// `node tests/js/SCRIPT ARGS…` with Chromium, its standard output as JSON; `None` after
/// saying why it skips (node, Chromium or playwright-core missing).
#[allow(dead_code)]
pub fn in_chromium(script: &str, args: &[&Path], test: &str) -> Option<serde_json::Value> {
    let node = kinanim_testkit::tools::find_or_skip("node", test)?;
    let chromium =
        kinanim_testkit::tools::find("chromium").or_else(|| kinanim_testkit::tools::find_or_skip("chromium", test))?;
    let js = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/js");
    if !js.join("node_modules/playwright-core").is_dir() {
        kinanim_testkit::testdata::skip_or_fail(
            test,
            "tests/js/node_modules/playwright-core is missing (npm ci in tests/js)",
        );
        return None;
    }
    let out = Command::new(node).arg(js.join(script)).args(args).env("CHROMIUM", chromium).output().unwrap();
    assert!(out.status.success(), "{script}: {}{}", String::from_utf8_lossy(&out.stdout), stderr(&out));
    Some(serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("JSON from {script}: {e}")))
}

/// Runs ffmpeg quietly (overwriting its output) and asserts it succeeded.
pub fn ffmpeg_ok(ffmpeg: &Path, args: &[&str]) {
    let o = Command::new(ffmpeg).args(["-hide_banner", "-loglevel", "error", "-y"]).args(args).output().unwrap();
    assert!(o.status.success(), "ffmpeg {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

/// Runs the Khronos glTF validator on files the binary wrote (0 errors, 0 warnings).
pub fn validate_glb(test: &str, files: &[PathBuf]) {
    let Some(node) = kinanim_testkit::tools::find_or_skip("node", test) else { return };
    let js = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/js");
    if !js.join("node_modules/gltf-validator").is_dir() {
        kinanim_testkit::testdata::skip_or_fail(
            test,
            "tests/js/node_modules/gltf-validator is missing (npm ci in tests/js)",
        );
        return;
    }
    let o = Command::new(node).arg(js.join("validate.mjs")).args(files).output().unwrap();
    assert!(o.status.success(), "validator: {}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
}
