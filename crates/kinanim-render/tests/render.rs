//! The rendered animation: the pictures' pixels, the GIF's frames and delays, the MP4's stream.

mod common;

use std::path::PathBuf;

use kinanim_render::anim::{encode_gif, encode_mp4, gif_delays_cs, write_png_frames, GifQuantizer};
use kinanim_render::raster::{
    self, frame_count, render_frame, trial_frame, Camera, ColorBy, Layout, RenderOptions, Renderer, BALL_COLOR,
    FLOOR_COLOR,
};
use tiny_skia::Pixmap;

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("render");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn rgb_at(pm: &Pixmap, x: f32, y: f32) -> [u8; 3] {
    let p = pm.pixel(x.floor() as u32, y.floor() as u32).unwrap();
    assert_eq!(p.alpha(), 255, "frames are opaque");
    [p.red(), p.green(), p.blue()]
}

fn close(a: [u8; 3], b: [u8; 3], tol: i32) -> bool {
    a.iter().zip(&b).all(|(x, y)| (*x as i32 - *y as i32).abs() <= tol)
}

/// The output frame just after the first trial's release.
fn frame_after_release(s: &kinanim_render::SessionView) -> usize {
    let r = s.trials[0].release.as_ref().unwrap().index;
    (0..frame_count(s, &RenderOptions::default())).find(|&k| trial_frame(s, 0, k) == r + 1).unwrap()
}

fn check_ball_and_floor(width: u32, height: u32) {
    let s = common::session_view(1, 0.0);
    let opts = RenderOptions { width_px: width, height_px: height, ..Default::default() };
    let k = frame_after_release(&s);
    let pm = render_frame(&s, k, &opts).unwrap();
    assert_eq!((pm.width(), pm.height()), (width, height));
    pm.save_png(out_dir().join(format!("frame_after_release_{width}x{height}.png"))).unwrap();
    let cam = Camera::new(&s, &opts);
    let f = trial_frame(&s, 0, k);
    let b = s.trials[0].character.ball_m.as_ref().unwrap()[f];
    let (x, y) = cam.project([b[0], b[1]]);
    assert!(x > 0.0 && y > 0.0 && x < width as f32 && y < height as f32, "ball in view: {x} {y}");
    let got = rgb_at(&pm, x, y);
    assert!(close(got, BALL_COLOR, 6), "ball pixel {got:?} at ({x}, {y})");
    // The floor line between the thrower and the wall.
    let (fx, fy) = cam.project([0.55 * s.target.expect("the test session has a target").x_m, 0.0]);
    let got = rgb_at(&pm, fx, fy.round());
    assert!(close(got, FLOOR_COLOR, 6), "floor pixel {got:?} at ({fx}, {fy})");
    // Well above the floor is sky, not floor.
    let got = rgb_at(&pm, fx, fy - 0.05 * height as f32);
    assert!(close(got, raster::SKY_COLOR, 6) || close(got, BALL_COLOR, 60), "sky pixel {got:?}");
}

#[test]
fn ball_and_floor_pixels_at_640x360() {
    check_ball_and_floor(640, 360);
}

#[test]
fn ball_and_floor_pixels_at_1920x1080() {
    check_ball_and_floor(1920, 1080);
}

#[test]
fn frames_differ_and_the_ball_moves() {
    let s = common::session_view(1, 0.0);
    let opts = RenderOptions::default();
    let k = frame_after_release(&s);
    let a = render_frame(&s, k, &opts).unwrap();
    let b = render_frame(&s, k + 5, &opts).unwrap();
    let c = render_frame(&s, k.saturating_sub(20), &opts).unwrap();
    let differing = a.data().chunks(4).zip(b.data().chunks(4)).filter(|(p, q)| p != q).count();
    assert!(differing > 200, "{differing} pixels differ");
    assert_ne!(a.data(), c.data());
    c.save_png(out_dir().join("frame_before_release.png")).unwrap();
    // The renderer reusing one pixmap draws the same as a fresh render.
    let r = Renderer::new(&s, &opts).unwrap();
    let mut pm = r.render(0).unwrap();
    r.render_into(k, &mut pm);
    assert_eq!(pm.data(), a.data());
}

#[test]
fn overlay_aligns_trials_at_release() {
    let s = common::session_view(4, 0.0);
    let opts = RenderOptions::default();
    let n = frame_count(&s, &opts);
    let k0 = s.trials.iter().map(|t| t.release.as_ref().unwrap().index).max().unwrap();
    for (i, t) in s.trials.iter().enumerate() {
        assert_eq!(trial_frame(&s, i, k0), t.release.as_ref().unwrap().index);
    }
    assert!(n >= s.trials[0].n_frames());
    assert_eq!(trial_frame(&s, 0, n + 10), s.trials[0].n_frames() - 1);
}

#[test]
fn overlay_of_30_trials_has_a_colour_per_block() {
    // Six trials from each of the five blocks.
    let mut s = common::session_view(150, 0.0);
    s.trials = s.trials.into_iter().enumerate().filter(|(i, _)| i % 30 < 6).map(|(_, t)| t).collect();
    assert_eq!(s.trials.len(), 30);
    let opts = RenderOptions { color_by: ColorBy::Block, ..Default::default() };
    let k = frame_count(&s, &opts) / 2;
    let pm = render_frame(&s, k, &opts).unwrap();
    pm.save_png(out_dir().join("overlay_30_by_block.png")).unwrap();
    let pixels: Vec<[u8; 3]> = pm.pixels().iter().map(|p| [p.red(), p.green(), p.blue()]).collect();
    for b in 1..=5 {
        let c = raster::block_color(b);
        assert_eq!(raster::trial_color(&s, &opts, 6 * (b - 1)), c);
        assert!(pixels.iter().any(|p| close(*p, c, 4)), "block {b}'s colour {c:?} is in the picture");
    }
    let distinct: std::collections::HashSet<_> = (1..=5).map(raster::block_color).collect();
    assert_eq!(distinct.len(), 5);
    // Coloured by trial it is a different picture.
    let by_trial = render_frame(&s, k, &RenderOptions { color_by: ColorBy::Trial, ..Default::default() }).unwrap();
    assert_ne!(by_trial.data(), pm.data());
    by_trial.save_png(out_dir().join("overlay_30_by_trial.png")).unwrap();
}

#[test]
fn side_by_side_panels() {
    let s = common::session_view(4, 0.0);
    let opts = RenderOptions { layout: Layout::SideBySide, ..Default::default() };
    let cams = Camera::panels(&s, &opts);
    assert_eq!(cams.len(), 4);
    let k = frame_after_release(&s);
    let pm = render_frame(&s, k, &opts).unwrap();
    pm.save_png(out_dir().join("side_by_side_4.png")).unwrap();
    for (i, cam) in cams.iter().enumerate() {
        let f = trial_frame(&s, i, k);
        let b = s.trials[i].character.ball_m.as_ref().unwrap()[f];
        let (x, y) = cam.project([b[0], b[1]]);
        let p = cam.panel;
        assert!(x >= p.x && x < p.x + p.width && y >= p.y && y < p.y + p.height, "ball in its panel");
        assert!(close(rgb_at(&pm, x, y), BALL_COLOR, 6));
    }
}

#[test]
fn png_frames_are_written() {
    let s = common::session_view(1, 0.0);
    let opts = RenderOptions { width_px: 320, height_px: 180, ..Default::default() };
    let dir = out_dir().join("png_frames");
    let _ = std::fs::remove_dir_all(&dir);
    let mut calls = 0;
    let paths = write_png_frames(&s, &opts, &dir, |i, n| {
        calls += 1;
        assert!(i <= n);
    })
    .unwrap();
    assert_eq!(paths.len(), frame_count(&s, &opts));
    assert_eq!(calls, paths.len());
    assert!(paths[0].ends_with("frame_0001.png"));
    let pm = Pixmap::load_png(&paths[paths.len() / 2]).unwrap();
    assert_eq!((pm.width(), pm.height()), (320, 180));
}

fn decode_gif(bytes: &[u8]) -> (u16, u16, Vec<u16>, Vec<Vec<u8>>) {
    let mut o = gif::DecodeOptions::new();
    o.set_color_output(gif::ColorOutput::RGBA);
    let mut d = o.read_info(bytes).unwrap();
    let (w, h) = (d.width(), d.height());
    let mut delays = Vec::new();
    let mut frames = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height), (w, h));
        delays.push(f.delay);
        frames.push(f.buffer.to_vec());
    }
    (w, h, delays, frames)
}

/// Regression: GIFs of data faster than 50 frames/s played 10× slow in browsers (100 Hz data got
/// 1 cs delays, which browsers play as 10 cs).
#[test]
fn gifs_of_fast_data_keep_every_nth_frame_and_real_time() {
    for (rate, step) in [(100.0, 2usize), (120.0, 3), (250.0, 5), (50.0, 1)] {
        let mut s = common::session_view(1, 0.0);
        for t in &mut s.trials {
            t.sample_rate_hz = rate;
        }
        let opts = RenderOptions { width_px: 160, height_px: 90, ..RenderOptions::default() };
        let n = frame_count(&s, &opts);
        let (_, _, delays, _) = decode_gif(&encode_gif(&s, &opts, |_, _| {}).unwrap());
        assert_eq!(delays.len(), n.div_ceil(step), "{rate} Hz");
        assert!(delays.iter().all(|&d| d >= 2), "{rate} Hz: {:?}", &delays[..5]);
        // The GIF lasts as long as the data (within the 1 cs GIF delays round down to).
        let total_cs: u32 = delays.iter().map(|&d| u32::from(d)).sum();
        let want_cs = 100.0 * (delays.len() * step) as f64 / rate;
        assert!((f64::from(total_cs) - want_cs).abs() <= 1.0, "{rate} Hz: {total_cs} cs vs {want_cs}");
    }
}

#[test]
fn gif_frames_size_and_delays() {
    let s = common::session_view(1, 0.0);
    let opts = RenderOptions::default();
    let bytes = encode_gif(&s, &opts, |_, _| {}).unwrap();
    std::fs::write(out_dir().join("one_trial.gif"), &bytes).unwrap();
    let (w, h, delays, frames) = decode_gif(&bytes);
    let n = frame_count(&s, &opts);
    assert_eq!((w, h), (640, 360));
    assert_eq!(delays.len(), n);
    assert_eq!(delays, gif_delays_cs(n, 30.0));
    assert_eq!(&delays[..6], &[3, 3, 4, 3, 3, 4]);
    let first30: u32 = delays[..30].iter().map(|&d| d as u32).sum();
    assert_eq!(first30, 100, "30 frames at 30 frames/s last 1.00 s");
    let total: u32 = delays.iter().map(|&d| d as u32).sum();
    assert_eq!(total as f64, (n as f64 * 100.0 / 30.0).round());
    // The ball keeps its colour through the fixed palette.
    let k = frame_after_release(&s);
    let cam = Camera::new(&s, &opts);
    let b = s.trials[0].character.ball_m.as_ref().unwrap()[trial_frame(&s, 0, k)];
    let (x, y) = cam.project([b[0], b[1]]);
    let i = 4 * (y.floor() as usize * 640 + x.floor() as usize);
    let got = [frames[k][i], frames[k][i + 1], frames[k][i + 2]];
    assert!(close(got, BALL_COLOR, 6), "GIF ball pixel {got:?}");
}

#[test]
fn gif_with_neuquant_decodes() {
    let s = common::session_view(1, 0.0);
    let opts = RenderOptions {
        width_px: 320,
        height_px: 180,
        gif_quantizer: GifQuantizer::NeuQuant { speed: 20 },
        ..Default::default()
    };
    let bytes = encode_gif(&s, &opts, |_, _| {}).unwrap();
    let (w, h, delays, _) = decode_gif(&bytes);
    assert_eq!((w, h), (320, 180));
    assert_eq!(delays.len(), frame_count(&s, &opts));
}

#[test]
fn bad_sizes_are_errors() {
    let s = common::session_view(1, 0.0);
    let zero = RenderOptions { width_px: 0, ..Default::default() };
    assert!(render_frame(&s, 0, &zero).is_err());
    let huge = RenderOptions { width_px: 70_000, height_px: 2, ..Default::default() };
    assert!(encode_gif(&s, &huge, |_, _| {}).is_err());
    let odd = RenderOptions { width_px: 641, ..Default::default() };
    let e = encode_mp4(&s, &odd, &out_dir().join("odd.mp4"), std::path::Path::new("ffmpeg"), |_, _| {});
    assert!(e.unwrap_err().to_string().contains("even"));
}

#[test]
fn ffmpeg_failure_is_reported() {
    let s = common::session_view(1, 0.0);
    let opts = RenderOptions { width_px: 64, height_px: 36, ..Default::default() };
    let missing =
        encode_mp4(&s, &opts, &out_dir().join("x.mp4"), std::path::Path::new("/nonexistent/ffmpeg"), |_, _| {});
    assert!(missing.unwrap_err().to_string().contains("cannot run ffmpeg"));
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", "ffmpeg_failure_is_reported") else { return };
    // A directory that does not exist: ffmpeg cannot open the output.
    let e = encode_mp4(&s, &opts, &out_dir().join("no/such/dir/x.mp4"), &ffmpeg, |_, _| {}).unwrap_err();
    assert!(e.to_string().contains("ffmpeg failed"), "{e}");
}

#[test]
fn mp4_frames_size_and_rate() {
    let Some(ffmpeg) = kinanim_testkit::tools::find_or_skip("ffmpeg", "mp4_frames_size_and_rate") else { return };
    let Some(ffprobe) = kinanim_testkit::tools::find_or_skip("ffprobe", "mp4_frames_size_and_rate") else { return };
    let s = common::session_view(2, 0.0);
    let opts = RenderOptions::default();
    let path = out_dir().join("two_trials.mp4");
    let mut last = (0, 0);
    encode_mp4(&s, &opts, &path, &ffmpeg, |i, n| last = (i, n)).unwrap();
    let n = frame_count(&s, &opts);
    assert_eq!(last, (n, n));
    let out = std::process::Command::new(ffprobe)
        .args(["-v", "error", "-select_streams", "v:0", "-count_frames", "-show_entries"])
        .args(["stream=nb_read_frames,width,height,r_frame_rate", "-of", "json"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let st = &v["streams"][0];
    assert_eq!(st["width"], 640);
    assert_eq!(st["height"], 360);
    assert_eq!(st["r_frame_rate"], "30/1");
    assert_eq!(st["nb_read_frames"].as_str().unwrap().parse::<usize>().unwrap(), n);
}

#[test]
fn target_is_drawn_on_the_wall_and_on_the_floor() {
    let mut s = common::session_view(1, 0.0);
    let opts = RenderOptions::default();
    let cam = Camera::new(&s, &opts);
    let pm = render_frame(&s, 0, &opts).unwrap();
    let t = s.target.expect("the test session has a target");
    let (x, y) = cam.project([t.x_m, t.y_m]);
    // The target's bar on the wall's face, above its (white) centre dot.
    let got = rgb_at(&pm, x, y - 6.0);
    assert!(close(got, raster::TARGET_COLOR, 6), "wall target pixel {got:?}");
    s.target = Some(kinanim_ball::Target { x_m: 4.0, y_m: 0.0, plane: kinanim_ball::TargetPlane::Horizontal });
    let cam = Camera::new(&s, &opts);
    let pm = render_frame(&s, 0, &opts).unwrap();
    pm.save_png(out_dir().join("floor_target.png")).unwrap();
    let (x, y) = cam.project([4.0, 0.0]);
    let got = rgb_at(&pm, x + 5.0, y.round() - 2.0);
    assert!(close(got, raster::TARGET_COLOR, 6), "floor target pixel {got:?}");
}

#[test]
fn empty_sessions_are_errors_not_panics() {
    let mut s = common::session_view(1, 0.0);
    s.trials.clear();
    let opts = RenderOptions::default();
    assert_eq!(frame_count(&s, &opts), 0);
    assert!(render_frame(&s, 0, &opts).is_ok(), "the empty scene");
    assert!(encode_gif(&s, &opts, |_, _| {}).is_err());
}

#[test]
fn side_by_side_grid_at_1080p() {
    let s = common::session_view(12, 0.0);
    let opts = RenderOptions { width_px: 1920, height_px: 1080, layout: Layout::SideBySide, ..Default::default() };
    let cams = Camera::panels(&s, &opts);
    assert_eq!(cams.len(), 12);
    // One common scale; panels tile the picture without overlapping.
    assert!(cams.iter().all(|c| (c.scale_px_per_m - cams[0].scale_px_per_m).abs() < 1e-9));
    for (i, a) in cams.iter().enumerate() {
        for b in &cams[i + 1..] {
            let (a, b) = (a.panel, b.panel);
            let apart = a.x + a.width <= b.x + 0.01 || b.x + b.width <= a.x + 0.01;
            let apart = apart || a.y + a.height <= b.y + 0.01 || b.y + b.height <= a.y + 0.01;
            assert!(apart);
        }
    }
    let pm = render_frame(&s, frame_after_release(&s) + 6, &opts).unwrap();
    pm.save_png(out_dir().join("side_by_side_12_1920x1080.png")).unwrap();
}

/// Regression: a gap was drawn as a frozen pose (the motion holds the last sample) while the
/// live markers walked away. Now the joints without a sample, and their segments, are not drawn.
#[test]
fn a_gap_is_drawn_as_a_gap() {
    let mut s = common::session_view(1, 0.0);
    let opts = RenderOptions { show_flight_path: false, show_labels: false, ..RenderOptions::default() };
    let k = frame_count(&s, &opts) / 3;
    let f = trial_frame(&s, 0, k);
    let cam = Camera::new(&s, &opts);
    let joints = s.trials[0].joints_at(f);
    let before = render_frame(&s, k, &opts).unwrap();
    // Every chain marker missing at this frame (the motion still holds a pose there).
    for (_, m) in &mut s.trials[0].character.markers_m {
        m[f] = [f64::NAN; 3];
    }
    let after = render_frame(&s, k, &opts).unwrap();
    after.save_png(out_dir().join("gap.png")).unwrap();
    let background = |c: [u8; 3]| close(c, raster::SKY_COLOR, 2) || close(c, raster::GROUND_COLOR, 2);
    let mut drawn_before = 0;
    for p in &joints {
        let (x, y) = cam.project([p[0], p[1]]);
        if !background(rgb_at(&before, x, y)) {
            drawn_before += 1;
        }
        // The ball may sit at the finger before release: it is drawn from its own track.
        let ball = s.trials[0].character.ball_m.as_ref().unwrap()[f];
        let (bx, by) = cam.project([ball[0], ball[1]]);
        if (bx - x).hypot(by - y) > 12.0 {
            assert!(background(rgb_at(&after, x, y)), "a figure is drawn at ({x}, {y}) over the gap");
        }
    }
    assert!(drawn_before >= 4, "the figure should be there with its markers ({drawn_before})");
}

/// Regression: with `--color-by block` the balls kept the ball's orange.
#[test]
fn coloured_by_block_the_balls_take_the_block_colour() {
    let s = common::session_view(1, 0.0);
    let opts = RenderOptions { color_by: ColorBy::Block, ..RenderOptions::default() };
    let k = frame_after_release(&s);
    let pm = render_frame(&s, k, &opts).unwrap();
    let cam = Camera::new(&s, &opts);
    let b = s.trials[0].character.ball_m.as_ref().unwrap()[trial_frame(&s, 0, k)];
    let (x, y) = cam.project([b[0], b[1]]);
    let got = rgb_at(&pm, x, y);
    // The fixed GIF palette is not involved here: the pixmap's own colour, anti-aliasing aside.
    assert!(close(got, raster::block_color(s.trials[0].block), 6), "ball pixel {got:?}");
    assert!(!close(got, BALL_COLOR, 30));
}
