//! The tracker on rendered throw videos with known truth (kinanim_testkit::video: markers of
//! 3–8 px radius over a body, a lamp on the wall, the ball in and out of the hand, the finger
//! hidden, blur, noise, H.264).

use std::path::{Path, PathBuf};

use kinanim_testkit::video::{write_throw_video, VideoSpec, VideoTruth};
use kinanim_video::detect::{DetectOptions, MarkerColour, Refinement};
use kinanim_video::track::Start;
use kinanim_video::{track_video, Tracked, VideoOptions};

/// A synthetic throw's motion for the test videos.
fn motion(throw: &kinanim_synth::Throw) -> kinanim_testkit::video::ThrowMotion {
    let track =
        |name: &str| throw.trial.markers.iter().find(|m| m.name == name).map(|m| m.positions_m.clone()).unwrap();
    kinanim_testkit::video::ThrowMotion {
        rate_hz: throw.trial.sample_rate_hz,
        chain_m: ["hip", "shoulder", "elbow", "wrist", "finger"].map(track),
        ball_m: track("ball"),
        release_frame: (throw.truth.release_frame - 1) as usize,
        release_time_s: throw.truth.release_time_s,
    }
}

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("kinanim-video").join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// arm5's segment proportions (trunk, upper arm, forearm, hand: Drillis & Contini).
const ARM5: [f64; 4] = [0.288, 0.186, 0.146, 0.108];

fn options() -> VideoOptions {
    VideoOptions {
        source: Default::default(),
        markers: DetectOptions::default(),
        ball: Some(DetectOptions {
            colour: MarkerColour::Rgb([255, 127, 14]),
            min_radius_px: 2.0,
            max_radius_px: 40.0,
            min_contrast: 40.0,
            min_roundness: 0.5,
            ..Default::default()
        }),
        names: ["hip", "shoulder", "elbow", "wrist", "finger"].map(String::from).to_vec(),
        start: Start::Geometry(ARM5.to_vec()),
        max_speed_px_per_s: Some(15.0 * 200.0),
        allow_vfr: false,
        look_everywhere: false,
    }
}

/// A throw of the built-in session (noiseless: its samples are the truth), rendered.
fn video(seed: u64, spec: &VideoSpec, test: &str) -> Option<(PathBuf, VideoTruth, kinanim_synth::Throw)> {
    let ffmpeg = kinanim_testkit::tools::find_or_skip("ffmpeg", test)?;
    let spec_s = kinanim_synth::SessionSpec { trials: 1, seed, noise_mm: 0.0, ..Default::default() };
    let (mut throws, _) = kinanim_synth::session(&spec_s);
    let throw = throws.remove(0);
    let path = out_dir(test).join(format!("throw_{seed}.mp4"));
    let truth = write_throw_video(&motion(&throw), spec, &path, &ffmpeg).unwrap();
    Some((path, truth, throw))
}

struct Errors {
    rms: f64,
    worst: f64,
    n: usize,
    swaps: usize,
    filled_hidden: usize,
    partly: usize,
}

fn compare(t: &Tracked, truth: &VideoTruth) -> Errors {
    let (mut s2, mut worst, mut n, mut swaps, mut filled_hidden, mut partly) = (0.0, 0.0f64, 0, 0, 0, 0);
    for (k, track) in t.markers.iter().enumerate() {
        assert_eq!(track.name, truth.names[k]);
        let errs: Vec<f64> = track
            .samples
            .iter()
            .zip(&truth.markers_px[k])
            .filter_map(|(s, p)| Some((s.as_ref()?.u - p.as_ref()?[0]).hypot(s.as_ref()?.v - p.as_ref()?[1])))
            .filter(|e| *e < 3.0)
            .collect();
        let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len().max(1) as f64).sqrt();
        eprintln!(
            "  {}: {} samples, RMS {rms:.4} px, worst {:.4} px",
            track.name,
            errs.len(),
            errs.iter().copied().fold(0.0, f64::max)
        );
        for (f, (s, p)) in track.samples.iter().zip(&truth.markers_px[k]).enumerate() {
            if let (Some(s), Some(p)) = (s, p) {
                let e = (s.u - p[0]).hypot(s.v - p[1]);
                if e > 0.25 && e < 3.0 {
                    eprintln!(
                        "    frame {f}: error {e:.3} px ({:+.3}, {:+.3}) at ({:.1}, {:.1})",
                        s.u - p[0],
                        s.v - p[1],
                        p[0],
                        p[1]
                    );
                }
            }
        }
        for (f, s) in track.samples.iter().enumerate() {
            match (s, truth.markers_px[k][f]) {
                (Some(s), Some(p)) => {
                    let e = (s.u - p[0]).hypot(s.v - p[1]);
                    // A sample nearer another marker's truth than its own is a swap.
                    let other = (0..truth.names.len())
                        .filter(|&j| j != k)
                        .filter_map(|j| truth.markers_px[j][f])
                        .any(|q| (s.u - q[0]).hypot(s.v - q[1]) < e);
                    if other || e > 3.0 {
                        if swaps < 12 {
                            eprintln!(
                                "  {} frame {f}: tracked ({:.1}, {:.1}), truth ({:.1}, {:.1})",
                                track.name, s.u, s.v, p[0], p[1]
                            );
                        }
                        swaps += 1;
                    } else {
                        s2 += e * e;
                        worst = worst.max(e);
                        n += 1;
                    }
                }
                // Mostly hidden: it must be missing. Partly hidden (half or more in view): its
                // centre is off, the tracker may drop or report it; not counted either way.
                (Some(s), None) if truth.visible[k][f] < 0.5 => {
                    eprintln!("  {} frame {f}: tracked ({:.1}, {:.1}) where it is hidden", track.name, s.u, s.v);
                    filled_hidden += 1
                }
                (Some(_), None) => partly += 1,
                _ => {}
            }
        }
    }
    Errors { rms: (s2 / n.max(1) as f64).sqrt(), worst, n, swaps, filled_hidden, partly }
}

/// The must-show: on 1280 × 720 H.264 throws, marker error ≤ 0.1 px RMS and ≤ 0.5 px worst
/// against the truth, no identity swap, every hidden sample missing, the lamp never reported.
#[test]
fn tracked_markers_match_the_truth() {
    let test = "tracked_markers_match_the_truth";
    for seed in [1, 7] {
        let Some((path, truth, _)) = video(seed, &VideoSpec { seed, ..VideoSpec::default() }, test) else { return };
        let t = track_video(&path, &options(), &|_, _| {}).unwrap();
        assert_eq!((t.width, t.height), (1280, 720));
        // Looking only near the latest sightings between whole looks finds exactly what
        // looking at every frame whole finds.
        let everywhere = track_video(&path, &VideoOptions { look_everywhere: true, ..options() }, &|_, _| {}).unwrap();
        assert!(t == everywhere, "seed {seed}: looking near the sightings differs from looking everywhere");
        let e = compare(&t, &truth);
        eprintln!(
            "seed {seed}: {} samples, RMS {:.4} px, worst {:.4} px, swaps {}, hidden filled {}, partly hidden reported {}",
            e.n, e.rms, e.worst, e.swaps, e.filled_hidden, e.partly
        );
        // The ball: tracked where it is in view, to 0.3 px RMS (a 7 px disk; its chroma
        // comes at half resolution in 4:2:0 video).
        let ball = t.ball.as_ref().unwrap();
        let errs: Vec<f64> = ball
            .samples
            .iter()
            .zip(&truth.ball_px)
            .filter_map(|(s, p)| Some((s.as_ref()?.u - p.as_ref()?[0]).hypot(s.as_ref()?.v - p.as_ref()?[1])))
            .collect();
        let in_view = truth.ball_px.iter().flatten().count();
        let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len().max(1) as f64).sqrt();
        eprintln!(
            "  ball: {} of {in_view} samples, RMS {rms:.3} px, worst {:.3} px",
            errs.len(),
            errs.iter().copied().fold(0.0, f64::max)
        );
        assert!(errs.len() as f64 >= 0.95 * in_view as f64 && rms <= 0.3, "the ball");
        assert_eq!(e.swaps, 0, "identity swaps");
        assert_eq!(e.filled_hidden, 0, "hidden samples filled");
        assert!(e.rms <= 0.1, "RMS {} px", e.rms);
        assert!(e.worst <= 0.5, "worst {} px", e.worst);
        // Every visible sample found (a marker in view is tracked).
        let visible: usize = truth.markers_px.iter().map(|m| m.iter().flatten().count()).sum();
        assert!(e.n as f64 >= 0.98 * visible as f64, "{} of {visible} visible samples tracked", e.n);
        let lamp = truth.lamp_px.unwrap();
        assert!(
            t.static_spots.iter().any(|s| (s[0] - lamp[0]).hypot(s[1] - lamp[1]) < 1.0),
            "the lamp is a static spot"
        );
        for track in &t.markers {
            assert!(
                track.samples.iter().flatten().all(|s| (s.u - lamp[0]).hypot(s.v - lamp[1]) > 5.0),
                "the lamp reported"
            );
        }
    }
}

/// Part 2's measurement: the weighted centroid (the default) against a Gaussian fit, on the
/// same test videos (two throws, the generator's blur, noise and H.264), each marker sample
/// against the truth. The test holds the default to be the more accurate of the two: were the
/// fit better, the default would be wrong.
#[test]
fn centroid_against_gaussian_fit() {
    let test = "centroid_against_gaussian_fit";
    let (mut centroid, mut gaussian) = ((0.0, 0usize), (0.0, 0usize));
    for seed in [1, 7] {
        let Some((path, truth, _)) = video(seed, &VideoSpec { seed, ..VideoSpec::default() }, test) else { return };
        for (refinement, sum) in [(Refinement::Centroid, &mut centroid), (Refinement::Gaussian, &mut gaussian)] {
            let mut o = options();
            o.markers.refinement = refinement;
            let t = track_video(&path, &o, &|_, _| {}).unwrap();
            let e = compare(&t, &truth);
            eprintln!("seed {seed}, {refinement:?}: {} samples, RMS {:.4} px, worst {:.4} px", e.n, e.rms, e.worst);
            assert_eq!(e.swaps, 0, "{refinement:?}: identity swaps");
            sum.0 += e.rms * e.rms * e.n as f64;
            sum.1 += e.n;
        }
    }
    let rms = |(s2, n): (f64, usize)| (s2 / n.max(1) as f64).sqrt();
    eprintln!("both throws: centroid RMS {:.4} px, Gaussian fit RMS {:.4} px", rms(centroid), rms(gaussian));
    assert!(rms(centroid) <= rms(gaussian), "the Gaussian fit is the more accurate: make it the default");
}
