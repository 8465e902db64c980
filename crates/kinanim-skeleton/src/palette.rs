//! The trial colours every picture and file uses (GIF/MP4/PNG frames, the HTML report, the
//! .glb materials), so a trial has one colour wherever it is shown.
//!
//! Nine hues (Tableau 10 without its orange, which is the ball's), each in three shades: 27
//! distinct colours before trial 28 repeats trial 1's. Blocks take the nine hues.

/// An sRGB colour, 8 bits a channel.
pub type Rgb = [u8; 3];

/// The hues, in order.
pub const HUES: [Rgb; 9] = [
    [0x1f, 0x77, 0xb4],
    [0x2c, 0xa0, 0x2c],
    [0xd6, 0x27, 0x28],
    [0x94, 0x67, 0xbd],
    [0x8c, 0x56, 0x4b],
    [0xe3, 0x77, 0xc2],
    [0x7f, 0x7f, 0x7f],
    [0xbc, 0xbd, 0x22],
    [0x17, 0xbe, 0xcf],
];

/// The shades each hue takes, one after the other: full, darker, lighter toward white.
const SHADES: [(f64, f64); 3] = [(1.0, 0.0), (0.62, 0.0), (0.6, 0.4)];

/// How many trials get distinct colours.
pub const DISTINCT_TRIAL_COLOURS: usize = HUES.len() * SHADES.len();

/// Trial `k`'s colour (0-based).
pub fn trial_rgb(k: usize) -> Rgb {
    let hue = HUES[k % HUES.len()];
    let (scale, white) = SHADES[(k / HUES.len()) % SHADES.len()];
    hue.map(|c| (f64::from(c) * scale + 255.0 * white).round().clamp(0.0, 255.0) as u8)
}

/// Block `b`'s colour (1-based).
pub fn block_rgb(b: usize) -> Rgb {
    HUES[b.saturating_sub(1) % HUES.len()]
}

/// Every trial colour, in order.
pub fn all_trial_colours() -> impl Iterator<Item = Rgb> {
    (0..DISTINCT_TRIAL_COLOURS).map(trial_rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: trial colours repeated every 9 in frames and every 10 in the report.
    #[test]
    fn twenty_seven_trials_get_distinct_colours() {
        let set: std::collections::HashSet<Rgb> = all_trial_colours().collect();
        assert_eq!(set.len(), DISTINCT_TRIAL_COLOURS);
        assert_eq!(trial_rgb(0), trial_rgb(DISTINCT_TRIAL_COLOURS));
        assert_eq!(block_rgb(1), trial_rgb(0));
    }
}
