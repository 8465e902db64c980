//! `kinanim studio`: the server as a browser (and a hostile client) sees it, over real TCP.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use common::{kinanim, scratch, stderr};

/// The studio running on `target`, its address; killed when dropped. Its standard error goes
/// to a file; when a test fails, the file and (where gdb can attach) every thread's stack are
/// printed, so a hang shows where the studio waits.
struct Running {
    child: Child,
    addr: String,
    stderr_file: std::path::PathBuf,
}

impl Drop for Running {
    fn drop(&mut self) {
        if std::thread::panicking() {
            let said = std::fs::read_to_string(&self.stderr_file).unwrap_or_default();
            eprintln!("--- the studio's standard error ({}):\n{said}", self.stderr_file.display());
            let pid = self.child.id().to_string();
            if let Ok(o) = Command::new("gdb").args(["-p", &pid, "-batch", "-ex", "thread apply all bt"]).output() {
                eprintln!("--- the studio's threads:\n{}", String::from_utf8_lossy(&o.stdout));
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Held by the tests that track a rendered throw in the browser: one such studio, its
/// Chromium and its tracker at a time on a two-core machine.
static TRACKING: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn start(target: &Path) -> Running {
    start_with(target, &[])
}

/// The studio on `target` with more options.
fn start_with(target: &Path, extra: &[&std::ffi::OsStr]) -> Running {
    let folder = if target.is_dir() { target } else { target.parent().unwrap() };
    let name = folder.file_name().unwrap().to_string_lossy();
    let stderr_file = folder.parent().unwrap().join(format!("{name}.studio.stderr"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinanim"))
        .arg("studio")
        .arg(target)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(&stderr_file).unwrap())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    // "kinanim studio: http://127.0.0.1:PORT/ (serving …)"
    let addr =
        line.split("http://").nth(1).and_then(|r| r.split('/').next()).unwrap_or_else(|| panic!("{line}")).to_string();
    assert!(addr.starts_with("127.0.0.1:"), "{line}");
    Running { child, addr, stderr_file }
}

/// ffmpeg's `testsrc` pattern as an H.264 clip of `size` and `frames` at 30 frames/s.
fn testsrc(ffmpeg: &Path, clip: &Path, size: &str, frames: usize) {
    let source = format!("testsrc=size={size}:rate=30");
    let frames = frames.to_string();
    common::ffmpeg_ok(
        ffmpeg,
        &["-f", "lavfi", "-i", &source, "-frames:v", &frames, "-pix_fmt", "yuv420p", &clip.to_string_lossy()],
    );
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
    let post_root = format!(
        "POST / HTTP/1.1\r\nHost: {a}\r\nContent-Type: application/json\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
    );
    assert_eq!(exchange(a, post_root.as_bytes()).0, 405);
    let (status, _, _) = exchange(a, b"GET / HTTP/1.1\r\nthis line is no header\r\nConnection: close\r\n\r\n");
    assert_eq!(status, 400);
    assert_eq!(get(a, "/api/frame?path=clip.mp4&index=99999999999999999999999").0, 400);
    // Other sites' pages: a request naming another host (DNS rebinding), one sent from another
    // origin, and a body that is not JSON (a form or a text/plain fetch needs no permission)
    // are refused, and nothing is written.
    let port = a.rsplit(':').next().unwrap();
    let (status, _, _) =
        exchange(a, format!("GET / HTTP/1.1\r\nHost: rebound.example:{port}\r\nConnection: close\r\n\r\n").as_bytes());
    assert_eq!(status, 403, "a foreign host name");
    let (status, _, _) =
        exchange(a, format!("GET /api/files HTTP/1.1\r\nHost: {a}\r\nConnection: close\r\n\r\n").as_bytes());
    assert_eq!(status, 200, "the studio's own name");
    let (status, _, _) = exchange(
        a,
        format!("GET /api/files HTTP/1.1\r\nHost: localhost:{port}\r\nConnection: close\r\n\r\n").as_bytes(),
    );
    assert_eq!(status, 200, "localhost");
    let put = |extra: &str| {
        let body = "{}";
        exchange(
            a,
            format!(
                "PUT /api/project?path=clip.mp4 HTTP/1.1\r\nHost: {a}\r\n{extra}Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
                body.len()
            )
            .as_bytes(),
        )
        .0
    };
    assert_eq!(put("Origin: http://evil.example\r\nContent-Type: application/json\r\n"), 403, "another origin");
    assert_eq!(put("Content-Type: text/plain\r\n"), 415, "not JSON");
    assert_eq!(put("Content-Type: application/json\r\n"), 400, "JSON, but not a project");
    assert!(!inside.join("clip.mp4.kinanim.json").exists(), "nothing written");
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
    let _one_at_a_time = TRACKING.lock().unwrap_or_else(|e| e.into_inner());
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

/// The must-show, the whole flow in one browser session: the five markers clicked on
/// frame 0 of a rendered throw, tracked, one marker dragged on a later frame, a stick of known
/// length and the origin clicked, the analysis shown, CSV/TRC/C3D and the report exported, the
/// page reloaded, and a second tab saving in between.
///
/// Checked against what nobody in the studio computed: the exported CSV read as text against
/// the clicked pixels through the stick's own formula (metres = (u − u₀, v₀ − v) · L / |b − a|,
/// within 1e-9 m: the CSV prints shortest round-trip floats, so only the two formulas'
/// rounding differs); the tracked samples against the generator's truth; the release the page
/// shows against the throw's truth and against `kinanim analyze` of the exported CSV; the TRC
/// and C3D read back by kinanim's readers; the report's page in the app.
#[test]
fn the_studio_digitizes_tracks_corrects_calibrates_and_exports_a_throw() {
    let test = "the_studio_digitizes_tracks_corrects_calibrates_and_exports_a_throw";
    let _one_at_a_time = TRACKING.lock().unwrap_or_else(|e| e.into_inner());
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", test) else { return };
    let dir = scratch("studio", test);
    let video = dir.join("throw.mp4");
    for f in [
        "throw.mp4.kinanim.json",
        "throw.mp4.kinanim.csv",
        "throw.mp4.kinanim.trc",
        "throw.mp4.kinanim.c3d",
        "throw.mp4.kinanim.html",
    ] {
        let _ = std::fs::remove_file(dir.join(f));
    }
    let spec = kinanim_synth::SessionSpec { trials: 1, seed: 5, noise_mm: 0.0, ..Default::default() };
    let (throws, _) = kinanim_synth::session(&spec);
    let vs = kinanim_testkit::video::VideoSpec { seed: 5, ..Default::default() };
    let truth = kinanim_testkit::video::write_throw_video(&common::motion(&throws[0]), &vs, &video, &ffmpeg).unwrap();
    let clicks: Vec<[f64; 2]> =
        truth.markers_px.iter().map(|m| m[0].expect("every marker in view on frame 0")).collect();
    // The elbow on frame 12, where the tracker has it: dragged 4 px right and 3 px down.
    let (drag_frame, drag_marker) = (12usize, 2usize);
    let elbow = truth.markers_px[drag_marker][drag_frame].expect("the elbow in view on frame 12");
    let drag_to = [elbow[0] + 4.0, elbow[1] + 3.0];
    // A stick along the floor from lab x = −0.5 m to 4.5 m (5 m, 1000 px in the generator's
    // camera), the origin where the generator put it.
    let lab_px = |x: f64, y: f64| [truth.origin_px[0] + truth.px_per_m * x, truth.origin_px[1] - truth.px_per_m * y];
    let q = serde_json::json!({
        "clicks": clicks,
        "drag": { "frame": drag_frame, "marker": drag_marker, "to": drag_to },
        "stick": [lab_px(-0.5, 0.0), lab_px(4.5, 0.0)],
        "length_m": 5.0,
        "origin": lab_px(0.0, 0.0),
    });
    let query = dir.join("query.json");
    std::fs::write(&query, q.to_string()).unwrap();
    let studio = start(&video);
    let url = format!("http://{}/", studio.addr);
    let Some(seen) = common::in_chromium("studio_flow.mjs", &[Path::new(&url), &dir, &query], test) else {
        return;
    };
    assert!(seen["errors"].as_array().unwrap().is_empty(), "{}", seen["errors"]);
    assert!(seen["foreign"].as_array().unwrap().is_empty(), "{}", seen["foreign"]);
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    let px = |p: &serde_json::Value| [p["u"].as_f64().unwrap(), p["v"].as_f64().unwrap()];

    // The calibration, as the test computes it from the page's own clicks.
    let (a, b, o) = (px(&seen["stick"][0]), px(&seen["stick"][1]), px(&seen["origin"]));
    let m_per_px = 5.0 / (b[0] - a[0]).hypot(b[1] - a[1]);
    let to_m = |u: f64, v: f64| [(u - o[0]) * m_per_px, (o[1] - v) * m_per_px];

    // The exported CSV, read as text: every sample the project holds, in metres, with its
    // provenance; nothing where it holds none.
    let exported: Vec<String> =
        seen["exports"].as_array().unwrap().iter().map(|e| e["written"].as_str().unwrap().to_string()).collect();
    let csv_path = dir.join("throw.mp4.kinanim.csv");
    assert_eq!(
        exported.iter().map(|p| Path::new(p).file_name().unwrap().to_string_lossy().into_owned()).collect::<Vec<_>>(),
        [
            "throw.mp4.kinanim.csv",
            "throw.mp4.kinanim.trc",
            "throw.mp4.kinanim.c3d",
            "throw.mp4.kinanim.csv",
            "throw.mp4.kinanim.trc",
            "throw.mp4.kinanim.c3d",
            "throw.mp4.kinanim.html"
        ]
    );
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{name} in {header:?}"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // The export holds what the page showed before the reload (the two-tab step came after it).
    let before = &seen["before"];
    let (mut manual, mut tracked, mut worst_m, mut worst_truth_px) = (0, 0, 0.0f64, 0.0f64);
    for (k, name) in names.iter().chain(["ball"].iter()).enumerate() {
        let (cx, cy, cs) = (col(&format!("{name}_x")), col(&format!("{name}_y")), col(&format!("{name}_src")));
        for (f, row) in rows.iter().enumerate() {
            let s = &before[name][f.to_string()];
            if s.is_null() {
                assert!(row[cx].is_empty() && row[cy].is_empty(), "{name} frame {f}: {row:?}");
                continue;
            }
            let (u, v) = (s[0].as_f64().unwrap(), s[1].as_f64().unwrap());
            let want = to_m(u, v);
            let got = [row[cx].parse::<f64>().unwrap(), row[cy].parse::<f64>().unwrap()];
            worst_m = worst_m.max((got[0] - want[0]).abs()).max((got[1] - want[1]).abs());
            assert_eq!(row[cs], s[2].as_str().unwrap(), "{name} frame {f}");
            if s[2] == "manual" {
                manual += 1;
            } else {
                tracked += 1;
                if k < 5 {
                    if let (Some(t), true) = (truth.markers_px[k][f], truth.visible[k][f] >= 1.0) {
                        worst_truth_px = worst_truth_px.max((u - t[0]).hypot(v - t[1]));
                    }
                }
            }
        }
    }
    eprintln!("{manual} manual, {tracked} tracked samples; CSV against the formula {worst_m:.2e} m; tracked against the truth {worst_truth_px:.3} px");
    assert!(worst_m <= 1e-9, "{worst_m} m");
    // The tracker is good to 0.22 px on these videos (tests/track.rs); 0.5 px leaves room.
    assert!(worst_truth_px < 0.5 && tracked > 250, "{tracked} tracked, worst {worst_truth_px} px");
    // Five clicks on frame 0 and the drag, each within one CSS pixel of its aim (the mouse
    // lands on whole CSS pixels, cut toward the top left), in frame pixels as the page shows
    // the frame.
    assert_eq!(manual, 6, "the clicks and the drag are the manual samples");
    let near = seen["frame_per_css"].as_f64().unwrap() + 1e-6;
    eprintln!("a click lands within {near:.3} frame px of its aim");
    for (k, name) in names.iter().enumerate() {
        let s = &before[name]["0"];
        assert_eq!((s[0].as_f64(), s[1].as_f64()), (Some(px(&seen["placed"][k])[0]), Some(px(&seen["placed"][k])[1])));
        let aim = clicks[k];
        assert!(
            (s[0].as_f64().unwrap() - aim[0]).abs() <= near && (s[1].as_f64().unwrap() - aim[1]).abs() <= near,
            "{name}: {s} for {aim:?}"
        );
    }
    let d = &before[names[drag_marker]][drag_frame.to_string()];
    assert_eq!(d[2], "manual", "the corrected sample carries its flag: {d}");
    assert_eq!([d[0].as_f64().unwrap(), d[1].as_f64().unwrap()], px(&seen["dragged"]));
    assert!((d[0].as_f64().unwrap() - drag_to[0]).abs() <= near && (d[1].as_f64().unwrap() - drag_to[1]).abs() <= near);
    // The list shows each sample's provenance on that frame: by hand, tracked or missing.
    for name in names.iter().chain(["ball"].iter()) {
        let s = &before[name][drag_frame.to_string()];
        let want = if s.is_null() { "missing" } else { s[2].as_str().unwrap() };
        assert_eq!(seen["listed"][name], want, "{name} on frame {drag_frame}: {}", seen["listed"]);
    }
    let row = &rows[drag_frame];
    assert_eq!(row[col("elbow_src")], "manual");
    assert_eq!(rows[drag_frame + 1][col("elbow_src")], "tracked", "its neighbours stay tracked");

    // The analysis the page showed is `kinanim analyze`'s of the exported CSV, and the throw's.
    let a = &seen["analysis"];
    let cli = kinanim(&["analyze", csv_path.to_str().unwrap(), "--json"]);
    assert!(cli.status.success(), "{}", stderr(&cli));
    let cli: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    // The page's JSON went through JavaScript, which writes 0.0 as 0: compared as numbers.
    assert!(same_numbers(&a["summary"]["release"], &cli["release"]), "the page's release is analyze's");
    assert!(same_numbers(&a["summary"]["joints"], &cli["joints"]), "the page's angles are analyze's");
    let speed = a["release"]["speed_m_per_s"].as_f64().unwrap();
    let want = throws[0].truth.release_speed_m_per_s;
    eprintln!("release speed {speed:.4} m/s in the studio, truth {want:.4}");
    // tests/track.rs's bound for a tracked throw, 0.05 m/s, and the clicked stick: its ends
    // within 0.64 px each on 1000 px, 0.1 % of about 6 m/s.
    assert!((speed - want).abs() <= 0.056, "{speed} against {want}");
    assert_eq!(a["joints"].as_array().unwrap().len(), 3);
    let fig = a["figure_px"][drag_frame].as_array().unwrap();
    assert_eq!(fig.len(), 5, "the figure's joints over the frame");
    let hip = &fig[0];
    let t = truth.markers_px[0][drag_frame].unwrap();
    // The figure's root is the hip as analysed: the tracked hip, back through the calibration.
    assert!((hip[0].as_f64().unwrap() - t[0]).hypot(hip[1].as_f64().unwrap() - t[1]) < 1.0, "{hip} against {t:?}");
    assert!(a["flight_px"].as_array().unwrap().len() > 10);

    // TRC and C3D read back by kinanim's readers, the same metres (TRC prints what CSV
    // prints; C3D stores 32-bit floats: 1e-6 m over a few metres).
    let from_csv = kinanim_io::read_trial(&csv_path, &Default::default()).unwrap();
    for (ext, tol) in [("trc", 1e-9), ("c3d", 1e-6)] {
        let t = kinanim_io::read_trial(&dir.join(format!("throw.mp4.kinanim.{ext}")), &Default::default()).unwrap();
        assert_eq!(t.frame_numbers.len(), from_csv.frame_numbers.len(), "{ext}");
        for (m, c) in t.markers.iter().zip(&from_csv.markers) {
            assert_eq!(m.label, c.label, "{ext}");
            for (p, q) in m.positions_m.iter().zip(&c.positions_m) {
                for i in 0..2 {
                    assert!(
                        p[i].is_nan() == q[i].is_nan() && (p[i].is_nan() || (p[i] - q[i]).abs() <= tol),
                        "{ext} {}",
                        m.label
                    );
                }
            }
        }
    }
    let html = std::fs::read_to_string(dir.join("throw.mp4.kinanim.html")).unwrap();
    assert!(html.contains("throw") && html.contains("data:image/jpeg;base64,"), "the report shows the video");
    assert!(seen["report_text"].as_str().unwrap().contains("release"), "{}", seen["report_text"]);
    assert_eq!(seen["help_shown"], true);

    // A reload shows the same state.
    assert_eq!(seen["before"], seen["after"]);
    assert_eq!(seen["calibration_before"], seen["calibration_after"]);
    assert_eq!(seen["analysis_after"]["summary"], a["summary"]);

    // The analysis follows the markers: without the elbow on frame 12 every joint's angle
    // there is gone (each of the three joints has the elbow on a side), and undo brings them
    // back.
    let f = &seen["follows"];
    assert!((0..3).all(|j| f["shown"][j].is_number() && f["hidden"][j].is_null()), "{f}");
    assert!(same_numbers(&f["restored"], &f["shown"]), "{f}");

    // Two tabs: the second tab's save was replaced by the first's, which said so; the file is
    // the first tab's, whole, one revision past the second's.
    let second = &seen["second_tab"];
    assert!(second["warning"].is_null(), "{second}");
    assert!(second["samples"]["hip"]["0"].is_null(), "the second tab hid the hip: {second}");
    let warning = seen["warning"].as_str().unwrap_or_default();
    assert!(warning.contains("another tab"), "{warning}");
    assert!(seen["warn_text"].as_str().unwrap().contains("another tab"));
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("throw.mp4.kinanim.json")).unwrap()).unwrap();
    assert_eq!(file["revision"], seen["final"]["revision"]);
    assert_eq!(file["revision"].as_u64(), second["revision"].as_u64().map(|r| r + 1));
    assert_eq!(file["samples"]["hip"][0][0], 0, "the first tab's hip on frame 0 is back: last write wins");
    assert!(
        file["samples"]["finger"].as_array().unwrap().iter().all(|r| r[0] != 0),
        "the first tab hid the finger on frame 0"
    );
    drop(studio);
}

/// Equal JSON, numbers compared as f64 (JavaScript writes 0.0 as 0).
fn same_numbers(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    use serde_json::Value as V;
    match (a, b) {
        (V::Number(x), V::Number(y)) => x.as_f64() == y.as_f64(),
        (V::Array(x), V::Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(x, y)| same_numbers(x, y)),
        (V::Object(x), V::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same_numbers(v, w)))
        }
        _ => a == b,
    }
}

/// Part 3's model choice and part 4's other calibrations, by the keys: M picks a TOML model in
/// the folder, whose chain the page then digitizes, keeping the samples of the markers it
/// shares with arm5 (undo brings the rest back); X and two clicks set +x; K, a click and the
/// typed x, y add a known point, and four make a homography. The project holds the clicks and
/// the typed numbers exactly, and kinanim's calibration of those fields puts the +x clicks on
/// the x axis and each known point's pixel on its position.
#[test]
fn a_toml_model_an_x_axis_and_four_known_points_from_the_keys() {
    let test = "a_toml_model_an_x_axis_and_four_known_points_from_the_keys";
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", test) else { return };
    let dir = scratch("studio", test);
    let clip = dir.join("clip.mp4");
    let _ = std::fs::remove_file(dir.join("clip.mp4.kinanim.json"));
    testsrc(&ffmpeg, &clip, "640x360", 6);
    // Winter's leg, as tests/cli.rs analyses it: it shares `hip` with arm5.
    std::fs::write(
        dir.join("leg.toml"),
        "name = \"winter_leg\"\nchain = [\"rib\", \"hip\", \"knee\", \"ankle\", \"toe\"]\nsegments = [\"trunk\", \"thigh\", \"leg\", \"foot\"]\n",
    )
    .unwrap();
    let studio = start(&clip);
    let q = serde_json::json!({
        "clicks": [[100.0, 300.0], [180.0, 200.0], [260.0, 150.0], [330.0, 120.0], [400.0, 100.0]],
        "model": "leg.toml",
        "stick": [[60.0, 320.0], [560.0, 300.0]],
        "length_m": 2.0,
        "origin": [80.0, 330.0],
        "axis": [[80.0, 330.0], [580.0, 310.0]],
        "points": [[100.0, 300.0, 0.0, 0.0], [500.0, 290.0, 2.0, 0.0], [480.0, 80.0, 2.0, 1.0], [120.0, 60.0, 0.0, 1.0]],
    });
    let query = dir.join("query.json");
    std::fs::write(&query, q.to_string()).unwrap();
    let url = format!("http://{}/", studio.addr);
    let Some(seen) = common::in_chromium("studio_model_calibrate.mjs", &[Path::new(&url), &dir, &query], test) else {
        return;
    };
    assert!(seen["errors"].as_array().unwrap().is_empty(), "{}", seen["errors"]);
    assert!(seen["foreign"].as_array().unwrap().is_empty(), "{}", seen["foreign"]);
    assert_eq!(seen["focused"], "model-select", "M goes to the model");
    assert_eq!(seen["model_markers"], serde_json::json!(["rib", "hip", "knee", "ankle", "toe"]));
    let kept: Vec<&String> = seen["model_samples"].as_object().unwrap().keys().collect();
    assert_eq!(kept, ["hip"], "only the shared marker keeps its samples: {}", seen["model_samples"]);
    assert!(seen["list_text"].as_str().unwrap().contains("knee"));
    assert_eq!(seen["undone_markers"], serde_json::json!(["hip", "shoulder", "elbow", "wrist", "finger"]));
    assert_eq!(seen["undone_samples"].as_object().unwrap().len(), 5, "undo brings arm5's samples back");
    assert_eq!(seen["redone_markers"], seen["model_markers"]);
    assert_eq!(seen["final_model"], "arm5");

    let px = |p: &serde_json::Value| [p["u"].as_f64().unwrap(), p["v"].as_f64().unwrap()];
    let c = &seen["scale_clicks"];
    let plane: kinanim_video::plane::PlaneFile = serde_json::from_value(seen["scale"]["plane"].clone()).unwrap();
    let stick = plane.stick.unwrap();
    assert_eq!((stick.a_px, stick.b_px, stick.length_m, plane.origin_px), (px(&c[0]), px(&c[1]), 2.0, Some(px(&c[2]))));
    let (xa, xb) = (px(&c[3]), px(&c[4]));
    assert_eq!(plane.x_axis_px, Some([xb[0] - xa[0], xb[1] - xa[1]]), "+x is the second click less the first");
    let (calibration, _) = plane.calibration().unwrap();
    // kinanim's calibration of those fields: the second +x click is ahead of the first along
    // lab x and level with it (the clicks aimed 500 px right and 20 px up of each other).
    let (la, lb) = (calibration.to_lab(xa[0], xa[1]), calibration.to_lab(xb[0], xb[1]));
    assert!((lb[1] - la[1]).abs() < 1e-9 && lb[0] - la[0] > 2.0, "{la:?} {lb:?}");
    // The saved file holds the same fields.
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("clip.mp4.kinanim.json")).unwrap()).unwrap();
    assert_eq!(file["model"], "arm5");

    let plane: kinanim_video::plane::PlaneFile = serde_json::from_value(seen["homography"]["plane"].clone()).unwrap();
    assert!(plane.stick.is_none(), "four known points are the calibration");
    assert_eq!(plane.points.len(), 4);
    let (calibration, report) = plane.calibration().unwrap();
    assert_eq!(report.kind, "homography");
    for ((p, click), want) in
        plane.points.iter().zip(seen["points_clicks"].as_array().unwrap()).zip(q["points"].as_array().unwrap())
    {
        assert_eq!([p.u_px, p.v_px], px(click));
        assert_eq!([p.x_m, p.y_m], [want[2].as_f64().unwrap(), want[3].as_f64().unwrap()], "typed");
        let lab = calibration.to_lab(p.u_px, p.v_px);
        // Four points fix a homography exactly: only rounding is left.
        assert!((lab[0] - p.x_m).abs() < 1e-9 && (lab[1] - p.y_m).abs() < 1e-9, "{lab:?} for {p:?}");
    }
    let label = seen["label"].as_str().unwrap();
    assert!(label.starts_with("homography of 4 points"), "{label}");
    assert_eq!(seen["reloaded"], seen["homography"], "a reload keeps the points");
    let saved: kinanim_video::plane::PlaneFile = serde_json::from_value(file["calibration"].clone()).unwrap();
    assert_eq!(saved, plane, "the file holds the page's points, to the bit");
    drop(studio);
}

/// Part 6: `--project DIR` keeps projects and exports in DIR (at the video's place in the
/// folder) and writes nothing beside the video; saves based on an older revision win with a
/// warning; many saves at once from many clients leave one whole project, each revision
/// given once; a file in the project's place that is not a project is never replaced.
#[test]
fn projects_go_to_the_project_folder_and_concurrent_saves_never_corrupt_one() {
    let test = "projects_go_to_the_project_folder_and_concurrent_saves_never_corrupt_one";
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", test) else { return };
    let dir = scratch("studio", test);
    let videos = dir.join("videos");
    let projects = dir.join("projects");
    let _ = std::fs::remove_dir_all(&projects);
    std::fs::create_dir_all(videos.join("day1")).unwrap();
    let clip = videos.join("day1/clip.mp4");
    testsrc(&ffmpeg, &clip, "320x240", 8);
    let listing = || {
        let mut names: Vec<String> = std::fs::read_dir(videos.join("day1"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    let before = listing();
    let studio = start_with(&videos, &["--project".as_ref(), projects.as_os_str()]);
    let put = |body: &str| {
        exchange(
            &studio.addr,
            format!(
                "PUT /api/project?path=day1/clip.mp4 HTTP/1.1\r\nHost: {}\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: {}\r\n\r\n{body}",
                studio.addr,
                body.len()
            )
            .as_bytes(),
        )
    };
    // An arm on three frames, the hip's first sample at u.
    let project = |revision: u64, u: f64| {
        let arm = |x: f64, y: f64| {
            (0..3).map(|f| serde_json::json!([f, x + 2.0 * f as f64, y, "manual"])).collect::<Vec<_>>()
        };
        let mut samples = serde_json::json!({
            "hip": arm(100.0, 200.0), "shoulder": arm(105.0, 150.0), "elbow": arm(125.0, 175.0),
            "wrist": arm(140.0, 195.0), "finger": arm(150.0, 205.0),
        });
        samples["hip"][0][1] = serde_json::json!(u);
        serde_json::json!({
            "kinanim_project": 1, "revision": revision, "video": "clip.mp4", "model": "arm5",
            "markers": ["hip", "shoulder", "elbow", "wrist", "finger"],
            "samples": samples,
            "calibration": { "kinanim_plane": 1, "px_per_m": 100.0, "origin_px": [0.0, 200.0] },
        })
        .to_string()
    };
    let (status, _, body) = put(&project(0, 10.0));
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    let reply: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!((reply["revision"].as_u64(), reply["warning"].is_null()), (Some(1), true), "{reply}");
    let saved = projects.join("day1/clip.mp4.kinanim.json");
    assert!(saved.is_file(), "the project under --project at the video's place");
    // A save from a page that last saw revision 0: it wins, and is told.
    let (_, _, body) = put(&project(0, 20.0));
    let reply: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(reply["revision"], 2);
    assert!(reply["warning"].as_str().unwrap().contains("another tab"), "{reply}");
    let file: serde_json::Value = serde_json::from_slice(&std::fs::read(&saved).unwrap()).unwrap();
    assert_eq!(file["samples"]["hip"][0][1], 20.0, "last write wins");

    // Eight clients saving at once, ten times each: every reply a distinct revision, the file
    // always one whole project.
    let revisions = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for t in 0..8 {
            let (put, project, revisions, saved) = (&put, &project, &revisions, &saved);
            s.spawn(move || {
                for k in 0..10 {
                    let (status, _, body) = put(&project(0, (100 * t + k) as f64));
                    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
                    let reply: serde_json::Value = serde_json::from_slice(&body).unwrap();
                    revisions.lock().unwrap().push(reply["revision"].as_u64().unwrap());
                    let whole: serde_json::Value = serde_json::from_slice(&std::fs::read(saved).unwrap()).unwrap();
                    assert_eq!(whole["kinanim_project"], 1);
                }
            });
        }
    });
    let mut revisions = revisions.into_inner().unwrap();
    revisions.sort();
    assert_eq!(revisions, (3..83).collect::<Vec<u64>>(), "each revision once");

    // Exports go to the project folder too; nothing was written beside the video.
    let (status, _, body) = exchange(
        &studio.addr,
        format!(
            "POST /api/export?path=day1/clip.mp4&format=csv HTTP/1.1\r\nHost: {}\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: 0\r\n\r\n",
            studio.addr
        )
        .as_bytes(),
    );
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    let csv = std::fs::read_to_string(projects.join("day1/clip.mp4.kinanim.csv")).unwrap();
    assert!(csv.contains("hip_x") && csv.lines().count() >= 9, "{csv}");
    assert_eq!(listing(), before, "nothing beside the video");

    // A file in the project's place that is not a project: refused, never replaced.
    std::fs::write(&saved, "my notes, not a project").unwrap();
    let (status, _, body) = put(&project(0, 30.0));
    assert_eq!(status, 409, "{}", String::from_utf8_lossy(&body));
    assert_eq!(std::fs::read_to_string(&saved).unwrap(), "my notes, not a project");
    drop(studio);
}
