mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use kinanim_export::bvh::{from_character, Bvh, BvhError, Channel};

fn shared(test: &str) -> Option<PathBuf> {
    kinanim_testkit::testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), test)
}

fn read(path: &Path) -> Bvh {
    Bvh::parse(path, &std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn real_bvh_files_read_write_and_read_again_identically() {
    let Some(shared) = shared("real_bvh_files_read_write_and_read_again_identically") else { return };
    for (file, joints, frames, frame_time) in [
        ("bvh-python_test_mocapbank.bvh", 19, 455, 1.0 / 30.0),
        ("bvh-python_test_freebvh.bvh", 0, 69, 0.0333333),
        ("bvh11_CMU_131_01.bvh", 31, 994, 1.0 / 120.0),
    ] {
        let path = shared.join("data/bvh").join(file);
        let a = read(&path);
        if joints > 0 {
            assert_eq!(a.joints.len(), joints, "{file}");
        }
        assert_eq!(a.frames.len(), frames, "{file}");
        // Frame times are printed to 7 significant digits or so in these files.
        assert!((a.frame_time_s - frame_time).abs() < 1e-6, "{file}: {}", a.frame_time_s);
        let text = a.to_text();
        let b = Bvh::parse(Path::new("rewritten.bvh"), &text).unwrap();
        // Shortest round-trip numbers: the same f64 for every channel of every frame.
        assert_eq!(a, b, "{file}");
        assert_eq!(b.to_text(), text, "{file}: writing is idempotent");
    }
}

#[test]
fn mocapbank_facts_from_its_readme() {
    let Some(shared) = shared("mocapbank_facts_from_its_readme") else { return };
    let b = read(&shared.join("data/bvh/bvh-python_test_mocapbank.bvh"));
    assert_eq!(b.joints[0].name, "Hips");
    let elbow = b.joints.iter().find(|j| j.name == "RightElbow").unwrap();
    assert_eq!(elbow.offset, [-2.6865, -25.0857, 1.2959]);
    let xrot = b.joints[0].channels.iter().position(|c| *c == Channel::Xrotation).unwrap();
    assert_eq!(b.frames[22][xrot], -20.98);
    let mixamo = read(&shared.join("data/bvh/bvh-python_test_freebvh.bvh"));
    assert_eq!(mixamo.joints[0].name, "mixamorig:Hips");
}

#[test]
fn character_bvh_has_three_rotation_channels_everywhere_and_replays_forward_kinematics() {
    let (c, _) = common::noiseless_character(2);
    let b = from_character(&c).unwrap();
    assert_eq!(b.joints.len(), 4);
    assert_eq!(b.joints[0].channels.len(), 6);
    assert!(b.joints[1..].iter().all(|j| j.channels.len() == 3));
    assert!(b.joints[3].end_site.is_some());
    let text = b.to_text();
    let back = Bvh::parse(Path::new("c.bvh"), &text).unwrap();
    assert_eq!(back, b);
    let fk = common::forward_kinematics(&c);
    for (i, row) in back.frames.iter().enumerate() {
        // Evaluate the BVH: root position, then Z rotations accumulated along the chain.
        let mut p = [row[0], row[1], row[2]];
        let mut angle = 0.0f64;
        let mut k = 6;
        let mut pts = vec![p];
        for j in 1..=4 {
            angle += row[k - 3].to_radians();
            let o = if j < 4 { back.joints[j].offset } else { back.joints[3].end_site.unwrap() };
            let (s, co) = angle.sin_cos();
            p = [p[0] + co * o[0] - s * o[1], p[1] + s * o[0] + co * o[1], p[2] + o[2]];
            pts.push(p);
            k += 3;
        }
        for (a, b) in pts.iter().zip(&fk[i]) {
            // Degrees and back, summed along four joints: rounding only.
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9, "frame {i}");
        }
    }
}

#[test]
fn bad_bvh_is_located() {
    let p = Path::new("bad.bvh");
    assert!(matches!(Bvh::parse(p, ""), Err(BvhError::Truncated { .. })));
    let e = Bvh::parse(p, "HIERARCHY\nROOT a\n{\n\tOFFSET 0 x 0\n").unwrap_err();
    assert_eq!(
        e,
        BvhError::Syntax { path: p.into(), line: 4, column: 11, expected: "a number".into(), found: "x".into() }
    );
    let ok = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n1\n";
    assert!(matches!(Bvh::parse(p, ok), Err(BvhError::Truncated { .. })));
    let wide = ok.replace("\n1\n", "\n1\n2 3\n");
    assert!(matches!(Bvh::parse(p, &wide), Err(BvhError::FrameWidth { line: 11, .. })));
    assert!(Bvh::parse(p, &ok.replace("\n1\n", "\n1\n2\n")).is_ok());
    let channels = ok.replace("CHANNELS 1 Zrotation", "CHANNELS 1 Wrotation");
    assert!(matches!(Bvh::parse(p, &channels), Err(BvhError::Syntax { line: 5, .. })));
}

#[test]
fn asf_amc_round_trip_replays_forward_kinematics() {
    use kinanim_export::asf::{from_character, Amc, Asf};
    let (c, _) = common::noiseless_character(1);
    let (asf_text, amc_text) = from_character(&c, "trial.asf", 30.0).unwrap();
    let asf = Asf::parse(Path::new("trial.asf"), &asf_text).unwrap();
    let amc = Amc::parse(Path::new("trial.amc"), &amc_text).unwrap();
    assert_eq!(
        asf.bones.iter().map(|b| b.name.as_str()).collect::<Vec<_>>(),
        ["trunk", "upper_arm", "forearm", "hand"]
    );
    assert_eq!(asf.bones[1].parent.as_deref(), Some("trunk"));
    assert_eq!(asf.bones[0].parent, None);
    assert_eq!(amc.frames.len(), c.motion.n_frames());
    let fk = common::forward_kinematics(&c);
    for (i, frame) in amc.frames.iter().enumerate() {
        for (a, b) in asf.planar_positions(frame).iter().zip(&fk[i]) {
            // Direction × length and degrees round trips: rounding only.
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9, "frame {i}: {a:?} vs {b:?}");
        }
    }
}

/// Writes `expected.json` for a Blender check script: the joints' names and FK positions.
pub fn write_expected(dir: &Path, c: &kinanim_export::Character, joints: &[String]) -> PathBuf {
    let fk = common::forward_kinematics(c);
    let mut s = format!("{{\"fps\": {}, \"tolerance_m\": 0.001, \"joints\": [", c.motion.sample_rate_hz);
    s.push_str(&joints.iter().map(|j| format!("\"{j}\"")).collect::<Vec<_>>().join(", "));
    s.push_str("], \"positions\": [");
    let frames: Vec<String> = fk
        .iter()
        .map(|f| {
            format!("[{}]", f.iter().map(|p| format!("[{}, {}, {}]", p[0], p[1], p[2])).collect::<Vec<_>>().join(", "))
        })
        .collect();
    s.push_str(&frames.join(", "));
    s.push_str("]}");
    let path = dir.join("expected.json");
    std::fs::write(&path, s).unwrap();
    path
}

#[test]
fn blender_imports_the_bvh_and_its_joints_match_forward_kinematics() {
    let test = "blender_imports_the_bvh_and_its_joints_match_forward_kinematics";
    let Some(blender) = kinanim_testkit::tools::find_or_skip("blender", test) else { return };
    let (c, _) = common::noiseless_character(0);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("blender_bvh");
    std::fs::create_dir_all(&dir).unwrap();
    let bvh = dir.join("throw.bvh");
    std::fs::write(&bvh, from_character(&c).unwrap().to_text()).unwrap();
    let names: Vec<String> = c.skeleton.joints.iter().map(|j| j.name.clone()).collect();
    let expected = write_expected(&dir, &c, &names);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/blender/check_bvh.py");
    let out = Command::new(blender)
        .args(["-b", "--factory-startup", "--python-exit-code", "3", "--python"])
        .arg(&script)
        .arg("--")
        .arg(&bvh)
        .arg(&expected)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().filter(|l| l.starts_with("kinanim-check")).collect::<Vec<_>>().join("\n");
    eprintln!("{line}");
    assert!(out.status.success(), "blender failed: {stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(line.contains("worst error"), "{stdout}");
}

/// Regression: `bvh::from_character` (and the ASF writer) panicked on a character with fewer
/// than two joints.
#[test]
fn writers_refuse_a_character_they_cannot_write() {
    let (mut c, _) = common::noiseless_character(0);
    c.skeleton.joints.truncate(1);
    c.motion.rotation_rad.clear();
    assert!(matches!(from_character(&c), Err(kinanim_export::CharacterError::TooFewJoints { .. })));
    assert!(kinanim_export::asf::from_character(&c, "t.asf", 30.0).is_err());
    let (mut c, _) = common::noiseless_character(0);
    c.motion.rotation_rad[1].pop();
    assert!(matches!(from_character(&c), Err(kinanim_export::CharacterError::Frames { .. })));
}
