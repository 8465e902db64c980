//! Writes a rendered throw video and, beside it, its truth, for benchmarks and for trying
//! `kinanim track`:
//! `cargo run --release -p kinanim-testkit --example throw_video -- OUT.mp4 [WIDTHxHEIGHT] [SEED]`.
//! The truth, `OUT.truth.csv`: `frame,name,u_px,v_px` for every marker sample wholly in view
//! (pixel centres at integers, v down).
//! The camera: the lab origin 200/720 of the height above the bottom, 200 px/m at 1280 × 720
//! (scaled with the width).

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(out) = args.first() else {
        eprintln!("usage: throw_video OUT.mp4 [WIDTHxHEIGHT] [SEED]");
        std::process::exit(2);
    };
    let (w, h) = args
        .get(1)
        .and_then(|s| s.split_once('x'))
        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
        .unwrap_or((1280, 720));
    let seed = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let Some(ffmpeg) = kinanim_testkit::tools::find("ffmpeg") else {
        eprintln!("needs ffmpeg on PATH");
        std::process::exit(2);
    };
    let k = w as f64 / 1280.0;
    let spec = kinanim_testkit::video::VideoSpec {
        width: w,
        height: h,
        px_per_m: 200.0 * k,
        origin_px: [200.0 * k, h as f64 - 80.0 * k],
        marker_radius_px: [7.0, 6.0, 5.0, 4.0, 3.0].map(|r| r * k),
        lamp_px: Some(([w as f64 - 130.0 * k, 110.0 * k], 5.0 * k)),
        seed,
        ..Default::default()
    };
    let session = kinanim_synth::SessionSpec { trials: 1, seed, noise_mm: 0.0, ..Default::default() };
    let (throws, _) = kinanim_synth::session(&session);
    let throw = &throws[0];
    let track = |name: &str| {
        throw.trial.markers.iter().find(|m| m.name == name).map(|m| m.positions_m.clone()).unwrap_or_default()
    };
    let motion = kinanim_testkit::video::ThrowMotion {
        rate_hz: throw.trial.sample_rate_hz,
        chain_m: ["hip", "shoulder", "elbow", "wrist", "finger"].map(track),
        ball_m: track("ball"),
        release_frame: (throw.truth.release_frame - 1) as usize,
        release_time_s: throw.truth.release_time_s,
    };
    match kinanim_testkit::video::write_throw_video(&motion, &spec, std::path::Path::new(out), &ffmpeg) {
        Ok(truth) => {
            let mut csv = String::from("frame,name,u_px,v_px\n");
            for (name, track) in truth.names.iter().zip(&truth.markers_px) {
                for (f, p) in track.iter().enumerate() {
                    if let Some([u, v]) = p {
                        csv.push_str(&format!("{f},{name},{u},{v}\n"));
                    }
                }
            }
            let truth_path = format!("{}.truth.csv", out.trim_end_matches(".mp4"));
            if let Err(e) = std::fs::write(&truth_path, csv) {
                eprintln!("{truth_path}: {e}");
                std::process::exit(1);
            }
            println!(
                "wrote {out} and {truth_path}: {w}×{h}, {:.1} px/m, origin ({:.0}, {:.0})",
                spec.px_per_m, spec.origin_px[0], spec.origin_px[1]
            )
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
