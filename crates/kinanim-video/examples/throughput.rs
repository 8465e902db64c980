//! Frames per second of decoding alone (the frames delivered to kinanim through the pipe into
//! one recycled buffer, no tracking) and of decoding with detection, on one video, after
//! detection alone on the frames held in memory:
//! `cargo run --release -p kinanim-video --example throughput -- VIDEO [--decode-only]`.

use std::io::Write;
use std::time::Instant;

use kinanim_video::detect::{DetectOptions, Detector, BALL_ORANGE};
use kinanim_video::source::VideoInfo;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: throughput VIDEO [--decode-only]");
        std::process::exit(2);
    };
    let decode_only = std::env::args().nth(2).as_deref() == Some("--decode-only");
    let info = match kinanim_video::source::probe(std::path::Path::new(&path), &Default::default()) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let white = DetectOptions::default();
    let ball = DetectOptions::ball(BALL_ORANGE);
    let both = [white, ball];
    if !decode_only {
        in_memory(&info, &both);
    }
    let passes: &[&str] = if decode_only { &["decode"] } else { &["decode", "decode + detect"] };
    for &pass in passes {
        let t0 = Instant::now();
        let mut n = 0usize;
        let mut found = 0usize;
        let Ok(mut frames) = kinanim_video::source::open(&info) else { std::process::exit(1) };
        let mut detector = Detector::new();
        // One buffer read into again and again, as `track` recycles its frames' buffers.
        let mut buffer = Vec::new();
        while let Some(f) = frames.next_into(buffer) {
            let Ok(f) = f else { std::process::exit(1) };
            if pass != "decode" {
                let (w, h) = (f.width as usize, f.height as usize);
                found += detector.detect_rgb(&f.rgb, w, h, &both).iter().map(Vec::len).sum::<usize>();
            }
            n += 1;
            buffer = f.rgb;
        }
        let s = t0.elapsed().as_secs_f64();
        let _ = writeln!(
            std::io::stdout(),
            "{pass:>16}: {n} frames in {s:.3} s, {:.1} frames/s ({found} detections)",
            n as f64 / s
        );
    }
}

/// Detection alone (every frame looked at whole), on the frames in memory; each figure the
/// best of three runs: this machine's neighbours make single runs vary by 30 %.
fn in_memory(info: &VideoInfo, both: &[DetectOptions; 2]) {
    let Ok(frames) = kinanim_video::source::open(info) else { std::process::exit(1) };
    let frames: Vec<_> = frames.filter_map(Result::ok).collect();
    for (name, looks) in [("white markers", &both[..1]), ("ball", &both[1..]), ("both in one pass", &both[..])] {
        let mut best = f64::INFINITY;
        let mut found = 0;
        for _ in 0..3 {
            let t0 = Instant::now();
            found = 0;
            let mut detector = Detector::new();
            for f in &frames {
                let (w, h) = (f.width as usize, f.height as usize);
                found += detector.detect_rgb(&f.rgb, w, h, looks).iter().map(Vec::len).sum::<usize>();
            }
            best = best.min(t0.elapsed().as_secs_f64());
        }
        let _ = writeln!(
            std::io::stdout(),
            "{name:>16}: {:.2} ms a frame ({found} detections)",
            1e3 * best / frames.len() as f64
        );
    }
}
