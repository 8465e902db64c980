//! Writes a big synthetic trial for memory and speed measurements:
//! `cargo run --release --example big_trial -- OUT.c3d [FRAMES] [MARKERS]` (default 1 000 000
//! frames × 40 markers, 200 Hz). The first five markers are the arm5 chain swinging in the XY
//! plane; the others drift slowly. See bench/README.md.

use kinanim_core::{LengthUnit, Marker, Trial};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).ok_or("usage: big_trial OUT.c3d [FRAMES] [MARKERS]")?;
    let frames: usize = args.get(2).map_or(Ok(1_000_000), |s| s.parse())?;
    let n_markers: usize = args.get(3).map_or(Ok(40), |s| s.parse())?;
    let fs = 200.0;
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    let lengths = [0.49, 0.32, 0.25, 0.18];
    let mut markers = Vec::with_capacity(n_markers);
    let mut chain: Vec<Vec<[f64; 3]>> = (0..5).map(|_| Vec::with_capacity(frames)).collect();
    for i in 0..frames {
        let t = i as f64 / fs;
        let swing = (t * 2.0).sin();
        let dirs = [1.45, -1.57 + 1.2 * swing, -1.4 + 1.3 * swing, -1.3 + 1.5 * swing];
        let mut p = [0.1 * (t * 0.3).sin(), 0.95, 0.0];
        chain[0].push(p);
        for (k, (d, l)) in dirs.iter().zip(lengths).enumerate() {
            p = [p[0] + l * d.cos(), p[1] + l * d.sin(), 0.0];
            chain[k + 1].push(p);
        }
    }
    for (k, c) in chain.into_iter().enumerate() {
        markers.push(Marker::from_raw(names[k], names[k], c));
    }
    for m in 5..n_markers {
        let pts = (0..frames).map(|i| {
            let t = i as f64 / fs;
            [0.5 + 0.01 * m as f64 + 0.05 * (t + m as f64).sin(), 1.0 + 0.02 * (t * 0.7).cos(), 0.1]
        });
        markers.push(Marker::from_raw(format!("extra{m}"), format!("extra{m}"), pts.collect()));
    }
    let trial = Trial {
        dims: 3,
        sample_rate_hz: fs,
        frame_numbers: (1..=frames as i64).collect(),
        start_time_s: 0.0,
        markers,
        source_unit: LengthUnit::Millimetre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: None,
    };
    kinanim_io::write_trial(std::path::Path::new(out), &trial)?;
    let decoded = frames * n_markers * (24 + 1);
    println!("wrote {out}: {frames} frames × {n_markers} markers; decoded in kinanim: {:.0} MB (positions f64×3 + provenance)", decoded as f64 / 1e6);
    Ok(())
}
