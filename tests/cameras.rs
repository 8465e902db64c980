//! `kinanim calibrate` and `kinanim triangulate` as a user runs them, on files written from
//! kinanim-testkit's rig (three distorted cameras around the built-in throw moving sideways,
//! 0.3 px noise, one camera losing the wrist for some frames, one started late).

mod common;

use std::fmt::Write as _;

use common::{kinanim, scratch, stderr};
use kinanim_testkit::rig::{self, Noise};

const NOISE_PX: f64 = 0.3;
/// The third camera starts this many frames after the others.
const LATE: i64 = 4;
/// The ball's velocity across the throwing plane after release, m/s.
const BALL_VZ: f64 = 1.2;

/// What the test files hold: the truth per marker and frame, the markers' names, one pixel
/// file per camera, the calibration object's file and each camera's view of it.
struct Dataset {
    truth: Vec<Vec<[f64; 3]>>,
    /// The ball: in the hand at the finger's side, then flying with a lateral velocity
    /// (`BALL_VZ`) besides the throw's own; and the throw's truth.
    ball: Vec<[f64; 3]>,
    throw: kinanim_synth::TrialTruth,
    names: [&'static str; 5],
    pixels: Vec<std::path::PathBuf>,
    points: std::path::PathBuf,
    views: Vec<std::path::PathBuf>,
}

/// The rig's calibration object and the built-in throw, as three distorted cameras see them
/// (0.3 px noise; the front camera loses the wrist on frames 20–29, the back camera starts
/// `LATE` frames after the others).
fn dataset(dir: &std::path::Path) -> Dataset {
    dataset_with(dir, false)
}

/// [`dataset`], the ball followed beyond the calibrated volume too when `ball_beyond`.
fn dataset_with(dir: &std::path::Path, ball_beyond: bool) -> Dataset {
    let cams = rig::three_cameras(true);
    let mut noise = Noise::new(42);
    let frame = rig::calibration_frame();
    let mut points = String::from("id,x_m,y_m,z_m\n");
    for (id, x) in &frame {
        let _ = writeln!(points, "{id},{},{},{}", x[0], x[1], x[2]);
    }
    std::fs::write(dir.join("points.csv"), points).unwrap();
    let mut views = Vec::new();
    for c in &cams {
        let mut csv = String::from("id,u_px,v_px\n");
        for (id, x) in &frame {
            match c.see(*x) {
                Some(p) => {
                    let _ =
                        writeln!(csv, "{id},{},{}", p[0] + NOISE_PX * noise.normal(), p[1] + NOISE_PX * noise.normal());
                }
                None => {
                    let _ = writeln!(csv, "{id},,");
                }
            }
        }
        let f = dir.join(format!("{}_frame.csv", c.name));
        std::fs::write(&f, csv).unwrap();
        views.push(f);
    }
    let spec = kinanim_synth::SessionSpec { trials: 1, seed: 8, noise_mm: 0.0, ..Default::default() };
    let (throws, _) = kinanim_synth::session(&spec);
    let t = &throws[0].trial;
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    let chain: Vec<Vec<[f64; 3]>> =
        names.iter().map(|n| t.markers.iter().find(|m| m.name == *n).unwrap().positions_m.clone()).collect();
    let truth = rig::with_lateral_motion(&chain, t.sample_rate_hz);
    let n = truth[0].len();
    let throw = throws[0].truth.clone();
    let ball_2d = &t.markers.iter().find(|m| m.name == "ball").unwrap().positions_m;
    let r = (throw.release_frame - 1) as usize;
    let z_release = truth[4][r][2];
    let ball: Vec<[f64; 3]> = (0..n)
        .map(|f| {
            let since = f as f64 / t.sample_rate_hz - throw.release_time_s;
            let z = if f <= r { truth[4][f][2] } else { z_release + BALL_VZ * since };
            [ball_2d[f][0], ball_2d[f][1], z]
        })
        .collect();
    let tracks: Vec<&Vec<[f64; 3]>> = truth.iter().chain(std::iter::once(&ball)).collect();
    let all_names: Vec<&str> = names.iter().chain(&["ball"]).copied().collect();
    let mut pixels = Vec::new();
    for (k, c) in cams.iter().enumerate() {
        let start = if k == 2 { LATE as usize } else { 0 };
        let path = dir.join(format!("{}_pixels.csv", c.name));
        // The front camera loses the wrist for frames 20–29; the ball is followed only inside
        // the calibrated volume (x up to 1.5 m): beyond it the lenses' models extrapolate.
        let hidden = |m: usize, f: usize| {
            (k == 1 && m == 3 && (20..30).contains(&f)) || (m == 5 && !ball_beyond && tracks[m][f][0] > 1.5)
        };
        write_pixels(&path, c, &all_names, &tracks, start, t.sample_rate_hz, hidden, &mut noise);
        pixels.push(path);
    }
    Dataset { truth, ball, throw, names, pixels, points: dir.join("points.csv"), views }
}

/// A camera's pixel file of `tracks` (one per name), as `kinanim track --pixels` writes it:
/// the truth's frames from `from` on, numbered from 0; each sample in view and not
/// `hidden(marker, frame)` seen with 0.3 px noise.
#[allow(clippy::too_many_arguments)]
fn write_pixels(
    path: &std::path::Path,
    camera: &rig::TrueCamera,
    names: &[&str],
    tracks: &[&Vec<[f64; 3]>],
    from: usize,
    rate_hz: f64,
    hidden: impl Fn(usize, usize) -> bool,
    noise: &mut Noise,
) {
    let mut csv = format!("# kinanim pixels sample_rate_hz={rate_hz}\nframe,time_s");
    for name in names {
        let _ = write!(csv, ",{name}_u,{name}_v");
    }
    csv.push('\n');
    for f in from..tracks[0].len() {
        let own = f - from;
        let _ = write!(csv, "{own},{}", own as f64 / rate_hz);
        for (m, track) in tracks.iter().enumerate() {
            match camera.see(track[f]).filter(|_| !hidden(m, f) && track[f].iter().all(|x| x.is_finite())) {
                Some(p) => {
                    let _ = write!(csv, ",{},{}", p[0] + NOISE_PX * noise.normal(), p[1] + NOISE_PX * noise.normal());
                }
                None => csv.push_str(",,"),
            }
        }
        csv.push('\n');
    }
    std::fs::write(path, csv).unwrap();
}

/// `kinanim calibrate` of the given cameras' views (radial and tangential lens), to `out`.
fn calibrate(d: &Dataset, cameras: &[usize], out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["calibrate".to_string(), "--points".into(), d.points.display().to_string()];
    for &k in cameras {
        args.push("--camera".into());
        args.push(d.views[k].display().to_string());
    }
    // The rig's lenses have tangential distortion too: the model that matches them.
    args.extend(["--lens", "tangential", "--size", "1920x1080", "--out"].map(String::from));
    args.push(out.display().to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    kinanim(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// A trial's 3-D RMS error against the truth (metres) and the samples it rests on.
fn error(trial_csv: &std::path::Path, d: &Dataset) -> (f64, usize) {
    let trial = kinanim_io::read_trial(trial_csv, &Default::default()).unwrap();
    let (mut sum, mut count) = (0.0, 0usize);
    for m in &trial.markers {
        let Some(k) = d.names.iter().position(|n| *n == m.name) else { continue };
        for (f, p) in m.positions_m.iter().enumerate() {
            let want = d.truth[k][trial.frame_numbers[f] as usize];
            if p[0].is_nan() || !want[0].is_finite() {
                continue;
            }
            sum += (0..3).map(|i| (p[i] - want[i]).powi(2)).sum::<f64>();
            count += 1;
        }
    }
    ((sum / count as f64).sqrt(), count)
}

#[test]
fn three_cameras_calibrate_and_triangulate_a_throw_in_3d() {
    let dir = scratch("cameras", "three_cameras_calibrate_and_triangulate_a_throw_in_3d");
    let d = dataset(&dir);
    let cams = rig::three_cameras(true);
    let cal = dir.join("cal.json");
    let coefs = dir.join("coefs.csv");
    let o = calibrate(&d, &[0, 1, 2], &cal, &["--dltdv", coefs.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    eprintln!("{text}");
    assert_eq!(text.matches("reprojection RMS").count(), 3, "{text}");
    let loaded = kinanim_camera::CalibrationFile::load(&cal).unwrap();
    for (c, t) in loaded.cameras.iter().zip(&cams) {
        let rms = c.rms_px.unwrap();
        assert!(rms[0] <= 0.33 && rms[1] <= 0.33, "{}: {rms:?}", c.name);
        let e = c.camera.centre_m().iter().zip(t.centre_m).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        assert!(e < 0.01 * 5.0, "{}: centre {e} m off", c.name);
    }
    let dltdv = std::fs::read_to_string(&coefs).unwrap();
    assert_eq!(dltdv.lines().count(), 11);
    assert!(dltdv.lines().all(|l| l.split(',').count() == 3));
    let inputs = &d.pixels;
    let names = d.names;
    let run = |offset: Option<&str>, out: &str| {
        let out = dir.join(out);
        let mut a = vec!["triangulate".to_string(), "--calibration".into(), cal.display().to_string()];
        a.extend(inputs.iter().map(|p| p.display().to_string()));
        if let Some(o) = offset {
            a.push(format!("--offset={o}"));
        }
        a.push("--out".into());
        a.push(out.display().to_string());
        (kinanim(&a.iter().map(String::as_str).collect::<Vec<_>>()), out)
    };
    // Without the offset: a warning that names the late camera and its offset, exactly.
    let (o, _) = run(None, "unsynced.csv");
    assert!(o.status.success(), "{}", stderr(&o));
    let warn = stderr(&o);
    assert!(
        warn.contains("camera 3") && warn.contains("back_pixels.csv") && warn.contains(&format!("offset {LATE}")),
        "{warn}"
    );
    // With it: no warning, and the markers where they were.
    let (o, out) = run(Some(&format!("0,0,{LATE}")), "trial.csv");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let trial = kinanim_io::read_trial(&out, &Default::default()).unwrap();
    assert_eq!(trial.dims, 3);
    assert_eq!(trial.markers.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(), [&names[..], &["ball"]].concat());
    let (rms, count) = error(&out, &d);
    eprintln!("{count} samples, 3-D RMS error {:.3} mm", 1e3 * rms);
    // The bound with radial distortion modelled (the rig's lenses distort).
    assert!(rms <= 1.5e-3 && count >= 355, "{rms} m over {count}");
    // The wrist's samples the front camera lost came from the other two, and say so.
    let samples = std::fs::read_to_string(dir.join("trial.csv.samples.csv")).unwrap();
    let header: Vec<&str> = samples.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "wrist_cams").unwrap();
    let row = |f: usize| samples.lines().nth(1 + f).unwrap().split(',').nth(col).unwrap().to_string();
    assert_eq!(row(25), "1+3", "the wrist on frame 25");
    assert_eq!(row(40), "1+2+3");
    // The DLTdv coefficients triangulate too (the lenses' distortion, which they lack, costs
    // accuracy: the rig's lenses distort by up to 2 px here).
    let from_dltdv = dir.join("dltdv.csv");
    let mut a = vec![
        "triangulate".to_string(),
        "--calibration".into(),
        coefs.display().to_string(),
        "--size".into(),
        "1920x1080".into(),
    ];
    a.extend(inputs.iter().map(|p| p.display().to_string()));
    a.extend([format!("--offset=0,0,{LATE}"), "--out".into(), from_dltdv.display().to_string()]);
    let o = kinanim(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let (rms_dlt, _) = error(&from_dltdv, &d);
    eprintln!("from the DLTdv coefficients: {:.3} mm", 1e3 * rms_dlt);
    assert!(rms_dlt < 10e-3 && rms_dlt > rms, "{rms_dlt}");
    // A 3-D trial analyses: its segments' lengths in space and its included angles, against the
    // truth's.
    let o = kinanim(&["analyze", out.to_str().unwrap(), "--target", "5,1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The ball's release in space against the throw's: its speed, elevation and azimuth.
    let f3 = &a["release"]["flight_3d"];
    let [vx, vy] = d.throw.release_velocity_m_per_s;
    let speed = (vx * vx + vy * vy + BALL_VZ * BALL_VZ).sqrt();
    let elevation = (vy / speed).asin().to_degrees();
    let azimuth = BALL_VZ.atan2(vx).to_degrees();
    eprintln!(
        "3-D release: {:.3} m/s (truth {speed:.3}), elevation {:.2}° ({elevation:.2}°), azimuth {:.2}° ({azimuth:.2}°), height {:.3} m ({:.3}), {} samples",
        f3["speed_m_per_s"], f3["elevation_deg"], f3["azimuth_deg"], f3["height_m"], d.throw.release_height_m, f3["samples"]
    );
    // Markers good to a millimetre over a fifth of a second of flight: about a centimetre per
    // second, a tenth of a degree (measured here: 0.003 m/s, 0.05°, 0.01°).
    assert!((f3["speed_m_per_s"].as_f64().unwrap() - speed).abs() < 0.02, "{f3}");
    assert!((f3["elevation_deg"].as_f64().unwrap() - elevation).abs() < 0.2, "{f3}");
    assert!((f3["azimuth_deg"].as_f64().unwrap() - azimuth).abs() < 0.2, "{f3}");
    assert!((f3["height_m"].as_f64().unwrap() - d.throw.release_height_m).abs() < 0.01, "{f3}");
    // At the wall 5 m away: the truth's projectile from its release state, and the ball's
    // lateral drift.
    let [x0, y0] = d.throw.release_position_m;
    let t = (5.0 - x0) / vx;
    let (height, lateral) =
        (y0 + vy * t - 0.5 * 9.81 * t * t, d.ball[(d.throw.release_frame - 1) as usize][2] + BALL_VZ * t);
    let out3 = &f3["outcome"];
    eprintln!(
        "at the wall: miss {} m (truth {:.4}), lateral {} m (truth {lateral:.4})",
        out3["miss_m"],
        height - 1.0,
        out3["lateral_miss_m"]
    );
    // A 0.03 m/s speed error over 0.75 s of flight, and the release's position: centimetres.
    assert!((out3["miss_m"].as_f64().unwrap() - (height - 1.0)).abs() < 0.03, "{out3}");
    assert!((out3["lateral_miss_m"].as_f64().unwrap() - lateral).abs() < 0.03, "{out3}");
    let dist =
        |p: [f64; 3], q: [f64; 3]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
    for (k, s) in a["segments"].as_array().unwrap().iter().enumerate() {
        let truth: Vec<f64> = (0..d.truth[k].len()).map(|f| dist(d.truth[k][f], d.truth[k + 1][f])).collect();
        let want = truth.iter().sum::<f64>() / truth.len() as f64;
        let got = s["length_3d_mean_m"].as_f64().unwrap();
        eprintln!("{}: {got:.4} m in space (truth {want:.4}), {:.4} m in the plane", s["name"], s["length_mean_m"]);
        // The markers' 0.9 mm RMS, averaged over 72 frames.
        assert!((got - want).abs() < 1e-3, "{}: {got} against {want}", s["name"]);
    }
    for (j, joint) in a["joints"].as_array().unwrap().iter().enumerate() {
        let (p, q, r) = (&d.truth[j], &d.truth[j + 1], &d.truth[j + 2]);
        let mut sq = 0.0;
        let mut n = 0;
        for (f, g) in joint["included_deg"].as_array().unwrap().iter().enumerate() {
            let Some(g) = g.as_f64() else { continue };
            let frame = f; // the trial counts frames from 0, as the truth does
            let (u, v) = (sub(p[frame], q[frame]), sub(r[frame], q[frame]));
            let want = (dot(u, v) / (dot(u, u) * dot(v, v)).sqrt()).clamp(-1.0, 1.0).acos().to_degrees();
            sq += (g - want).powi(2);
            n += 1;
        }
        let rms = (sq / n as f64).sqrt();
        eprintln!("{}: included angle RMS error {rms:.3}° over {n} frames", joint["name"]);
        // A millimetre across segments of 9–50 cm: well under a degree.
        assert!(rms < 1.0 && n > 60, "{}: {rms}°", joint["name"]);
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The same two cameras' markers triangulated by kinanim and by OpenCV (opencv-python from
/// PyPI: cv2.undistortPoints, then cv2.triangulatePoints) from the same calibration: kinanim's
/// error against the truth is no larger (its linear point is refined through the lens model,
/// OpenCV's is the linear DLT's). With two cameras the refinement barely moves the point, so
/// the two errors are equal to 0.1 %; the bound says kinanim is not the worse of the two.
#[test]
fn two_cameras_triangulate_no_worse_than_opencv() {
    let test = "two_cameras_triangulate_no_worse_than_opencv";
    let Some(python) = kinanim_testkit::tools::find_or_skip("python3", test) else { return };
    let probe = std::process::Command::new(&python).args(["-c", "import cv2"]).output().unwrap();
    if !probe.status.success() {
        kinanim_testkit::testdata::skip_or_fail(test, "python3 has no cv2 (pip install opencv-python-headless)");
        return;
    }
    let dir = scratch("cameras", test);
    let d = dataset(&dir);
    let cal = dir.join("cal2.json");
    assert!(calibrate(&d, &[0, 1], &cal, &[]).status.success());
    let ours = dir.join("kinanim.csv");
    let o = kinanim(&[
        "triangulate",
        "--calibration",
        cal.to_str().unwrap(),
        d.pixels[0].to_str().unwrap(),
        d.pixels[1].to_str().unwrap(),
        "--out",
        ours.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let theirs = dir.join("opencv.csv");
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/opencv_triangulate.py");
    let o = std::process::Command::new(&python)
        .arg(&script)
        .args([&cal, &d.pixels[0], &d.pixels[1], &theirs])
        .arg("3")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    eprintln!("opencv: {}", String::from_utf8_lossy(&o.stdout));
    let (e_ours, n_ours) = error(&ours, &d);
    let (e_cv, n_cv) = error(&theirs, &d);
    eprintln!("two cameras: kinanim {:.3} mm over {n_ours}, OpenCV {:.3} mm over {n_cv}", 1e3 * e_ours, 1e3 * e_cv);
    assert_eq!(n_ours, n_cv, "the same samples");
    assert!(e_ours <= e_cv * 1.001, "kinanim {e_ours} against OpenCV {e_cv}");
    // Both are far from wrong: two cameras 70° apart, 0.3 px, about 2 mm a pixel.
    assert!(e_cv < 3e-3, "{e_cv}");
}

/// `kinanim angles` on a 3-D CSV of two marker clusters whose frames differ by a known Z-X-Y
/// turn (built here from elementary rotations): the CSV it writes gives the turn back in
/// degrees, to rounding, and a 2-D trial is refused in one line.
#[test]
fn joint_angles_from_marker_clusters_through_the_command() {
    let dir = scratch("cameras", "joint_angles_from_marker_clusters_through_the_command");
    let about = |axis: usize, t: f64| -> [[f64; 3]; 3] {
        let (s, c) = t.sin_cos();
        match axis {
            0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
            1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
            _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
        }
    };
    let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| -> [[f64; 3]; 3] {
        std::array::from_fn(|r| std::array::from_fn(|c| (0..3).map(|k| a[r][k] * b[k][c]).sum()))
    };
    let at = |o: [f64; 3], r: [[f64; 3]; 3], l: [f64; 3]| -> [f64; 3] {
        std::array::from_fn(|i| o[i] + (0..3).map(|k| r[i][k] * l[k]).sum::<f64>())
    };
    let mut csv = String::from("# units=m sample_rate_hz=100\nframe,time_s");
    for m in ["uo", "uy", "up", "fo", "fy", "fp"] {
        let _ = write!(csv, ",{m}_x,{m}_y,{m}_z");
    }
    csv.push('\n');
    let n = 30;
    let mut truth = Vec::new();
    for f in 0..n {
        let s = f as f64 / n as f64;
        let rp = mul(about(1, 0.4 * s), about(0, 0.2));
        let t = [0.3 * s, -0.2 + 0.5 * s, 0.7 - s];
        let rd = mul(rp, mul(mul(about(2, t[0]), about(0, t[1])), about(1, t[2])));
        let (op, od) = ([0.0, 1.2, 0.1], [0.2, 1.0, 0.15]);
        let pts = [
            op,
            at(op, rp, [0.0, 0.3, 0.0]),
            at(op, rp, [0.05, 0.1, 0.0]),
            od,
            at(od, rd, [0.0, 0.25, 0.0]),
            at(od, rd, [0.0, 0.0, 0.05]),
        ];
        let _ = write!(csv, "{f},{}", f as f64 / 100.0);
        for p in pts {
            let _ = write!(csv, ",{},{},{}", p[0], p[1], p[2]);
        }
        csv.push('\n');
        truth.push(t);
    }
    let trial = dir.join("clusters.csv");
    std::fs::write(&trial, csv).unwrap();
    let spec = dir.join("segments.toml");
    std::fs::write(
        &spec,
        "[[segment]]\nname = \"upper_arm\"\norigin = \"uo\"\naxis = \"y\"\ntoward = \"uy\"\nplane_axis = \"x\"\nplane = \"up\"\n\n\
         [[segment]]\nname = \"forearm\"\norigin = \"fo\"\naxis = \"y\"\ntoward = \"fy\"\nplane_axis = \"z\"\nplane = \"fp\"\n\n\
         [[joint]]\nname = \"elbow\"\nproximal = \"upper_arm\"\ndistal = \"forearm\"\nsequence = \"Z-X-Y\"\n",
    )
    .unwrap();
    let out = dir.join("angles.csv");
    let said = angles_command(&trial, &spec, &out);
    assert!(said.contains("elbow (ZXY, 30 of 30 frames)"), "{said}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "frame,time_s,elbow_Z_deg,elbow_X_deg,elbow_Y_deg,elbow_near_lock");
    for (line, t) in lines.zip(&truth) {
        let cells: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        for k in 0..3 {
            // The CSV's coordinates are printed to the shortest round trip: rounding only.
            assert!((cells[2 + k] - t[k].to_degrees()).abs() < 1e-9, "{line}: {t:?}");
        }
        assert_eq!(cells[5], 0.0);
    }
    // A 2-D trial has no segment frames.
    let flat = dir.join("flat.csv");
    std::fs::write(&flat, "frame,uo_x,uo_y\n0,0,0\n1,0,1\n").unwrap();
    let o = kinanim(&["angles", flat.to_str().unwrap(), "--segments", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim().lines().count(), 1);
}

/// `kinanim calibrate --wand`: the cameras from a small object (a 0.6 m cube of 27 points)
/// refined by a 0.5 m wand's 600 positions; the throw triangulated with them comes within 10 %
/// of the large frame's accuracy on the same pixel files, and the wand's length and CV are
/// printed.
/// `kinanim angles TRIAL --segments SPEC --out OUT`, asserted to succeed; what it printed.
fn angles_command(trial: &std::path::Path, spec: &std::path::Path, out: &std::path::Path) -> String {
    let o = kinanim(&[
        "angles",
        trial.to_str().unwrap(),
        "--segments",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `kinanim triangulate` of the dataset's pixel files with `cal`, the late camera's offset
/// given; the trial written to `out`.
fn triangulate_late(d: &Dataset, cal: &std::path::Path, out: &std::path::Path) -> std::path::PathBuf {
    let mut a = vec!["triangulate".to_string(), "--calibration".into(), cal.display().to_string()];
    a.extend(d.pixels.iter().map(|p| p.display().to_string()));
    a.extend([format!("--offset=0,0,{LATE}"), "--out".into(), out.display().to_string()]);
    let o = kinanim(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    out.to_path_buf()
}

/// A 0.5 m wand waved through the volume at 600 instants (centres spread like a person's
/// waving, directions uniform), each camera's view of both ends with 0.3 px noise, one file
/// per camera (`frame,a_u_px,a_v_px,b_u_px,b_v_px`).
fn wand_views(dir: &std::path::Path, cams: &[rig::TrueCamera], noise: &mut Noise) -> Vec<std::path::PathBuf> {
    let mut wand_files = Vec::new();
    let mut pick = Noise::new(5);
    let mut wand_rows: Vec<String> = vec![String::from("frame,a_u_px,a_v_px,b_u_px,b_v_px\n"); cams.len()];
    for frame in 0..600 {
        let u = |n: &mut Noise| 0.5 + 0.5 * (n.normal() / 3.0).clamp(-1.0, 1.0);
        let centre = [-0.7 + 2.0 * u(&mut pick), 0.3 + 1.8 * u(&mut pick), -0.6 + 1.2 * u(&mut pick)];
        let dir3 = [pick.normal(), pick.normal(), pick.normal()];
        let nd = (dir3[0] * dir3[0] + dir3[1] * dir3[1] + dir3[2] * dir3[2]).sqrt();
        let h = dir3.map(|x| 0.25 * x / nd);
        let (a, b) = (
            [centre[0] - h[0], centre[1] - h[1], centre[2] - h[2]],
            [centre[0] + h[0], centre[1] + h[1], centre[2] + h[2]],
        );
        for (k, c) in cams.iter().enumerate() {
            if let (Some(pa), Some(pb)) = (c.see(a), c.see(b)) {
                let _ = writeln!(
                    wand_rows[k],
                    "{frame},{},{},{},{}",
                    pa[0] + NOISE_PX * noise.normal(),
                    pa[1] + NOISE_PX * noise.normal(),
                    pb[0] + NOISE_PX * noise.normal(),
                    pb[1] + NOISE_PX * noise.normal()
                );
            }
        }
    }
    for (k, c) in cams.iter().enumerate() {
        let w = dir.join(format!("{}_wand.csv", c.name));
        std::fs::write(&w, &wand_rows[k]).unwrap();
        wand_files.push(w);
    }
    wand_files
}

#[test]
fn a_wand_through_the_command() {
    let dir = scratch("cameras", "a_wand_through_the_command");
    let d = dataset(&dir);
    let cams = rig::three_cameras(true);
    let mut noise = Noise::new(1234);
    let mut cube = String::from("id,x_m,y_m,z_m\n");
    let points: Vec<(String, [f64; 3])> = (0..27)
        .map(|k| {
            let c = |d: usize, lo: f64| lo + 0.3 * ((k / 3usize.pow(d as u32)) % 3) as f64;
            (format!("c{k}"), [c(0, 0.0), c(1, 0.9), c(2, -0.3)])
        })
        .collect();
    for (id, x) in &points {
        let _ = writeln!(cube, "{id},{},{},{}", x[0], x[1], x[2]);
    }
    std::fs::write(dir.join("cube.csv"), cube).unwrap();
    let mut args = vec!["calibrate".to_string(), "--points".into(), dir.join("cube.csv").display().to_string()];
    let wand_files = wand_views(&dir, &cams, &mut noise);
    for c in &cams {
        let mut view = String::from("id,u_px,v_px\n");
        for (id, x) in &points {
            if let Some(p) = c.see(*x) {
                let _ =
                    writeln!(view, "{id},{},{}", p[0] + NOISE_PX * noise.normal(), p[1] + NOISE_PX * noise.normal());
            }
        }
        let f = dir.join(format!("{}_cube.csv", c.name));
        std::fs::write(&f, view).unwrap();
        args.push("--camera".into());
        args.push(f.display().to_string());
    }
    for w in &wand_files {
        args.push("--wand".into());
        args.push(w.display().to_string());
    }
    let cal = dir.join("wand_cal.json");
    args.extend(["--wand-length", "0.5", "--lens", "tangential", "--out"].map(String::from));
    args.push(cal.display().to_string());
    let o = kinanim(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    eprintln!("{text}");
    let wand_line = text.lines().find(|l| l.starts_with("wand:")).unwrap_or_else(|| panic!("{text}"));
    assert!(wand_line.contains("length 0.50"), "{wand_line}");
    // Triangulated with the wand's cameras and with the large frame's, the same pixel files.
    let big_cal = dir.join("big_cal.json");
    assert!(calibrate(&d, &[0, 1, 2], &big_cal, &[]).status.success());
    let tri = |cal: &std::path::Path, out: &str| error(&triangulate_late(&d, cal, &dir.join(out)), &d).0;
    let (e_wand, e_big) = (tri(&cal, "wand_trial.csv"), tri(&big_cal, "big_trial.csv"));
    eprintln!("throw: {:.3} mm with the wand's cameras, {:.3} mm with the large frame's", 1e3 * e_wand, 1e3 * e_big);
    assert!(e_wand <= 1.1 * e_big, "{e_wand} against {e_big}");
}

/// Regression: a ball followed beyond the side camera's view, seen there only by the two
/// cameras facing each other (their rays cross at a glancing angle, its positions go wrong by
/// centimetres), gave a release nine frames late, exit 0 and no word. Now triangulation says
/// how many of its samples are that uncertain, and the analysis that its flight is no
/// projectile.
#[test]
fn regression_a_ball_outside_the_calibrated_volume_is_warned_about() {
    let dir = scratch("cameras", "regression_a_ball_outside_the_calibrated_volume_is_warned_about");
    let d = dataset_with(&dir, true);
    let cal = dir.join("cal.json");
    assert!(calibrate(&d, &[0, 1, 2], &cal, &[]).status.success());
    let out = dir.join("trial.csv");
    let mut a = vec!["triangulate".to_string(), "--calibration".into(), cal.display().to_string()];
    a.extend(d.pixels.iter().map(|p| p.display().to_string()));
    a.extend([format!("--offset=0,0,{LATE}"), "--out".into(), out.display().to_string()]);
    let o = kinanim(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    // Past the side camera's view only the two facing cameras see it: their rays agree
    // (residuals under a pixel) but cross at a glancing angle.
    assert!(e.contains("ball:") && e.contains("uncertain by more than"), "{e}");
    assert!(!e.contains("hip:"), "the markers inside the volume are not warned about: {e}");
    let o = kinanim(&["analyze", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let warnings = v["warnings"].to_string();
    assert!(warnings.contains("miss a projectile"), "{warnings}");
}

/// Part 6's segment clusters through parts 1–3: three markers rigidly on the upper arm and
/// three on the forearm of the throw (kinanim_testkit::rig::cluster), seen by the three
/// distorted cameras, triangulated and given to `kinanim angles` (the elbow in Z-X-Y, as the
/// ISB recommends): the angles from the triangulated clusters against those from the true
/// positions, through the same command.
#[test]
fn marker_clusters_triangulated_give_the_elbows_angles() {
    let dir = scratch("cameras", "marker_clusters_triangulated_give_the_elbows_angles");
    let d = dataset(&dir);
    let cal = dir.join("cal.json");
    assert!(calibrate(&d, &[0, 1, 2], &cal, &[]).status.success());
    let (shoulder, elbow, wrist) = (&d.truth[1], &d.truth[2], &d.truth[3]);
    let upper = rig::cluster(shoulder, elbow);
    let fore = rig::cluster(elbow, wrist);
    let names = ["u1", "u2", "u3", "f1", "f2", "f3"];
    let tracks: Vec<&Vec<[f64; 3]>> = upper.iter().chain(fore.iter()).collect();
    let n = tracks[0].len();
    // The true positions as a 3-D CSV, and each camera's pixels of them.
    let mut truth_csv = String::from("# units=m sample_rate_hz=30\nframe");
    for m in names {
        let _ = write!(truth_csv, ",{m}_x,{m}_y,{m}_z");
    }
    truth_csv.push('\n');
    for f in 0..n {
        let _ = write!(truth_csv, "{f}");
        for t in &tracks {
            let _ = write!(truth_csv, ",{},{},{}", t[f][0], t[f][1], t[f][2]);
        }
        truth_csv.push('\n');
    }
    std::fs::write(dir.join("clusters_truth.csv"), truth_csv).unwrap();
    let mut noise = Noise::new(99);
    let mut pixel_files = Vec::new();
    for c in rig::three_cameras(true) {
        let path = dir.join(format!("{}_clusters.csv", c.name));
        write_pixels(&path, &c, &names, &tracks, 0, 30.0, |_, _| false, &mut noise);
        pixel_files.push(path);
    }
    let measured = dir.join("clusters.csv");
    let mut a = vec!["triangulate".to_string(), "--calibration".into(), cal.display().to_string()];
    a.extend(pixel_files.iter().map(|p| p.display().to_string()));
    a.extend(["--out".into(), measured.display().to_string()]);
    let o = kinanim(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let spec = dir.join("segments.toml");
    std::fs::write(
        &spec,
        "[[segment]]\nname = \"upper_arm\"\norigin = \"u1\"\naxis = \"y\"\ntoward = \"u3\"\nplane_axis = \"x\"\nplane = \"u2\"\n\n\
         [[segment]]\nname = \"forearm\"\norigin = \"f1\"\naxis = \"y\"\ntoward = \"f3\"\nplane_axis = \"x\"\nplane = \"f2\"\n\n\
         [[joint]]\nname = \"elbow\"\nproximal = \"upper_arm\"\ndistal = \"forearm\"\nsequence = \"ZXY\"\n",
    )
    .unwrap();
    let angles = |trial: &std::path::Path, out: &str| -> Vec<Vec<f64>> {
        let out = dir.join(out);
        angles_command(trial, &spec, &out);
        std::fs::read_to_string(&out)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').skip(2).take(3).map(|c| c.parse().unwrap_or(f64::NAN)).collect())
            .collect()
    };
    let (got, want) =
        (angles(&measured, "measured_angles.csv"), angles(&dir.join("clusters_truth.csv"), "truth_angles.csv"));
    let mut sq = [0.0; 3];
    let mut count = 0;
    for (g, w) in got.iter().zip(&want) {
        if g.iter().chain(w).any(|x| x.is_nan()) {
            continue;
        }
        for k in 0..3 {
            sq[k] += (g[k] - w[k]).powi(2);
        }
        count += 1;
    }
    let rms = sq.map(|s| (s / count as f64).sqrt());
    eprintln!(
        "elbow Z-X-Y from triangulated clusters: RMS error {:.3}°, {:.3}°, {:.3}° over {count} frames",
        rms[0], rms[1], rms[2]
    );
    // Markers good to 0.9 mm on clusters 5–7 cm across: about 0.8° a segment, 1.1° for the
    // two; the axial angle (Y), carried by the clusters' widths alone, is the largest.
    assert!(count >= 60 && rms.iter().all(|r| *r < 2.0), "{rms:?} over {count}");
}

/// The trial's 3-D RMS error against the truth after the rigid motion that best aligns them
/// (Kabsch): for a calibration whose lab frame is a camera's, not the truth's.
fn aligned_error(trial_csv: &std::path::Path, d: &Dataset) -> f64 {
    use nalgebra::{Matrix3, Vector3};
    let trial = kinanim_io::read_trial(trial_csv, &Default::default()).unwrap();
    let mut pairs = Vec::new();
    for m in &trial.markers {
        let Some(k) = d.names.iter().position(|n| *n == m.name) else { continue };
        for (f, p) in m.positions_m.iter().enumerate() {
            let want = d.truth[k][trial.frame_numbers[f] as usize];
            if p[0].is_finite() && want[0].is_finite() {
                pairs.push((Vector3::from(*p), Vector3::from(want)));
            }
        }
    }
    let n = pairs.len() as f64;
    let (ca, cb) = pairs.iter().fold((Vector3::zeros(), Vector3::zeros()), |(a, b), (p, q)| (a + p / n, b + q / n));
    let h: Matrix3<f64> = pairs.iter().map(|(p, q)| (p - ca) * (q - cb).transpose()).sum();
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let s = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, (vt.transpose() * u.transpose()).determinant().signum()));
    let r = vt.transpose() * s * u.transpose();
    (pairs.iter().map(|(p, q)| (r * (p - ca) + cb - q).norm_squared()).sum::<f64>() / n).sqrt()
}

/// Part 5 without a calibration frame: three cameras placed from a wand alone (the essential
/// matrix from guessed focal lengths 10 % off, then the bundle adjustment), the throw
/// triangulated with them is within 10 % of the frame-calibrated cameras' error once the two
/// lab frames are aligned (the wand's frame is the first camera's), and the wand's length
/// comes out as it is.
#[test]
fn a_wand_alone_places_the_cameras_by_the_essential_matrix() {
    let dir = scratch("cameras", "a_wand_alone_places_the_cameras_by_the_essential_matrix");
    let d = dataset(&dir);
    let cams = rig::three_cameras(true);
    let mut noise = Noise::new(77);
    let wand = wand_views(&dir, &cams, &mut noise);
    // The true focal lengths are 2400, 3200 and 3200 px: guesses 10 % off either way.
    let mut args = vec!["calibrate".to_string()];
    for w in &wand {
        args.extend(["--wand".to_string(), w.display().to_string()]);
    }
    let cal = dir.join("wand_only.json");
    args.extend(
        [
            "--wand-length",
            "0.5",
            "--lens",
            "tangential",
            "--size",
            "1920x1080",
            "--focal-px",
            "2640,2880,3520",
            "--out",
        ]
        .map(String::from),
    );
    args.push(cal.display().to_string());
    let o = kinanim(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    eprintln!("{text}");
    assert!(text.contains("essential matrix"), "{text}");
    let wand_line = text.lines().find(|l| l.starts_with("wand:")).unwrap_or_else(|| panic!("{text}"));
    assert!(wand_line.contains("length 0.50"), "{wand_line}");
    let big_cal = dir.join("big_cal.json");
    assert!(calibrate(&d, &[0, 1, 2], &big_cal, &[]).status.success());
    let tri = |cal: &std::path::Path, out: &str| triangulate_late(&d, cal, &dir.join(out));
    // Both aligned to the truth the same way (the frame's cameras are in its axes already: the
    // alignment moves them by rounding only), so neither gets six free parameters the other lacks.
    let e_wand = aligned_error(&tri(&cal, "wand_trial.csv"), &d);
    let e_big = aligned_error(&tri(&big_cal, "big_trial.csv"), &d);
    eprintln!(
        "throw: {:.3} mm with the wand alone's cameras, {:.3} mm with the frame's (both aligned)",
        1e3 * e_wand,
        1e3 * e_big
    );
    assert!(e_wand <= 1.1 * e_big, "{e_wand} against {e_big}");
    // The focal lengths the adjustment found, against the rig's 12 and 16 mm over 5 µm.
    let focal: Vec<f64> = text
        .lines()
        .filter(|l| l.contains(" adjusted: "))
        .map(|l| l.rsplit(", f ").next().and_then(|f| f.trim_end_matches(" px").parse().ok()).unwrap_or(f64::NAN))
        .collect();
    assert_eq!(focal.len(), 3, "{text}");
    for (f, want) in focal.iter().zip([2400.0, 3200.0, 3200.0]) {
        // Printed to 0.1 px; the README states 0.2 %.
        assert!((f / want - 1.0).abs() < 0.002, "focal {f} px against {want} px");
    }
}
