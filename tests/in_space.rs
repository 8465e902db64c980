//! 3-D trials through the rest of the program (issue 16, part 4): a rigid arm throwing in
//! space, written as an OpenSim TRC by this file's own generator (nothing of kinanim's), then
//! exported, rendered and reported. Blender poses the BVH and the .glb; the truth is the
//! generator's markers.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{kinanim, scratch, stderr};

const NAMES: [&str; 6] = ["hip", "shoulder", "elbow", "wrist", "finger", "ball"];
const LENGTHS_M: [f64; 4] = [0.50, 0.31, 0.27, 0.09];
const RATE_HZ: f64 = 120.0;
const FRAMES: usize = 96;
const G: f64 = 9.81;

/// The arm at time `t`: hip, shoulder, elbow, wrist, finger (lab metres, y up). The hip walks
/// forward and sways; the trunk leans; the upper arm swings through 206° in a plane tilted
/// 20–26° off the sagittal one (so it passes more than half a turn from where it started), the
/// forearm extends, the hand wobbles; every segment keeps its length.
fn arm(t: f64) -> [[f64; 3]; 5] {
    let span = FRAMES as f64 / RATE_HZ;
    let u = (t / span).clamp(0.0, 1.0);
    let s = u * u * (3.0 - 2.0 * u);
    let unit = |v: [f64; 3]| {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c / n)
    };
    // In the swing plane: angle φ from straight down, the plane tilted τ about x.
    let swing = |phi: f64, tau: f64| [phi.sin(), -phi.cos() * tau.cos(), -phi.cos() * tau.sin()];
    let lean = -0.1 + 0.25 * t;
    let tau = 0.35 + 0.1 * (4.0 * t).sin();
    let phi = -2.3 + 3.6 * s;
    let phi2 = phi + 0.6 * (1.0 - s);
    let dirs = [
        unit([lean.sin(), lean.cos(), 0.15 * (3.0 * t).sin()]),
        swing(phi, tau),
        swing(phi2, tau + 0.2),
        swing(phi2 + 0.3 * (5.0 * t).sin(), tau + 0.4),
    ];
    let mut p = [[0.2 * t, 0.95, 0.05 * (2.0 * t).sin()]; 5];
    for k in 0..4 {
        p[k + 1] = std::array::from_fn(|c| p[k][c] + LENGTHS_M[k] * dirs[k][c]);
    }
    p
}

/// The throw: per marker of [`NAMES`], per frame. The ball is in the hand (at the finger) up
/// to the release, 0.37 of a frame after frame 52, then flies from there with the finger's
/// velocity (a central difference of the analytic arm) under gravity.
fn throw() -> Vec<Vec<[f64; 3]>> {
    let release_s = (52.0 + 0.37) / RATE_HZ;
    let at = arm(release_s)[4];
    let h = 1e-6;
    let (a, b) = (arm(release_s - h)[4], arm(release_s + h)[4]);
    let v: [f64; 3] = std::array::from_fn(|c| (b[c] - a[c]) / (2.0 * h));
    let mut tracks = vec![Vec::with_capacity(FRAMES); 6];
    for i in 0..FRAMES {
        let t = i as f64 / RATE_HZ;
        let p = arm(t);
        for k in 0..5 {
            tracks[k].push(p[k]);
        }
        let ball = if t <= release_s {
            p[4]
        } else {
            let d = t - release_s;
            [at[0] + v[0] * d, at[1] + v[1] * d - 0.5 * G * d * d, at[2] + v[2] * d]
        };
        tracks[5].push(ball);
    }
    tracks
}

/// `tracks` as an OpenSim TRC in millimetres (the layout OpenSim's examples have: tab
/// separated, `Frame#` and `Time`, X/Y/Z per marker, one blank line before the data).
fn write_trc(path: &Path, tracks: &[Vec<[f64; 3]>]) {
    let n = tracks[0].len();
    let name = path.file_name().unwrap().to_string_lossy();
    let mut s = format!("PathFileType\t4\t(X/Y/Z)\t{name}\n");
    s.push_str("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n");
    s.push_str(&format!("{RATE_HZ}\t{RATE_HZ}\t{n}\t{}\tmm\t{RATE_HZ}\t1\t{n}\n", tracks.len()));
    s.push_str("Frame#\tTime");
    for m in &NAMES[..tracks.len()] {
        s.push_str(&format!("\t{m}\t\t"));
    }
    s.push_str("\n\t");
    for k in 1..=tracks.len() {
        s.push_str(&format!("\tX{k}\tY{k}\tZ{k}"));
    }
    s.push_str("\n\n");
    for i in 0..n {
        s.push_str(&format!("{}\t{}", i + 1, i as f64 / RATE_HZ));
        for t in tracks {
            for c in t[i] {
                s.push_str(&format!("\t{}", c * 1000.0));
            }
        }
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

fn run_ok(args: &[&str]) {
    let o = kinanim(args);
    assert!(o.status.success(), "kinanim {args:?}: {}", stderr(&o));
}

/// Blender runs `script` on `file` against `expected`; returns its lines starting `prefix`.
fn blender_check(blender: &Path, script: &str, file: &Path, expected: &Path, prefix: &str) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/kinanim-export/tests/blender").join(script);
    let out = Command::new(blender)
        .args(["-b", "--factory-startup", "--python-exit-code", "3", "--python"])
        .arg(&script)
        .arg("--")
        .arg(file)
        .arg(expected)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines = stdout.lines().filter(|l| l.starts_with(prefix)).collect::<Vec<_>>().join("\n");
    eprintln!("{lines}");
    assert!(out.status.success(), "blender failed: {stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    lines
}

fn trial(dir: &Path) -> (PathBuf, Vec<Vec<[f64; 3]>>) {
    let tracks = throw();
    let trc = dir.join("throw3d.trc");
    write_trc(&trc, &tracks);
    (trc, tracks)
}

/// The must-show of part 4 for the animation files: the arm's BVH and .glb, read back by
/// kinanim's own BVH reader and posed by Blender, put every joint where the generator's
/// marker is, in space, at every frame — through a swing of more than half a turn.
#[test]
fn a_throw_in_space_exports_bvh_and_glb_that_blender_poses_on_the_markers() {
    let test = "a_throw_in_space_exports_bvh_and_glb_that_blender_poses_on_the_markers";
    let dir = scratch("in_space", test);
    let (trc, tracks) = trial(&dir);
    let (bvh, glb) = (dir.join("throw3d.bvh"), dir.join("throw3d.glb"));
    let t = trc.to_str().unwrap();
    // --plane x,y: the skeleton's axes are the lab's (right x, up y, toward the viewer z).
    run_ok(&["export", t, "--plane", "x,y", "--format", "bvh", "--out", bvh.to_str().unwrap()]);
    run_ok(&["export", t, "--plane", "x,y", "--format", "glb", "--markers", "--out", glb.to_str().unwrap()]);
    common::validate_glb(test, std::slice::from_ref(&glb));

    // kinanim's own BVH reader and forward kinematics.
    let text = std::fs::read_to_string(&bvh).unwrap();
    assert!(text.contains("CHANNELS 3 Zrotation Xrotation Yrotation"), "{}", &text[..400]);
    let file = kinanim_export::bvh::Bvh::parse(&bvh, &text).unwrap();
    let mut worst = 0.0f64;
    let mut x_turned = 0.0f64;
    for i in 0..FRAMES {
        let fk = file.world_positions(i);
        for k in 0..5 {
            for c in 0..3 {
                worst = worst.max((fk[k][c] - tracks[k][i][c]).abs());
            }
        }
        // Rotations about the joints' X and Y axes as well as Z: motion out of the plane.
        let row = &file.frames[i];
        x_turned = x_turned.max(row[7].abs()).max(row[8].abs());
    }
    eprintln!("BVH read back: worst {:.3e} m from the generator's markers", worst);
    // The TRC's decimal millimetres and four chained rotations in f64: rounding only.
    assert!(worst < 1e-9, "{worst}");
    assert!(x_turned > 10.0, "the shoulder turns about X or Y by at most {x_turned}°: not in space");

    let Some(blender) = kinanim_testkit::tools::find_or_skip("blender", test) else { return };
    let joints: Vec<&str> = NAMES[..5].to_vec();
    let per_frame: Vec<Vec<[f64; 3]>> = (0..FRAMES).map(|i| (0..5).map(|k| tracks[k][i]).collect()).collect();
    // Blender poses in f32: 10 µm is a hundred times its rounding over a 1.2 m chain.
    let expected = dir.join("bvh_expected.json");
    std::fs::write(
        &expected,
        serde_json::json!({ "fps": RATE_HZ, "tolerance_m": 1e-5, "joints": joints, "positions": per_frame })
            .to_string(),
    )
    .unwrap();
    let said = blender_check(&blender, "check_bvh.py", &bvh, &expected, "kinanim-check");
    assert!(said.contains("worst error"), "{said}");

    let bones: serde_json::Map<String, serde_json::Value> =
        (0..5).map(|k| (NAMES[k].to_string(), serde_json::json!(tracks[k]))).collect();
    let mut objects = serde_json::Map::new();
    objects.insert("ball".into(), serde_json::json!(tracks[5]));
    for k in 0..5 {
        objects.insert(format!("marker_{}", NAMES[k]), serde_json::json!(tracks[k]));
    }
    let expected = dir.join("glb_expected.json");
    // The .glb holds f32 rotations and translations: the same 10 µm.
    std::fs::write(
        &expected,
        serde_json::json!({ "fps": RATE_HZ, "frames": FRAMES, "tolerance_m": 1e-5, "bones": bones, "objects": objects })
            .to_string(),
    )
    .unwrap();
    let said = blender_check(&blender, "check_glb.py", &glb, &expected, "check_glb");
    assert!(said.contains("check_glb OK"), "{said}");
}
