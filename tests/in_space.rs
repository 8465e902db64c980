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

/// What varies between throws: the swing plane's turn about the vertical and the release.
#[derive(Clone, Copy, Debug)]
struct Spec {
    yaw_rad: f64,
    release_s: f64,
}

/// The throw most tests use: released 0.37 of a frame after frame 52, 17° off the x axis.
const SPEC: Spec = Spec { yaw_rad: 0.3, release_s: (52.0 + 0.37) / RATE_HZ };

/// The arm at time `t`: hip, shoulder, elbow, wrist, finger (lab metres, y up). The hip walks
/// forward and sways; the trunk leans; the upper arm swings through 206° in a plane tilted
/// 14–26° and turned `yaw_rad` off the sagittal one (so it passes more than half a turn from
/// where it started), the forearm extends, the hand wobbles; every segment keeps its length.
fn arm(t: f64, yaw_rad: f64) -> [[f64; 3]; 5] {
    let span = FRAMES as f64 / RATE_HZ;
    let u = (t / span).clamp(0.0, 1.0);
    let s = u * u * (3.0 - 2.0 * u);
    let unit = |v: [f64; 3]| {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c / n)
    };
    // In the swing plane: angle φ from straight down, the plane tilted τ about x and turned
    // about the vertical.
    let swing = |phi: f64, tau: f64| {
        let (x, y, z) = (phi.sin(), -phi.cos() * tau.cos(), -phi.cos() * tau.sin());
        let (s, c) = yaw_rad.sin_cos();
        [x * c + z * s, y, -x * s + z * c]
    };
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

/// The finger's position and velocity at the release (a central difference of the analytic
/// arm, 1 µs each way: its error is 1e-12 m/s).
fn release(spec: Spec) -> ([f64; 3], [f64; 3]) {
    let (h, r) = (1e-6, spec.release_s);
    let (a, b) = (arm(r - h, spec.yaw_rad)[4], arm(r + h, spec.yaw_rad)[4]);
    (arm(r, spec.yaw_rad)[4], std::array::from_fn(|c| (b[c] - a[c]) / (2.0 * h)))
}

/// The throw: per marker of [`NAMES`], per frame. The ball is in the hand (at the finger) up
/// to the release, then flies from there with the finger's velocity (a central difference of
/// the analytic arm) under gravity.
fn throw(spec: Spec) -> Vec<Vec<[f64; 3]>> {
    let release_s = spec.release_s;
    let (at, v) = release(spec);
    let mut tracks = vec![Vec::with_capacity(FRAMES); 6];
    for i in 0..FRAMES {
        let t = i as f64 / RATE_HZ;
        let p = arm(t, spec.yaw_rad);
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
                // A hidden sample: empty fields, as OpenSim writes them.
                if c.is_finite() {
                    s.push_str(&format!("\t{}", c * 1000.0));
                } else {
                    s.push('\t');
                }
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
    let tracks = throw(SPEC);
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
    // ASF/AMC is written for planar motion: refused for a trial in space, not flattened.
    let asf = dir.join("throw3d.asf");
    let o = kinanim(&["export", t, "--plane", "x,y", "--format", "asf", "--out", asf.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("moves in space") && !asf.exists(), "{}", stderr(&o));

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

/// The data of a report page (its `kinanim-data` script).
fn report_data(html: &str) -> serde_json::Value {
    let start = html.find("id=\"kinanim-data\">").unwrap() + "id=\"kinanim-data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

/// The rest of part 4 on the same arm: the release in space (speed, elevation, azimuth,
/// height of the generator's flight), the report's figure, markers and ball in depth, and
/// pictures from another side and orbiting.
#[test]
fn a_throw_in_space_keeps_its_depth_in_the_release_the_report_and_the_pictures() {
    let test = "a_throw_in_space_keeps_its_depth_in_the_release_the_report_and_the_pictures";
    let dir = scratch("in_space", test);
    let (trc, tracks) = trial(&dir);
    let t = trc.to_str().unwrap();

    let o = kinanim(&["analyze", t, "--plane", "x,y", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f = &a["release"]["flight_3d"];
    let (at, v) = release(SPEC);
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let elevation = (v[1] / speed).asin().to_degrees();
    let azimuth = v[2].atan2(v[0]).to_degrees();
    let num = |k: &str| f[k].as_f64().unwrap_or_else(|| panic!("{k}: {f}"));
    eprintln!(
        "release in space: {:.4} m/s ({speed:.4}), elevation {:.3}° ({elevation:.3}), azimuth {:.3}° ({azimuth:.3}), height {:.4} m ({:.4})",
        num("speed_m_per_s"),
        num("elevation_deg"),
        num("azimuth_deg"),
        num("height_m"),
        at[1]
    );
    // The flight is exact; what is estimated is the release instant (a fraction of a frame),
    // which moves the vertical velocity by g per second of error and the height along the path.
    assert!((num("speed_m_per_s") - speed).abs() < 0.01, "{f}");
    assert!((num("elevation_deg") - elevation).abs() < 0.1, "{f}");
    assert!((num("azimuth_deg") - azimuth).abs() < 0.05 && azimuth < -10.0, "{f}");
    assert!((num("height_m") - at[1]).abs() < 0.002, "{f}");

    let page = dir.join("report.html");
    let o = kinanim(&["report", t, "--plane", "x,y", "--out", page.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d = report_data(&std::fs::read_to_string(&page).unwrap());
    let trial = &d["trials"][0];
    let (mut worst, mut depth) = (0.0f64, 0.0f64);
    for i in 0..FRAMES {
        let fig = trial["figure_m"][i].as_array().unwrap();
        let ball = trial["ball_m"][i].as_array().unwrap();
        for k in 0..5 {
            for c in 0..3 {
                worst = worst.max((fig[3 * k + c].as_f64().unwrap() - tracks[k][i][c]).abs());
            }
            depth = depth.max(fig[3 * k + 2].as_f64().unwrap().abs());
        }
        for c in 0..3 {
            worst = worst.max((ball[c].as_f64().unwrap() - tracks[5][i][c]).abs());
        }
    }
    // The page holds 0.1 mm.
    assert!(worst <= 0.5e-4 + 1e-12, "the report's figure and ball are {worst} m from the markers");
    assert!(depth > 0.2, "no depth in the report's figure ({depth} m)");

    // The ball lost from 14 frames after the release on (beyond the fit): the animation's
    // ball flies on from the release, in depth too, where the generator's flies. Regression:
    // it flew on from frame R's time while the state holds at the release instant, 0.37 of a
    // frame later — 12.5 mm behind here, and planar trials too.
    let mut lost = throw(SPEC);
    let r = (SPEC.release_s * RATE_HZ).floor() as usize;
    for p in &mut lost[5][r + 14..] {
        *p = [f64::NAN; 3];
    }
    let lost_trc = dir.join("lost.trc");
    write_trc(&lost_trc, &lost);
    let page = dir.join("lost.html");
    let o = kinanim(&["report", lost_trc.to_str().unwrap(), "--plane", "x,y", "--out", page.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d = report_data(&std::fs::read_to_string(&page).unwrap());
    let mut flown = 0.0f64;
    for i in r + 14..FRAMES {
        let ball = d["trials"][0]["ball_m"][i].as_array().unwrap();
        for c in 0..3 {
            flown = flown.max((ball[c].as_f64().unwrap() - tracks[5][i][c]).abs());
        }
    }
    eprintln!("the ball flown on from the release: worst {:.3} mm from the generator's", 1e3 * flown);
    // The page holds 0.1 mm; the release instant's estimate adds little on an exact flight.
    assert!(flown < 2e-4, "{flown} m");

    // Pictures from the side, from the front and orbiting: they differ, and the orbit has the
    // side animation's frames.
    let pics: Vec<PathBuf> = ["side.png", "front.png", "side.gif", "orbit.gif"].iter().map(|n| dir.join(n)).collect();
    for (p, extra) in
        pics.iter().zip([&["--frame", "60"][..], &["--frame", "60", "--view", "90,0"], &[], &["--orbit", "360"]])
    {
        let mut args = vec!["render", t, "--plane", "x,y", "--out", p.to_str().unwrap()];
        args.extend_from_slice(extra);
        run_ok(&args);
    }
    let bytes: Vec<Vec<u8>> = pics.iter().map(|p| std::fs::read(p).unwrap()).collect();
    assert_ne!(bytes[0], bytes[1], "the front view is the side view");
    assert_ne!(bytes[2], bytes[3], "the orbit is the side view");
    if let Some(ffprobe) = kinanim_testkit::tools::find_or_skip("ffprobe", test) {
        let frames = |p: &Path| {
            let o = Command::new(&ffprobe)
                .args(["-v", "error", "-count_frames", "-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
                .arg(p)
                .output()
                .unwrap();
            String::from_utf8_lossy(&o.stdout).trim().to_string()
        };
        assert_eq!(frames(&pics[2]), frames(&pics[3]));
    }
}

/// Coordination on throws in space: twelve throws at a wall 1.5 m away (target height 0.5 m),
/// each released at another fraction of another frame and turned another way. Each session
/// row's miss is the generator's miss at the wall (the flight in space, solved here), and the
/// paper's ballistic model given the row's speed, elevation, height and x gives that miss
/// too; `kinanim coord` analyses the block.
#[test]
fn coordination_sees_throws_in_space_at_their_miss_in_space() {
    let test = "coordination_sees_throws_in_space_at_their_miss_in_space";
    let dir = scratch("in_space", test);
    let (wall_x, target_y) = (1.5, 0.5);
    let mut rng = kinanim_testkit::rig::Noise::new(16);
    let mut truth = Vec::new();
    for k in 0..12 {
        let spec = Spec { yaw_rad: -0.35 + 0.7 * rng.uniform(), release_s: (49.0 + 8.0 * rng.uniform()) / RATE_HZ };
        write_trc(&dir.join(format!("throw_{:02}.trc", k + 1)), &throw(spec));
        let (at, v) = release(spec);
        let t = (wall_x - at[0]) / v[0];
        truth.push((at[1] + v[1] * t - 0.5 * G * t * t - target_y, at[2] + v[2] * t, v[2].atan2(v[0]).to_degrees()));
    }
    let d = dir.to_str().unwrap();
    let target = format!("{wall_x},{target_y}");
    let out = dir.join("coord");
    let o =
        kinanim(&["coord", d, "--plane", "x,y", "--target", &target, "--block", "12", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("session.csv")).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.last(), Some(&"lateral_miss_m"), "{csv}");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut n = 0;
    for (line, (miss, lateral, azimuth)) in lines.zip(&truth) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
        // The flight is exact and fitted exactly: rounding only.
        assert!((v[col("miss_m")] - miss).abs() < 1e-9, "{line}: miss {miss}");
        assert!((v[col("lateral_miss_m")] - lateral).abs() < 1e-9, "{line}: lateral {lateral}");
        // The azimuth is the flight's, and the flight is exact.
        assert!((v[col("azimuth_deg")] - azimuth).abs() < 1e-6, "{line}: azimuth {azimuth}");
        let target = kinanim_ball::Target { x_m: wall_x, y_m: target_y, plane: kinanim_ball::TargetPlane::Vertical };
        let model = kinanim_coord::Ballistic { release_x_m: v[col("x_m")], target };
        let predicted = kinanim_coord::ResultFunction::miss(
            &model,
            [v[col("speed_m_per_s")], v[col("angle_deg")].to_radians(), v[col("height_m")]],
        );
        assert!((predicted - miss).abs() < 1e-9, "{line}: the model says {predicted}, the flight {miss}");
        n += 1;
    }
    assert_eq!(n, 12);
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("coord.json")).unwrap()).unwrap();
    assert_eq!(j["blocks"].as_array().map(Vec::len), Some(1), "{j}");
}
