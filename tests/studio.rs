//! `kinanim studio`: the server as a browser (and a hostile client) sees it, over real TCP.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use common::{kinanim, scratch, stderr};

/// The studio running on `target`, its address; killed when dropped.
struct Running {
    child: Child,
    addr: String,
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start(target: &Path) -> Running {
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinanim"))
        .arg("studio")
        .arg(target)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    // "kinanim studio: http://127.0.0.1:PORT/ (serving …)"
    let addr =
        line.split("http://").nth(1).and_then(|r| r.split('/').next()).unwrap_or_else(|| panic!("{line}")).to_string();
    assert!(addr.starts_with("127.0.0.1:"), "{line}");
    Running { child, addr }
}

/// ffmpeg's `testsrc` pattern as an H.264 clip of `size` and `frames` at 30 frames/s.
fn testsrc(ffmpeg: &Path, clip: &Path, size: &str, frames: usize) {
    let o = Command::new(ffmpeg)
        .args([
            "-hide_banner",
            "-loglevel",
            "error",
            "-y",
            "-f",
            "lavfi",
            "-i",
            &format!("testsrc=size={size}:rate=30"),
        ])
        .args(["-frames:v", &frames.to_string(), "-pix_fmt", "yuv420p"])
        .arg(clip)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Sends `raw` as it is and returns the status code, the headers and the body.
fn exchange(addr: &str, raw: &[u8]) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    s.write_all(raw).unwrap();
    let mut reply = Vec::new();
    let _ = s.read_to_end(&mut reply);
    let split = reply
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("{:?}", String::from_utf8_lossy(&reply)));
    let head = String::from_utf8_lossy(&reply[..split]).to_string();
    let status = head.split_whitespace().nth(1).and_then(|c| c.parse().ok()).unwrap_or(0);
    (status, head, reply[split + 4..].to_vec())
}

fn get(addr: &str, path: &str) -> (u16, String, Vec<u8>) {
    exchange(addr, format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").as_bytes())
}

/// The must-show: only the named folder is readable (a `..`, an absolute path, a link leading
/// out are refused), a malformed request gets an error and the server goes on, frames come
/// whole and in range; a missing folder is one line, exit 2.
#[test]
fn the_studio_serves_its_folder_and_nothing_else() {
    let test = "the_studio_serves_its_folder_and_nothing_else";
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", test) else { return };
    let dir = scratch("studio", test);
    let inside = dir.join("in");
    std::fs::create_dir_all(&inside).unwrap();
    std::fs::write(dir.join("secret.txt"), "not for the browser").unwrap();
    let clip = inside.join("clip.mp4");
    testsrc(&ffmpeg, &clip, "320x240", 24);
    #[cfg(unix)]
    {
        let link = inside.join("link.txt");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(dir.join("secret.txt"), &link).unwrap();
    }
    let studio = start(&clip);
    let a = studio.addr.as_str();

    let (status, head, body) = get(a, "/");
    assert_eq!(status, 200, "{head}");
    assert!(String::from_utf8_lossy(&body).contains("kinanim studio"));
    assert!(head.contains("Content-Security-Policy: default-src 'self'"), "{head}");
    let (status, _, body) = get(a, "/api/files");
    assert_eq!(status, 200);
    let files: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(files["open"], "clip.mp4", "{files}");
    assert!(
        files["files"].as_array().unwrap().iter().any(|f| f["path"] == "clip.mp4" && f["kind"] == "video"),
        "{files}"
    );
    assert!(!String::from_utf8_lossy(&body).contains("secret"), "a file outside the folder listed: {files}");
    let (status, _, body) = get(a, "/api/video?path=clip.mp4");
    assert_eq!(status, 200);
    let info: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(
        (info["width"].as_u64(), info["height"].as_u64(), info["frames"].as_u64()),
        (Some(320), Some(240), Some(24)),
        "{info}"
    );
    // Frames: JPEG (SOI … EOI), the last one there, one past it not.
    for k in [5, 0, 23] {
        let (status, head, jpeg) = get(a, &format!("/api/frame?path=clip.mp4&index={k}"));
        assert_eq!(status, 200, "{head}");
        assert!(head.contains("Content-Type: image/jpeg"), "{head}");
        assert!(jpeg.starts_with(&[0xff, 0xd8]) && jpeg.ends_with(&[0xff, 0xd9]), "frame {k}: not a whole JPEG");
    }
    assert_eq!(get(a, "/api/frame?path=clip.mp4&index=24").0, 404);

    // Refused: outside the folder, by any spelling.
    for path in [
        "/api/frame?path=../secret.txt&index=0",
        "/api/video?path=..%2Fsecret.txt",
        "/api/video?path=%2Fetc%2Fpasswd",
        "/api/video?path=in%2F..%2F..%2Fsecret.txt",
        #[cfg(unix)]
        "/api/video?path=link.txt",
    ] {
        let (status, head, body) = get(a, path);
        assert_eq!(status, 403, "{path}: {head}");
        assert!(!String::from_utf8_lossy(&body).contains("not for the browser"), "{path}");
    }
    assert_eq!(get(a, "/../secret.txt").0, 404);
    assert_eq!(get(a, "/api/frame?path=clip.mp4&index=-1").0, 400);
    assert_eq!(get(a, "/api/frame?path=%zz&index=0").0, 400);
    // Malformed requests: an error each, and the server goes on.
    let (status, _, _) = exchange(a, b"GARBAGE\r\n\r\n");
    assert_eq!(status, 400);
    let (status, _, _) = exchange(a, b"POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
    assert_eq!(status, 405);
    let (status, _, _) = exchange(a, b"GET / HTTP/1.1\r\nthis line is no header\r\nConnection: close\r\n\r\n");
    assert_eq!(status, 400);
    let (status, _, _) = exchange(
        a,
        b"GET /api/frame?path=clip.mp4&index=99999999999999999999999 HTTP/1.1\r\nConnection: close\r\n\r\n",
    );
    assert_eq!(status, 400);
    assert_eq!(get(a, "/").0, 200, "the server answers after the malformed requests");

    // The page in Chromium: the first frame, then the keys step, jump and come back; nothing
    // is fetched from anywhere but the studio.
    let url = format!("http://{a}/");
    let shot = dir.join("studio.png");
    if let Some(seen) = common::in_chromium("studio_step.mjs", &[Path::new(&url), &shot], test) {
        assert_eq!(seen["first"], 0, "{seen}");
        let steps: Vec<(String, i64)> = seen["steps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| (s[0].as_str().unwrap().to_string(), s[1].as_i64().unwrap()))
            .collect();
        let want =
            [("ArrowRight", 1), ("ArrowRight", 2), ("ArrowRight", 3), ("ArrowLeft", 2), ("End", 23), ("Home", 0)];
        assert_eq!(steps, want.map(|(k, f)| (k.to_string(), f)), "{seen}");
        assert_eq!(seen["info"]["frames"], 24, "{seen}");
        assert!(seen["errors"].as_array().unwrap().is_empty(), "{seen}");
        assert!(seen["foreign"].as_array().unwrap().is_empty(), "{seen}");
        eprintln!("stepping back to a frame seen: {} ms", seen["back_ms"]);
    }
    drop(studio);

    let o = kinanim(&["studio", dir.join("missing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim().lines().count(), 1, "{}", stderr(&o));
}

/// Part 3 and 6, first form: the five markers clicked in turn on a frame land where they were
/// clicked (the page's own pixel, to the 1/s of a frame pixel a CSS pixel is), the page moves
/// to the next frame after the last, a marker dragged moves (undo and redo too), every change
/// is saved beside the video, and a reload shows the same samples.
#[test]
fn clicks_digitize_and_the_project_survives_a_reload() {
    let test = "clicks_digitize_and_the_project_survives_a_reload";
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", test) else { return };
    let dir = scratch("studio", test);
    let clip = dir.join("clip.mp4");
    let project = dir.join("clip.mp4.kinanim.json");
    let _ = std::fs::remove_file(&project);
    testsrc(&ffmpeg, &clip, "640x360", 12);
    let studio = start(&clip);
    let clicks = [[100.25, 300.0], [180.0, 200.5], [260.0, 150.0], [330.0, 120.0], [400.0, 100.0]];
    let query = dir.join("query.json");
    std::fs::write(&query, serde_json::json!({ "clicks": clicks, "drag": [200.0, 230.0] }).to_string()).unwrap();
    let url = format!("http://{}/", studio.addr);
    let shot = dir.join("digitized.png");
    let Some(seen) = common::in_chromium("studio_digitize.mjs", &[Path::new(&url), &shot, &query], test) else {
        return;
    };
    assert!(seen["errors"].as_array().unwrap().is_empty(), "{seen}");
    assert!(seen["foreign"].as_array().unwrap().is_empty(), "{seen}");
    assert_eq!(seen["frame_after_last"], 1, "after the last marker the next frame: {seen}");
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    // The canvas shows the 640 px frame on about 1000 CSS px: a click lands within one CSS
    // pixel, 0.64 frame pixels, of where it was aimed.
    for ((p, want), name) in seen["placed"].as_array().unwrap().iter().zip(clicks).zip(names) {
        assert_eq!(p["marker"], name, "{seen}");
        let (u, v) = (p["u"].as_f64().unwrap(), p["v"].as_f64().unwrap());
        assert!((u - want[0]).abs() < 0.7 && (v - want[1]).abs() < 0.7, "{name}: ({u}, {v}) for {want:?}");
    }
    // The file holds exactly what the page computed: the clicks, the drag, the provenance.
    let file: serde_json::Value = serde_json::from_slice(&std::fs::read(&project).unwrap()).unwrap();
    assert_eq!(file["kinanim_project"], 1);
    assert_eq!(file["video"], "clip.mp4");
    let sample = |name: &str| file["samples"][name][0].clone();
    for (k, name) in names.iter().enumerate() {
        let want = if k == 1 { &seen["dragged"] } else { &seen["placed"][k] };
        let s = sample(name);
        assert_eq!(
            (s[0].as_u64(), &s[1], &s[2], s[3].as_str()),
            (Some(0), &want["u"], &want["v"], Some("manual")),
            "{name}: {s}"
        );
    }
    let d = &seen["dragged"];
    assert!((d["u"].as_f64().unwrap() - 200.0).abs() < 0.7 && (d["v"].as_f64().unwrap() - 230.0).abs() < 0.7, "{d}");
    // Undo put the elbow back where it was clicked; redo moved it again.
    assert_eq!(seen["undone"]["shoulder"]["0"][0], seen["placed"][1]["u"], "{seen}");
    assert_eq!(seen["before"], seen["after"], "the reload shows what was saved");
    assert_eq!(seen["after"]["shoulder"]["0"][0], d["u"]);
    drop(studio);
}

/// Part 3, "click once and let track follow it": the five markers clicked on frame 0 of a
/// rendered throw (at the generator's own centres), then T: every frame's tracked sample is
/// within 0.5 px of the truth where the marker is wholly in view, the hand-placed frame keeps
/// its clicks and its provenance, and the file holds both kinds.
#[test]
fn a_click_on_each_marker_then_track_follows_them() {
    let test = "a_click_on_each_marker_then_track_follows_them";
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", test) else { return };
    let dir = scratch("studio", test);
    let video = dir.join("throw.mp4");
    let _ = std::fs::remove_file(dir.join("throw.mp4.kinanim.json"));
    let spec = kinanim_synth::SessionSpec { trials: 1, seed: 3, noise_mm: 0.0, ..Default::default() };
    let (throws, _) = kinanim_synth::session(&spec);
    let vs = kinanim_testkit::video::VideoSpec { seed: 3, ..Default::default() };
    let truth = kinanim_testkit::video::write_throw_video(&common::motion(&throws[0]), &vs, &video, &ffmpeg).unwrap();
    let clicks: Vec<[f64; 2]> =
        truth.markers_px.iter().map(|m| m[0].expect("every marker in view on frame 0")).collect();
    let studio = start(&video);
    let query = dir.join("query.json");
    std::fs::write(&query, serde_json::json!({ "clicks": clicks, "track": true }).to_string()).unwrap();
    let url = format!("http://{}/", studio.addr);
    let shot = dir.join("tracked.png");
    let Some(seen) = common::in_chromium("studio_digitize.mjs", &[Path::new(&url), &shot, &query], test) else {
        return;
    };
    assert!(seen["errors"].as_array().unwrap().is_empty(), "{seen}");
    assert!(seen["foreign"].as_array().unwrap().is_empty(), "{seen}");
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    let (mut n, mut missed, mut worst) = (0, 0, 0.0f64);
    for (k, name) in names.iter().enumerate() {
        let per = &seen["samples"][name];
        assert_eq!(per["0"][2], "manual", "{name}: {per}");
        assert_eq!(per["0"][0], seen["placed"][k]["u"], "{name}");
        for (f, t) in truth.markers_px[k].iter().enumerate().skip(1) {
            let (Some(t), true) = (t, truth.visible[k][f] >= 1.0) else { continue };
            let s = &per[f.to_string()];
            if s.is_null() {
                // Where the ball touches the finger the tracker leaves a few out (tests/track.rs).
                missed += 1;
                continue;
            }
            assert_eq!(s[2], "tracked", "{name} frame {f}: {s}");
            let e = (s[0].as_f64().unwrap() - t[0]).hypot(s[1].as_f64().unwrap() - t[1]);
            worst = worst.max(e);
            n += 1;
        }
    }
    eprintln!("{n} tracked samples, {missed} visible ones missed, worst {worst:.3} px from the truth");
    // The tracker's accuracy on these videos is 0.07 px RMS, 0.22 px worst, and it misses about
    // 1 % of the wholly visible samples (bench/trackpy_compare.sh: 8 of 683).
    assert!(n > 250 && worst < 0.5, "{n} samples, worst {worst} px");
    assert!(missed * 100 <= 3 * (n + missed), "{missed} of {} visible samples missed", n + missed);
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("throw.mp4.kinanim.json")).unwrap()).unwrap();
    let rows = file["samples"]["wrist"].as_array().unwrap();
    assert_eq!(rows[0][3], "manual");
    assert!(rows.iter().skip(1).all(|r| r[3] == "tracked") && rows.len() > 60, "{}", rows.len());
    drop(studio);
}

/// Part 4, first form: a stick's two ends clicked and its length typed, and the origin
/// clicked, calibrate the plane: the project holds PLANE.json's fields, kinanim's own
/// calibration of them gives the stick's pixel length over its length (to 1e-12), the page
/// shows that scale, and a reload keeps it.
#[test]
fn a_stick_and_an_origin_clicked_calibrate_the_plane() {
    let test = "a_stick_and_an_origin_clicked_calibrate_the_plane";
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", test) else { return };
    let dir = scratch("studio", test);
    let clip = dir.join("clip.mp4");
    let _ = std::fs::remove_file(dir.join("clip.mp4.kinanim.json"));
    testsrc(&ffmpeg, &clip, "640x360", 6);
    let studio = start(&clip);
    let clicks = [[100.0, 300.0], [180.0, 200.0], [260.0, 150.0], [330.0, 120.0], [400.0, 100.0]];
    let query = dir.join("query.json");
    let q = serde_json::json!({ "clicks": clicks, "calibrate": [[50.0, 320.0], [550.0, 320.0], [60.0, 330.0]], "length_m": 2.5 });
    std::fs::write(&query, q.to_string()).unwrap();
    let url = format!("http://{}/", studio.addr);
    let shot = dir.join("calibrated.png");
    let Some(seen) = common::in_chromium("studio_digitize.mjs", &[Path::new(&url), &shot, &query], test) else {
        return;
    };
    assert!(seen["errors"].as_array().unwrap().is_empty(), "{seen}");
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("clip.mp4.kinanim.json")).unwrap()).unwrap();
    let plane: kinanim_video::plane::PlaneFile = serde_json::from_value(file["calibration"].clone()).unwrap();
    let c = &seen["clicks"];
    let px = |k: usize| [c[k]["u"].as_f64().unwrap(), c[k]["v"].as_f64().unwrap()];
    let stick = plane.stick.unwrap();
    assert_eq!((stick.a_px, stick.b_px, stick.length_m, plane.origin_px), (px(0), px(1), 2.5, Some(px(2))), "{file}");
    let (calibration, report) = plane.calibration().unwrap();
    let want = (px(1)[0] - px(0)[0]).hypot(px(1)[1] - px(0)[1]) / 2.5;
    // The same division in two places: rounding only.
    assert!((report.px_per_m - want).abs() < 1e-12 * want, "{} against {want}", report.px_per_m);
    let at_origin = calibration.to_lab(px(2)[0], px(2)[1]);
    assert!(at_origin[0].abs() < 1e-12 && at_origin[1].abs() < 1e-12, "{at_origin:?}");
    assert!(seen["label"].as_str().unwrap().starts_with(&format!("{:.2} px/m", report.px_per_m)), "{seen}");
    assert_eq!(seen["reloaded"]["plane"], seen["calibration"]["plane"], "{seen}");
    drop(studio);
}
