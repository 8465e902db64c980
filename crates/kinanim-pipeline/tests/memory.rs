//! Regression test for session 9's memory: `analyze` of a long trial kept every kinematic
//! series (336 bytes a frame for a 5-marker chain in space) and the report's series again as
//! `Option<f64>` before writing them. The heap is counted here by a counting allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use kinanim_core::{LengthUnit, Marker, Trial};

/// The system allocator, counting the bytes held and their peak since the last reset.
struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: passed on as given.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = HELD.fetch_add(layout.size(), Ordering::SeqCst) + layout.size();
            PEAK.fetch_max(now, Ordering::SeqCst);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: passed on as given.
        unsafe { System.dealloc(ptr, layout) };
        HELD.fetch_sub(layout.size(), Ordering::SeqCst);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// An arm of five markers moving in space for `frames` frames at 200 Hz: swinging segments,
/// out-of-plane sway, noise of a tenth of a millimetre and a few gaps.
fn long_trial(frames: usize) -> Trial {
    let mut rng = kinanim_core::rng::SplitMix64::new(41);
    let lengths = [0.45, 0.30, 0.26, 0.19];
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    let mut cols: Vec<Vec<[f64; 3]>> = (0..5).map(|_| Vec::with_capacity(frames)).collect();
    for i in 0..frames {
        let t = i as f64 / 200.0;
        let dirs = [1.5 + 0.1 * (t * 0.5).sin(), -1.6 + 1.1 * (t * 1.3).sin(), -1.2 + 0.8 * (t * 1.3).sin(), -1.1];
        let mut p = [0.2 * (t * 0.2).sin(), 0.9, 0.05 * (t * 0.7).cos()];
        cols[0].push(p);
        for (k, (d, l)) in dirs.iter().zip(lengths).enumerate() {
            p = [p[0] + l * d.cos(), p[1] + l * d.sin(), p[2] + 0.02 * (t + k as f64).sin()];
            cols[k + 1].push(p.map(|c| c + 1e-4 * (rng.uniform() - 0.5)));
        }
    }
    for (k, col) in cols.iter_mut().enumerate() {
        for i in (5_000 + 700 * k..5_000 + 700 * k + 25).filter(|&i| i < frames) {
            col[i] = [f64::NAN; 3];
        }
    }
    let markers = cols.into_iter().zip(names).map(|(c, n)| Marker::from_raw(n, n, c)).collect();
    Trial::new(3, 200.0, (0..frames as i64).collect(), 0.0, markers, LengthUnit::Metre).unwrap()
}

#[test]
fn a_long_trials_analysis_and_its_writing_hold_no_series() {
    // Past 2¹⁶ frames and at a budget of two threads, so the writers compute their blocks on
    // another thread too.
    let frames = 200_000;
    let trial = long_trial(frames);
    let trial_bytes = 5 * frames * (24 + 1) + 8 * frames;
    let settings = kinanim_pipeline::AnalyzeSettings::default();
    let before = HELD.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    let a = kinanim_pipeline::analyze_trial(std::path::Path::new("long.csv"), trial, &settings).unwrap();
    assert!(a.summary.segments.iter().all(|s| s.length_m.0 > 0.1), "{:?}", a.summary.segments);
    kinanim_core::threads::with_budget(2, || {
        serde_json::to_writer(std::io::sink(), &a.report()).unwrap();
        a.write_angles_csv(&mut std::io::sink()).unwrap();
    });
    let extra = PEAK.load(Ordering::SeqCst) - before;
    println!("held beyond the trial: {extra} bytes ({:.1} a frame)", extra as f64 / frames as f64);
    // Beyond the trial itself: one coordinate's copy and its gap-filled copy while the gaps
    // are looked for (16 bytes a frame), a few blocks of values in flight. Keeping the series,
    // as session 9 did, is 336 bytes a frame (the kinematics) and 16 a value more for the
    // report's: over ten times this bound.
    let bound = 24 * frames + (4 << 20);
    assert!(
        extra < bound,
        "the analysis and its writing held {extra} bytes beyond the trial's {trial_bytes} (bound {bound})"
    );
    // What the pictures ask for is still there.
    let k = a.kinematics().unwrap();
    assert_eq!(k.joints[1].alpha_rad.len(), frames);
}
