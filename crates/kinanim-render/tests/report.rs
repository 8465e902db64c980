//! The interactive HTML report: self-contained, its data complete, small enough, and working in
//! a real (headless) browser.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use kinanim_render::report::{report_html, ReportOptions};
use serde_json::Value;

/// The embedded JSON object.
fn data_of(html: &str) -> Value {
    let open = "<script type=\"application/json\" id=\"kinanim-data\">";
    let start = html.find(open).expect("the data script") + open.len();
    let end = start + html[start..].find("</script>").expect("the data script's end");
    serde_json::from_str(&html[start..end]).expect("the embedded JSON parses")
}

#[test]
fn report_references_nothing_outside_the_file() {
    let html = report_html(&common::session_view(4, 3.0), &ReportOptions::default());
    assert!(html.starts_with("<!DOCTYPE html>"));
    // The only URLs are the SVG namespace name, which is an identifier that no browser fetches.
    let mut rest = html.as_str();
    while let Some(k) = rest.find("http") {
        let tail = &rest[k..];
        if tail.starts_with("http://") || tail.starts_with("https://") {
            assert!(
                tail.starts_with("http://www.w3.org/2000/svg"),
                "a URL in the report: {}",
                &tail[..60.min(tail.len())]
            );
        }
        rest = &rest[k + 4..];
    }
    let lower = html.to_ascii_lowercase();
    for needle in ["src=", "href=", "<link", "@import", "url(", "//cdn", "fetch(", "xmlhttprequest", "<iframe", "<img"]
    {
        assert!(!lower.contains(needle), "the report has `{needle}`");
    }
    // Every script and style is inline; the script and style sheet cannot close their elements.
    assert_eq!(lower.matches("<script").count(), 2);
    assert_eq!(lower.matches("</script>").count(), 2);
    assert!(!include_str!("../src/report.js").to_ascii_lowercase().contains("</script"));
    assert!(!include_str!("../src/report.css").to_ascii_lowercase().contains("</style"));
    // The page's parts and the ids the script and the tests use.
    for id in [
        "viewer",
        "play",
        "frame",
        "speed",
        "frame-label",
        "picker",
        "angle-plots",
        "miss-plot",
        "release-table",
        "block-table",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "no element #{id}");
    }
    assert!(html.contains("data-trial=\"trial_001\""));
}

#[test]
fn embedded_json_has_every_trial_with_its_frames() {
    let s = common::session_view(6, 3.0);
    let html = report_html(&s, &ReportOptions::default());
    let d = data_of(&html);
    assert_eq!(d["format"], "kinanim-report/2");
    assert_eq!(d["target"]["x_m"].as_f64(), s.target.map(|t| t.x_m));
    assert_eq!(d["target"]["plane"], "vertical");
    let trials = d["trials"].as_array().unwrap();
    assert_eq!(trials.len(), s.trials.len());
    for (t, v) in s.trials.iter().zip(trials) {
        let n = t.n_frames();
        assert_eq!(v["name"], t.character.name.as_str());
        assert_eq!(v["block"].as_u64(), Some(t.block as u64));
        assert_eq!(v["n_frames"].as_u64(), Some(n as u64));
        assert_eq!(v["rate_hz"].as_f64(), Some(t.sample_rate_hz));
        let r = t.release.as_ref().unwrap();
        assert_eq!(v["release"]["index"].as_u64(), Some(r.index as u64));
        assert!((v["release"]["miss_m"].as_f64().unwrap() - r.miss_m).abs() <= 0.5e-4);
        assert!((v["release"]["angle_deg"].as_f64().unwrap() - r.angle_deg).abs() <= 0.5e-2);
        // Every marker present: the figure is the skeleton's pose, in 3-D, with its skin.
        let figure = v["figure_m"].as_array().unwrap();
        assert_eq!(figure.len(), n);
        let joints = v["joints"].as_array().unwrap().len();
        for (i, frame) in figure.iter().enumerate() {
            let frame = frame.as_array().unwrap();
            assert_eq!(frame.len(), 3 * joints);
            let want = t.character.skeleton.world_positions(&t.character.motion, i);
            for (j, p) in want.iter().enumerate() {
                for c in 0..3 {
                    // Rounded to 0.1 mm.
                    assert!((frame[3 * j + c].as_f64().unwrap() - p[c]).abs() <= 0.5e-4 + 1e-12);
                }
            }
            assert_eq!(v["skin_frames"][i], true);
        }
        assert_eq!(v["markers_m"].as_array().unwrap().len(), n);
        assert_eq!(v["ball_m"].as_array().unwrap().len(), n);
        assert_eq!(v["angles"].as_array().unwrap().len(), t.joint_names.len());
        for (k, series) in v["theta_deg"].as_array().unwrap().iter().enumerate() {
            let series = series.as_array().unwrap();
            assert_eq!(series.len(), n);
            for (i, x) in series.iter().enumerate() {
                let want = t.theta_deg[k][i];
                match x.as_f64() {
                    Some(x) => assert!((x - want).abs() <= 0.5e-2 + 1e-9),
                    None => assert!(want.is_nan()),
                }
            }
        }
        assert_eq!(v["segment_lengths_m"].as_array().unwrap().len(), t.segment_names.len());
    }
}

#[test]
fn missing_values_are_null_and_text_is_escaped() {
    let mut s = common::session_view(2, 3.0);
    s.trials[0].theta_deg[1][5] = f64::NAN;
    s.trials[0].character.markers_m[2].1[7] = [f64::NAN; 3];
    s.trials[1].release.as_mut().unwrap().miss_m = f64::NAN;
    s.trials[1].character.name = "a<b>\"c\"&</script>".into();
    let options = ReportOptions {
        title: "Session </script><b>1</b>".into(),
        extra_sections: vec![
            ("Coordination & timing".into(), "<p id=\"coord\">phase plots</p>".into()),
            ("Second".into(), "<p id=\"second\">more</p>".into()),
        ],
        ..ReportOptions::default()
    };
    let html = report_html(&s, &options);
    let d = data_of(&html);
    assert!(d["trials"][0]["theta_deg"][1][5].is_null());
    assert!(d["trials"][0]["theta_deg"][1][4].is_number());
    let elbow = &d["trials"][0]["markers_m"][7];
    assert!(elbow[6].is_null() && elbow[7].is_null() && elbow[8].is_null() && elbow[9].is_number());
    // A frame with a gap: the markers there are, none at the missing one, no skin.
    let figure = &d["trials"][0]["figure_m"][7];
    let marker = |j: usize, c: usize| s.trials[0].character.markers_m[j].1[7][c];
    assert!((figure[3].as_f64().unwrap() - marker(1, 0)).abs() <= 0.5e-4 + 1e-12);
    assert!(figure[6].is_null() && figure[7].is_null() && figure[8].is_null());
    assert_eq!(d["trials"][0]["skin_frames"][7], false);
    assert_eq!(d["trials"][0]["skin_frames"][6], true);
    assert!(d["trials"][1]["release"]["miss_m"].is_null());
    assert_eq!(d["trials"][1]["name"], "a<b>\"c\"&</script>");
    assert_eq!(d["title"], "Session </script><b>1</b>");
    assert_eq!(html.matches("</script>").count(), 2, "nothing closes a script early");
    assert!(html.contains("<title>Session &lt;/script&gt;&lt;b&gt;1&lt;/b&gt;</title>"));
    let json_start = html.find("id=\"kinanim-data\">").unwrap();
    let json = &html[json_start..json_start + html[json_start..].find("</script>").unwrap()];
    assert!(!json.contains("NaN") && !json.contains("inf"), "no NaN or inf in the JSON");
    assert!(!html[..json_start].contains("NaN"), "no NaN in the tables");
    // The extra sections come last, in order, their headings escaped and fragments as given.
    let coord = html.find("<h2>Coordination &amp; timing</h2>").expect("the first extra section");
    let second = html.find("<p id=\"second\">more</p>").expect("the second extra section");
    assert!(html.find("id=\"block-table\"").unwrap() < coord && coord < second);
    assert!(html.contains("<p id=\"coord\">phase plots</p>"));
}

#[test]
fn tables_give_release_variables_and_block_summaries() {
    let s = common::session_view(35, 3.0);
    let html = report_html(&s, &ReportOptions::default());
    let table = &html[html.find("id=\"release-table\"").unwrap()..html.find("id=\"block-table\"").unwrap()];
    assert_eq!(table.matches("<tr data-index=").count(), 35);
    let r = s.trials[0].release.as_ref().unwrap();
    assert!(table.contains(&format!("<td>{:.2}</td>", r.speed_m_per_s)));
    let blocks = &html[html.find("id=\"block-table\"").unwrap()..];
    assert_eq!(blocks.matches("<tr data-block=").count(), 2);
    // Block 2 has five throws: its mean ± SD of the miss.
    let m: Vec<f64> = s.trials[30..].iter().map(|t| t.release.as_ref().unwrap().miss_m).collect();
    let mean = m.iter().sum::<f64>() / 5.0;
    let sd = (m.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 4.0).sqrt();
    let want = format!("{}{:.3} \u{b1} {sd:.3}", if mean > 0.0 { "+" } else { "" }, mean).replace('-', "\u{2212}");
    assert!(blocks.contains(&want), "block 2's miss {want} in {blocks}");
}

/// The bound the report for a whole session (150 throws × 72 frames) stays under.
const SIZE_BOUND_BYTES: usize = 4 * 1024 * 1024;

#[test]
fn report_of_a_whole_session_stays_small() {
    let s = common::session_view(150, 3.0);
    let html = report_html(&s, &ReportOptions::default());
    eprintln!("report of 150 trials × {} frames: {} bytes", s.trials[0].n_frames(), html.len());
    assert!(html.len() < SIZE_BOUND_BYTES, "{} bytes", html.len());
    assert_eq!(data_of(&html)["trials"].as_array().unwrap().len(), 150);
}

fn js_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/js")
}

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("kinanim-render-report").join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Opens the report in headless Chromium (tests/js/report_test.mjs): playing advances the
/// frame, the canvas and the plot cursors; the picker changes what is drawn; no errors, no
/// network. Leaves a screenshot beside the report.
#[test]
fn report_plays_in_headless_chromium() {
    let test = "report_plays_in_headless_chromium";
    let Some(node) = kinanim_testkit::tools::find_or_skip("node", test) else { return };
    let chromium =
        kinanim_testkit::tools::find("chromium").or_else(|| kinanim_testkit::tools::find("chromium-browser"));
    let Some(chromium) = chromium.or_else(|| kinanim_testkit::tools::find_or_skip("chromium", test)) else { return };
    let js = js_dir();
    if !js.join("node_modules/playwright-core").is_dir() {
        kinanim_testkit::testdata::skip_or_fail(
            test,
            "tests/js/node_modules/playwright-core is missing (npm ci in tests/js)",
        );
        return;
    }
    let dir = out_dir("chromium");
    let page = dir.join("report.html");
    let shot = dir.join("report.png");
    let _ = std::fs::remove_file(&shot);
    let options = ReportOptions { title: "kinanim report: 30 synthetic throws".into(), ..Default::default() };
    std::fs::write(&page, report_html(&common::session_view(30, 3.0), &options)).unwrap();
    // The program's projections for the page to match: points of the scene from several views.
    let mut cases = Vec::new();
    for (yaw_deg, pitch_deg) in [(0.0, 0.0), (35.0, 20.0), (90.0, 0.0), (-120.0, -45.0), (0.0, 90.0)] {
        let view = kinanim_render::scene::ViewAngle::new(f64::to_radians(yaw_deg), f64::to_radians(pitch_deg)).unwrap();
        for p in [[5.0, 1.0, 0.0], [-0.31, 1.42, 0.27], [2.5, 0.0, -1.0]] {
            cases.push(
                serde_json::json!({ "yaw_deg": yaw_deg, "pitch_deg": pitch_deg, "p": p, "want": view.project(p) }),
            );
        }
    }
    let projections = dir.join("projections.json");
    std::fs::write(&projections, serde_json::to_string(&cases).unwrap()).unwrap();
    let out = Command::new(node)
        .arg(js.join("report_test.mjs"))
        .arg(&page)
        .arg(&shot)
        .arg(&projections)
        .env("CHROMIUM", &chromium)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{stdout}{stderr}");
    assert!(out.status.success(), "report_test.mjs failed ({:?}):\n{stdout}{stderr}", out.status);
    assert!(std::fs::metadata(&shot).map(|m| m.len() > 10_000).unwrap_or(false), "no screenshot at {}", shot.display());
}

/// Regression: a trial had one colour in the GIF and another in the report. Under the same rule
/// (by trial, by block) the report's data give each trial the colour the renderer paints it:
/// on a still of the overlay at release (the GIF's frames before quantization; its fixed
/// palette keeps every trial colour exactly), each trial's stick figure shows as its report
/// colour blended at the sticks' 0.8 over the sky.
#[test]
fn the_gif_and_the_report_give_a_trial_the_same_colour() {
    use kinanim_render::anim::render_still;
    use kinanim_render::raster::{output_frame, RenderOptions, SKY_COLOR};
    use kinanim_render::ColorBy;
    // Two blocks of three throws.
    let mut s = common::session_view(6, 0.0);
    for (k, t) in s.trials.iter_mut().enumerate() {
        t.block = k / 3 + 1;
    }
    let release = s.trials[0].release.as_ref().unwrap().index;
    for by in [ColorBy::Trial, ColorBy::Block] {
        // 720 px high: sticks 2.6 px wide, so their middle pixels are fully covered.
        let opts = RenderOptions {
            width_px: 1280,
            height_px: 720,
            color_by: by,
            show_skin: false,
            ..RenderOptions::default()
        };
        let png = render_still(&s, &opts, output_frame(&s, 0, release)).unwrap();
        let pm = tiny_skia::Pixmap::decode_png(&png).unwrap();
        let painted: std::collections::HashSet<[u8; 3]> = pm.data().chunks(4).map(|p| [p[0], p[1], p[2]]).collect();
        let html = report_html(&s, &ReportOptions { color_by: by, ..ReportOptions::default() });
        for (i, t) in s.trials.iter().enumerate() {
            let c = kinanim_render::trial_colour(&s, by, i);
            let hex = format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
            let needle = format!("\"name\":\"{}\",\"block\":{},\"colour\":\"{hex}\"", t.character.name, t.block);
            assert!(html.contains(&needle), "{by:?} trial {i}: {needle} not in the report");
            let blended: [i32; 3] =
                std::array::from_fn(|k| (0.8 * c[k] as f64 + 0.2 * SKY_COLOR[k] as f64).round() as i32);
            // tiny-skia blends premultiplied 8-bit values: ±2 per channel.
            let seen = painted.iter().any(|p| (0..3).all(|k| (p[k] as i32 - blended[k]).abs() <= 2));
            assert!(seen, "{by:?} trial {i}: {hex} (blended {blended:?}) not painted");
        }
        if by == ColorBy::Block {
            // By block, trials 1 and 4 differ in colour, trials 1 and 2 do not.
            assert_eq!(kinanim_render::trial_colour(&s, by, 0), kinanim_render::trial_colour(&s, by, 1));
            assert_ne!(kinanim_render::trial_colour(&s, by, 0), kinanim_render::trial_colour(&s, by, 3));
        }
    }
}
