//! Signal processing for digitized trajectories.
//!
//! - [`lowpass`]: a second-order Butterworth section run forward then backward (zero lag), with
//!   scipy's `filtfilt` edge handling, on each contiguous run of present samples;
//!   [`lowpass_many`] for many channels at once (four recurrences interleaved, threads).
//! - [`residual_curve`] and [`auto_cutoff`]: Winter's residual analysis for an objective cutoff.
//! - [`fill_gaps`]: cubic-spline filling of short gaps.
//! - [`derivative`]: central differences, one-sided at the ends of each run.
//! - [`spline`]: Woltring's generalized cross-validation smoothing spline (GCVSPL), with its
//!   derivatives.
//!
//! Missing samples are NaN throughout and stay NaN unless a function says it fills them.

pub mod spline;
pub mod trial;

use std::f64::consts::{PI, SQRT_2};

/// Winter's correction constant for a dual-pass second-order filter, exactly `(√2 − 1)^(1/4)`
/// (Winter prints 0.802).
pub fn winter_c() -> f64 {
    (SQRT_2 - 1.0).powf(0.25)
}

/// How the cutoff of the dual pass is defined.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Convention {
    /// Winter's: the single pass is designed at `atan(tan(π·fc/fs)/C)·fs/π`, so the dual pass is
    /// −3 dB at fc.
    #[default]
    Winter,
    /// scipy's `filtfilt(butter(2, fc))`: the single pass is −3 dB at fc, the dual pass −6 dB.
    Plain,
}

impl Convention {
    pub fn name(self) -> &'static str {
        match self {
            Convention::Winter => "winter",
            Convention::Plain => "plain",
        }
    }
}

impl std::str::FromStr for Convention {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "winter" => Ok(Convention::Winter),
            "plain" => Ok(Convention::Plain),
            _ => Err(format!("unknown filter convention {s:?}; expected winter or plain")),
        }
    }
}

/// A zero-lag low-pass filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lowpass {
    pub cutoff_hz: f64,
    pub sample_rate_hz: f64,
    pub convention: Convention,
}

/// What can go wrong designing a filter.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SignalError {
    #[error("cutoff {cutoff_hz} Hz must be positive and below the Nyquist frequency {nyquist_hz} Hz")]
    Cutoff { cutoff_hz: f64, nyquist_hz: f64 },
    #[error("sample rate {sample_rate_hz} Hz is not a positive finite number")]
    SampleRate { sample_rate_hz: f64 },
    #[error("spline half order {half_order} must be 2 (cubic), 3 (quintic) or 4 (heptic)")]
    HalfOrder { half_order: usize },
    #[error("smoothing parameter {lambda} must be a finite number ≥ 0")]
    Lambda { lambda: f64 },
    #[error(
        "residual analysis grid: step {step_hz} Hz up to {top_hz} Hz must be a positive step of at most \
         {MAX_GRID_STEPS} steps"
    )]
    Grid { step_hz: f64, top_hz: f64 },
}

/// A second-order section `b0 + b1 z⁻¹ + b2 z⁻²` over `1 + a1 z⁻¹ + a2 z⁻²`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad {
    pub b: [f64; 3],
    /// `[1, a1, a2]`.
    pub a: [f64; 3],
}

impl Lowpass {
    /// The single-pass cutoff actually designed, Hz.
    pub fn single_pass_cutoff_hz(&self) -> f64 {
        match self.convention {
            Convention::Plain => self.cutoff_hz,
            Convention::Winter => {
                ((PI * self.cutoff_hz / self.sample_rate_hz).tan() / winter_c()).atan() * self.sample_rate_hz / PI
            }
        }
    }

    /// The second-order Butterworth section (bilinear transform with pre-warping, as scipy's
    /// `butter(2, fc / (fs / 2))`).
    pub fn biquad(&self) -> Result<Biquad, SignalError> {
        let fs = self.sample_rate_hz;
        if !(fs.is_finite() && fs > 0.0) {
            return Err(SignalError::SampleRate { sample_rate_hz: fs });
        }
        let nyquist_hz = fs / 2.0;
        if !(self.cutoff_hz > 0.0 && self.cutoff_hz < nyquist_hz) {
            return Err(SignalError::Cutoff { cutoff_hz: self.cutoff_hz, nyquist_hz });
        }
        let k = (PI * self.single_pass_cutoff_hz() / fs).tan();
        let k2 = k * k;
        let norm = 1.0 / (1.0 + SQRT_2 * k + k2);
        let b0 = k2 * norm;
        Ok(Biquad { b: [b0, 2.0 * b0, b0], a: [1.0, 2.0 * (k2 - 1.0) * norm, (1.0 - SQRT_2 * k + k2) * norm] })
    }
}

impl Biquad {
    /// The initial state for a unit step (scipy's `lfilter_zi`), direct form II transposed.
    pub fn step_state(&self) -> [f64; 2] {
        let [b0, b1, b2] = self.b;
        let [_, a1, a2] = self.a;
        let (c0, c1) = (b1 - a1 * b0, b2 - a2 * b0);
        let z0 = (c0 + c1) / (1.0 + a1 + a2);
        [z0, c1 - a2 * z0]
    }

    /// Runs the section over `x` from its last sample to its first, in place: the same as
    /// reversing, filtering and reversing back.
    fn run_backward(&self, x: &mut [f64], mut z: [f64; 2]) {
        let [b0, b1, b2] = self.b;
        let [_, a1, a2] = self.a;
        for v in x.iter_mut().rev() {
            let xn = *v;
            let y = b0 * xn + z[0];
            z[0] = b1 * xn - a1 * y + z[1];
            z[1] = b2 * xn - a2 * y;
            *v = y;
        }
    }

    /// Runs the section over `x` in place from state `z` (direct form II transposed, as
    /// scipy's `lfilter`).
    fn run(&self, x: &mut [f64], mut z: [f64; 2]) {
        let [b0, b1, b2] = self.b;
        let [_, a1, a2] = self.a;
        for v in x.iter_mut() {
            let xn = *v;
            let y = b0 * xn + z[0];
            z[0] = b1 * xn - a1 * y + z[1];
            z[1] = b2 * xn - a2 * y;
            *v = y;
        }
    }
}

/// The padding scipy's `filtfilt` uses for one second-order section: `3 · max(len(a), len(b))`.
pub const FILTFILT_PADLEN: usize = 9;

/// Zero-lag filtering of a run of present samples, as scipy's `filtfilt(b, a, x)` with its
/// defaults: odd extension of 9 samples at each end, each pass started from the step state
/// scaled by that pass's first sample.
///
/// Runs too short for scipy (9 samples or fewer) are padded by `len − 1` samples instead, the
/// most an odd extension can take; a run of one sample is returned as it is.
pub fn filtfilt(x: &[f64], biquad: &Biquad) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return x.to_vec();
    }
    let pad = FILTFILT_PADLEN.min(n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    // Odd extension: 2·x[0] − x[pad..0], then x, then 2·x[n−1] − x[n−2..n−2−pad].
    ext.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
    let zi = biquad.step_state();
    let x0 = ext[0];
    biquad.run(&mut ext, [zi[0] * x0, zi[1] * x0]);
    // The backward pass runs over the same buffer from its end (no reversed copies).
    let y0 = ext[ext.len() - 1];
    biquad.run_backward(&mut ext, [zi[0] * y0, zi[1] * y0]);
    ext.truncate(pad + n);
    ext.drain(..pad);
    ext
}

/// Channels filtered side by side in [`lowpass_many`]: eight independent recurrences in one
/// loop, so each one's latency hides behind the others' (and the compiler packs the lanes into
/// vector registers). Plain arrays, no SIMD crate: the arithmetic per lane is the scalar
/// recurrence's, operation for operation, so every channel's result is bit for bit
/// [`filtfilt`]'s whatever the grouping or the thread count.
pub const LANES: usize = 8;

/// [`filtfilt`] of `L` channels of one length `n` (at least `FILTFILT_PADLEN + 1`), in place:
/// the odd extensions are kept in two small arrays, the forward pass runs over the front one,
/// the channels and the back one, the backward pass over the back one and the channels (the
/// front extension's backward values are dropped by `filtfilt` too).
#[inline(always)]
fn filtfilt_lanes<const L: usize>(ch: [&mut [f64]; L], n: usize, bq: &Biquad) {
    const PAD: usize = FILTFILT_PADLEN;
    // Each exactly n long: the loops below index within it.
    let ch: [&mut [f64]; L] = ch.map(|c| &mut c[..n]);
    let (b0, b1, b2) = (bq.b[0], bq.b[1], bq.b[2]);
    let (a1, a2) = (bq.a[1], bq.a[2]);
    let mut pre = [[0.0; L]; PAD];
    let mut post = [[0.0; L]; PAD];
    for l in 0..L {
        let x = &ch[l];
        for j in 0..PAD {
            pre[j][l] = 2.0 * x[0] - x[PAD - j];
            post[j][l] = 2.0 * x[n - 1] - x[n - 2 - j];
        }
    }
    let zi = bq.step_state();
    let (mut z0, mut z1) = ([0.0; L], [0.0; L]);
    let step = |v: &mut [f64; L], z0: &mut [f64; L], z1: &mut [f64; L]| {
        for l in 0..L {
            let xn = v[l];
            let y = b0 * xn + z0[l];
            z0[l] = b1 * xn - a1 * y + z1[l];
            z1[l] = b2 * xn - a2 * y;
            v[l] = y;
        }
    };
    let mut ch = ch;
    // Samples i0..i0 + len (at most BLOCK) through the recurrence, forward or backward: copied
    // into a tile on the stack (lanes side by side, in L1), run, copied back. The copies index
    // slices of a known length and the recurrence a fixed-size array: no bounds checks inside.
    const BLOCK: usize = 64;
    let mut tile = [[0.0; L]; BLOCK];
    let mut sweep = |i0: usize, len: usize, forward: bool, z0: &mut [f64; L], z1: &mut [f64; L]| {
        let len = len.min(BLOCK);
        for l in 0..L {
            for (t, x) in tile[..len].iter_mut().zip(&ch[l][i0..i0 + len]) {
                t[l] = *x;
            }
        }
        // The state in locals through the block (registers, not memory).
        let (mut s0, mut s1) = (*z0, *z1);
        if forward {
            for v in tile[..len].iter_mut() {
                step(v, &mut s0, &mut s1);
            }
        } else {
            for v in tile[..len].iter_mut().rev() {
                step(v, &mut s0, &mut s1);
            }
        }
        (*z0, *z1) = (s0, s1);
        for l in 0..L {
            for (t, x) in tile[..len].iter().zip(&mut ch[l][i0..i0 + len]) {
                *x = t[l];
            }
        }
    };
    for l in 0..L {
        z0[l] = zi[0] * pre[0][l];
        z1[l] = zi[1] * pre[0][l];
    }
    for v in pre.iter_mut() {
        step(v, &mut z0, &mut z1);
    }
    let whole = n / BLOCK * BLOCK;
    for i0 in (0..whole).step_by(BLOCK) {
        sweep(i0, BLOCK, true, &mut z0, &mut z1);
    }
    sweep(whole, n - whole, true, &mut z0, &mut z1);
    for v in post.iter_mut() {
        step(v, &mut z0, &mut z1);
    }
    for l in 0..L {
        z0[l] = zi[0] * post[PAD - 1][l];
        z1[l] = zi[1] * post[PAD - 1][l];
    }
    for v in post.iter_mut().rev() {
        step(v, &mut z0, &mut z1);
    }
    sweep(whole, n - whole, false, &mut z0, &mut z1);
    for i0 in (0..whole).step_by(BLOCK).rev() {
        sweep(i0, BLOCK, false, &mut z0, &mut z1);
    }
}

kinanim_core::widest_simd!(
    /// One group of up to [`LANES`] channels of one length, in the widest registers the
    /// processor has (AVX-512 or AVX2, found at run time; no multiply and add fused: the same
    /// operations, the same bits).
    fn filtfilt_group(group: &mut [&mut [f64]], bq: &Biquad) => filtfilt_group_any
);

/// One group of up to [`LANES`] channels of one length: eight, four, two or one at a time.
#[inline(always)]
fn filtfilt_group_any(group: &mut [&mut [f64]], bq: &Biquad) {
    let Some(n) = group.first().map(|c| c.len()) else { return };
    let mut rest: &mut [&mut [f64]] = group;
    while !rest.is_empty() {
        let take = GROUPS.into_iter().find(|k| *k <= rest.len()).unwrap_or(1);
        let (now, later) = rest.split_at_mut(take);
        match take {
            8 => lanes::<8>(now, n, bq),
            4 => lanes::<4>(now, n, bq),
            2 => lanes::<2>(now, n, bq),
            _ => lanes::<1>(now, n, bq),
        }
        rest = later;
    }
}

/// The group sizes, largest first: a group of 8 (one AVX-512 or two AVX2 registers a variable)
/// costs what 4 do where the recurrence's latency bounds both (an Intel Xeon), and little more
/// per channel where memory does (an AMD EPYC); 16 spill registers.
const GROUPS: [usize; 4] = [8, 4, 2, 1];

/// `now`'s `L` channels through [`filtfilt_lanes`].
#[inline(always)]
fn lanes<const L: usize>(now: &mut [&mut [f64]], n: usize, bq: &Biquad) {
    let refs: Vec<&mut [f64]> = now.iter_mut().map(|c| &mut **c).collect();
    if let Ok(group) = <[&mut [f64]; L]>::try_from(refs) {
        filtfilt_lanes(group, n, bq);
    }
}

/// [`lowpass`] of many channels at once, in place: the ones present throughout are filtered
/// [`LANES`] at a time on up to `threads` threads (channels of one length together, each thread
/// an even share), the others run by run as [`lowpass`] does. Every channel's result equals
/// [`lowpass`]'s bit for bit, at any thread count.
pub fn lowpass_many(channels: &mut [Vec<f64>], filter: &Lowpass, threads: usize) -> Result<(), SignalError> {
    let biquad = filter.biquad()?;
    // Channels of one length, whole and long enough, grouped by that length.
    let mut whole: std::collections::BTreeMap<usize, Vec<&mut [f64]>> = Default::default();
    for x in channels.iter_mut() {
        if x.len() > FILTFILT_PADLEN && x.iter().all(|v| v.is_finite()) {
            whole.entry(x.len()).or_default().push(x.as_mut_slice());
        } else {
            let y = lowpass(x, filter)?;
            x.copy_from_slice(&y);
        }
    }
    // Each length's channels split evenly over the threads, each share filtered in groups.
    // Even shares, not whole groups of 8: a group streams its channels through memory twice
    // (forward, then backward), and on a processor whose memory, not the recurrence's
    // latency, bounds a group of 8 (an AMD EPYC: 8, 4, 2, 1 channels take 1, 0.43, 0.28 and
    // 0.22 of a group of 8's time) each thread must stream its half.
    let threads = threads.max(1);
    let mut shares: Vec<Vec<&mut [f64]>> = Vec::new();
    for (_, mut same) in whole {
        let per = same.len().div_ceil(threads).max(1);
        while !same.is_empty() {
            let rest = same.split_off(per.min(same.len()));
            shares.push(std::mem::replace(&mut same, rest));
        }
    }
    let bq = &biquad;
    let filter_share = |share: &mut Vec<&mut [f64]>| {
        for g in share.chunks_mut(LANES) {
            filtfilt_group(g, bq);
        }
    };
    // At most `threads` shares at once (channels of several lengths make more shares than
    // threads), the last of each batch on this thread.
    for batch in shares.chunks_mut(threads) {
        std::thread::scope(|s| {
            let Some((last, others)) = batch.split_last_mut() else { return };
            for share in others {
                s.spawn(|| filter_share(share));
            }
            filter_share(last);
        });
    }
    Ok(())
}

/// The contiguous runs of finite samples, as half-open index ranges.
pub fn present_runs(x: &[f64]) -> Vec<std::ops::Range<usize>> {
    let mut runs = Vec::new();
    let mut start = None;
    for (i, v) in x.iter().enumerate() {
        match (v.is_finite(), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                runs.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        runs.push(s..x.len());
    }
    runs
}

/// Low-passes `x`, each contiguous run of present samples separately; NaN stays NaN.
pub fn lowpass(x: &[f64], filter: &Lowpass) -> Result<Vec<f64>, SignalError> {
    let biquad = filter.biquad()?;
    let mut out = vec![f64::NAN; x.len()];
    for run in present_runs(x) {
        let y = filtfilt(&x[run.clone()], &biquad);
        out[run].copy_from_slice(&y);
    }
    Ok(out)
}

/// RMS of `raw − filtered` over the present samples, for each cutoff (Winter §3.4.4.3).
pub fn residual_curve(
    x: &[f64],
    sample_rate_hz: f64,
    convention: Convention,
    cutoffs_hz: &[f64],
) -> Result<Vec<f64>, SignalError> {
    residual_curve_multi(&[x], sample_rate_hz, convention, cutoffs_hz)
}

/// One residual curve over several signals together (one cutoff for a marker's coordinates).
///
/// The cutoffs are tried [`LANES`] at a time, each lane its own filter over the same run
/// ([`residuals_lanes`]), in as many even parts as threads ([`lane_groups`]): every residual is the one-at-a-time
/// definition's bit for bit (the same recurrence per lane, the same order of summation).
pub fn residual_curve_multi(
    xs: &[&[f64]],
    sample_rate_hz: f64,
    convention: Convention,
    cutoffs_hz: &[f64],
) -> Result<Vec<f64>, SignalError> {
    let biquads = grid_filters(cutoffs_hz, sample_rate_hz, convention)?;
    let signals = Signals::new(xs);
    Ok(signals.residuals(&biquads, signals.threads_for(biquads.len())))
}

/// Each cutoff's filter, or the first cutoff no filter can have.
fn grid_filters(cutoffs_hz: &[f64], sample_rate_hz: f64, convention: Convention) -> Result<Vec<Biquad>, SignalError> {
    cutoffs_hz.iter().map(|&cutoff_hz| Lowpass { cutoff_hz, sample_rate_hz, convention }.biquad()).collect()
}

/// The signals of one residual curve, with what every evaluation of it needs: their runs of
/// present samples and how many samples are present.
struct Signals<'a> {
    xs: &'a [&'a [f64]],
    runs: Vec<Vec<std::ops::Range<usize>>>,
    present: usize,
    samples: usize,
}

impl<'a> Signals<'a> {
    fn new(xs: &'a [&'a [f64]]) -> Signals<'a> {
        Signals {
            xs,
            runs: xs.iter().map(|x| present_runs(x)).collect(),
            present: xs.iter().map(|x| x.iter().filter(|v| v.is_finite()).count()).sum(),
            samples: xs.iter().map(|x| x.len()).sum(),
        }
    }

    /// Threads for a curve of `cutoffs` points: they pay for themselves on long signals only.
    fn threads_for(&self, cutoffs: usize) -> usize {
        if self.samples.saturating_mul(cutoffs) >= 1 << 22 {
            kinanim_core::threads::budget()
        } else {
            1
        }
    }

    /// The RMS residual for each filter, on up to `threads` threads (the same bits at any).
    fn residuals(&self, biquads: &[Biquad], threads: usize) -> Vec<f64> {
        let groups = lane_groups(biquads, threads);
        let sums = kinanim_core::threads::map_in_order(&groups, threads, |(g, real)| {
            let mut sums = residual_sums(self.xs, &self.runs, g);
            sums.truncate(*real);
            sums
        });
        let present = self.present;
        sums.into_iter()
            .flatten()
            .map(|sum| if present == 0 { f64::NAN } else { (sum / present as f64).sqrt() })
            .collect()
    }
}

/// The cutoffs' filters in groups for [`residuals_lanes`], in order: as many even, contiguous
/// parts as `threads` (one a thread, so the threads finish together), each part in groups of
/// [`LANES`], its last group made up to 8, 4 or 2 lanes with copies of its last filter, whose
/// sums are dropped; with the number of real lanes of each. (Sixteen lanes at a time were no
/// faster: the two threads share the processor's arithmetic.)
fn lane_groups(biquads: &[Biquad], threads: usize) -> Vec<(Vec<Biquad>, usize)> {
    let parts = threads.clamp(1, biquads.len().div_ceil(LANES).max(1));
    let mut groups = Vec::new();
    let mut start = 0;
    for p in 0..parts {
        let end = biquads.len() * (p + 1) / parts;
        for g in biquads[start..end].chunks(LANES) {
            let lanes = [2, 4, LANES].into_iter().find(|&l| l >= g.len()).unwrap_or(LANES);
            let mut group = g.to_vec();
            if let Some(&last) = g.last() {
                group.resize(lanes, last);
            }
            groups.push((group, g.len()));
        }
        start = end;
    }
    groups
}

kinanim_core::widest_simd!(
    /// Σ (x − y)² over the present samples of every signal, for each filter of `group` (at
    /// most [`LANES`]): the signals in order, each signal's runs of present samples in order,
    /// each run from its last sample to its first (the order the backward pass makes them in).
    /// In the widest registers the processor has (AVX-512 or AVX2, found at run time; no
    /// multiply and add fused, so the same bits).
    fn residual_sums(xs: &[&[f64]], runs: &[Vec<std::ops::Range<usize>>], group: &[Biquad]) -> Vec<f64> => residual_sums_any
);

#[inline(always)]
fn residual_sums_any(xs: &[&[f64]], runs: &[Vec<std::ops::Range<usize>>], group: &[Biquad]) -> Vec<f64> {
    let mut sums = vec![0.0; group.len()];
    // The forward passes' states at their checkpoints, for every run (a million samples' are
    // half a megabyte at 8 lanes).
    let mut values = Vec::new();
    for (x, runs) in xs.iter().zip(runs) {
        for run in runs.iter().cloned() {
            let r = &x[run];
            let done = match group.len() {
                8 => residuals_lanes::<8>(r, group, &mut sums, &mut values),
                4 => residuals_lanes::<4>(r, group, &mut sums, &mut values),
                2 => residuals_lanes::<2>(r, group, &mut sums, &mut values),
                _ => false,
            };
            if !done {
                for (s, bq) in sums.iter_mut().zip(group) {
                    let y = filtfilt(r, bq);
                    for (a, b) in r.iter().zip(&y).rev() {
                        *s += (a - b) * (a - b);
                    }
                }
            }
        }
    }
    sums
}

/// Adds to `sums` the residuals of one run of present samples filtered by `L` filters at once,
/// each a lane ([`filtfilt`]'s recurrence and edges, per lane); false (nothing added) for a run
/// too short for the full padding (the caller runs [`filtfilt`] then) or a group of another
/// size. The forward pass keeps only its state every 256 samples (in `scratch`); the backward
/// pass makes each block's forward outputs again from there as it comes to them (the block
/// before computed in the same loop: two independent recurrences the processor overlaps) and
/// adds the residuals as it goes, from the run's last sample to its first, as the
/// one-at-a-time definition adds them. The same bits as storing the forward pass, without a
/// run-long buffer to write and read back.
#[inline(always)]
fn residuals_lanes<const L: usize>(x: &[f64], group: &[Biquad], sums: &mut [f64], scratch: &mut Vec<f64>) -> bool {
    const PAD: usize = FILTFILT_PADLEN;
    let n = x.len();
    if n <= PAD || group.len() != L || sums.len() != L {
        return false;
    }
    let b0: [f64; L] = std::array::from_fn(|l| group[l].b[0]);
    let b1: [f64; L] = std::array::from_fn(|l| group[l].b[1]);
    let b2: [f64; L] = std::array::from_fn(|l| group[l].b[2]);
    let a1: [f64; L] = std::array::from_fn(|l| group[l].a[1]);
    let a2: [f64; L] = std::array::from_fn(|l| group[l].a[2]);
    let zi: [[f64; 2]; L] = std::array::from_fn(|l| group[l].step_state());
    let step = |xn: [f64; L], z0: &mut [f64; L], z1: &mut [f64; L]| -> [f64; L] {
        let mut y = [0.0; L];
        for l in 0..L {
            y[l] = b0[l] * xn[l] + z0[l];
            z0[l] = b1[l] * xn[l] - a1[l] * y[l] + z1[l];
            z1[l] = b2[l] * xn[l] - a2[l] * y[l];
        }
        y
    };
    // The odd extensions, the same for every lane.
    let pre: [f64; PAD] = std::array::from_fn(|j| 2.0 * x[0] - x[PAD - j]);
    let post: [f64; PAD] = std::array::from_fn(|j| 2.0 * x[n - 1] - x[n - 2 - j]);
    let (mut z0, mut z1): ([f64; L], [f64; L]) =
        (std::array::from_fn(|l| zi[l][0] * pre[0]), std::array::from_fn(|l| zi[l][1] * pre[0]));
    for v in pre {
        step([v; L], &mut z0, &mut z1);
    }
    // The forward pass keeps its state every CHECKPOINT samples only; the backward pass
    // makes the forward pass's outputs again from those, a block at a time in the first-level
    // cache, as it goes back through them (three filter steps a sample instead of two, but no
    // run-long buffer to write and read back: 64 MB a thread for a million samples).
    const CHECKPOINT: usize = 256;
    let blocks = n.div_ceil(CHECKPOINT);
    scratch.clear();
    scratch.reserve(blocks * 2 * L);
    for (k, &v) in x.iter().enumerate() {
        if k % CHECKPOINT == 0 {
            scratch.extend_from_slice(&z0);
            scratch.extend_from_slice(&z1);
        }
        step([v; L], &mut z0, &mut z1);
    }
    let mut tail = [[0.0; L]; PAD];
    for (t, &v) in tail.iter_mut().zip(&post) {
        *t = step([v; L], &mut z0, &mut z1);
    }
    let last = tail[PAD - 1];
    let (mut z0, mut z1): ([f64; L], [f64; L]) =
        (std::array::from_fn(|l| zi[l][0] * last[l]), std::array::from_fn(|l| zi[l][1] * last[l]));
    for t in tail.iter().rev() {
        step(*t, &mut z0, &mut z1);
    }
    // The backward pass adds each residual as it makes the sample: the filtered run is never
    // stored.
    let mut acc: [f64; L] = std::array::from_fn(|l| sums[l]);
    // Block b's outputs are made again while block b + 1 is gone back through: two
    // independent recurrences in one loop, which the processor overlaps.
    let state_at = |b: usize| -> ([f64; L], [f64; L]) {
        let state = &scratch[b * 2 * L..(b + 1) * 2 * L];
        (std::array::from_fn(|l| state[l]), std::array::from_fn(|l| state[L + l]))
    };
    let block = |b: usize| &x[b * CHECKPOINT..((b + 1) * CHECKPOINT).min(n)];
    let mut ys = [[[0.0; L]; CHECKPOINT]; 2];
    let (mut f0, mut f1) = state_at(blocks - 1);
    for (slot, &v) in ys[0].iter_mut().zip(block(blocks - 1)) {
        *slot = step([v; L], &mut f0, &mut f1);
    }
    for b in (0..blocks).rev() {
        let xs = block(b);
        let [cur, next] = if (blocks - 1 - b) % 2 == 0 {
            let [c, nx] = &mut ys;
            [c, nx]
        } else {
            let [nx, c] = &mut ys;
            [c, nx]
        };
        if b == 0 {
            for (v, a) in cur[..xs.len()].iter().zip(xs).rev() {
                let f = step(*v, &mut z0, &mut z1);
                for l in 0..L {
                    acc[l] += (a - f[l]) * (a - f[l]);
                }
            }
            break;
        }
        // Block b − 1 is whole (only the last block can be short).
        let before = block(b - 1);
        let (mut f0, mut f1) = state_at(b - 1);
        let m = xs.len();
        // (Written out, not a shared closure: the closure measured 8 % slower.)
        for k in 0..m {
            let f = step(cur[m - 1 - k], &mut z0, &mut z1);
            let a = xs[m - 1 - k];
            for l in 0..L {
                acc[l] += (a - f[l]) * (a - f[l]);
            }
            next[k] = step([before[k]; L], &mut f0, &mut f1);
        }
        for k in m..before.len() {
            next[k] = step([before[k]; L], &mut f0, &mut f1);
        }
    }
    sums.copy_from_slice(&acc);
    true
}

/// Settings of the residual analysis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidualAnalysis {
    pub sample_rate_hz: f64,
    pub convention: Convention,
    /// Grid step of the cutoffs tried, Hz (from one step up to `fit_to` × fs).
    pub step_hz: f64,
    /// The noise line is fitted to the curve between these fractions of the sample rate.
    pub fit_from: f64,
    pub fit_to: f64,
}

impl ResidualAnalysis {
    /// Defaults: a grid of fs/200 steps; the line fitted between fs/4 and 0.45·fs, where a
    /// movement sampled fast enough for its content holds only noise.
    pub fn new(sample_rate_hz: f64, convention: Convention) -> ResidualAnalysis {
        ResidualAnalysis { sample_rate_hz, convention, step_hz: sample_rate_hz / 200.0, fit_from: 0.25, fit_to: 0.45 }
    }
}

/// The outcome of a residual analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct CutoffChoice {
    /// The chosen cutoff, Hz: where the residual curve first falls to the noise line's
    /// intercept (linear interpolation between grid points).
    pub cutoff_hz: f64,
    /// The intercept at 0 Hz of the line fitted to the curve's high-frequency part: the RMS of
    /// the noise.
    pub noise_rms: f64,
    pub slope_per_hz: f64,
    /// The grid points the analysis evaluated, ascending, and their RMS residuals: the fitted
    /// part, and the lowest cutoffs up to at least the chosen one (the curve above the crossing
    /// and below the fitted part decides nothing; [`residual_curve`] gives the whole curve).
    pub cutoffs_hz: Vec<f64>,
    pub residuals: Vec<f64>,
}

/// How many of the lowest cutoffs [`auto_cutoff`] evaluates at a time once it knows the noise
/// line: two groups of [`LANES`], one a thread on two cores (on long signals). A constant, not
/// the thread count, so that the points evaluated are the same on any machine.
const AUTO_ROUND: usize = 2 * LANES;

/// The most grid points a residual analysis tries (its default tries 90).
pub const MAX_GRID_STEPS: usize = 100_000;

/// Winter's residual analysis: the RMS residual against cutoff, a line fitted to its
/// high-frequency (noise) part, and the cutoff where the curve meets that line's intercept.
/// `None` when there are too few samples or the curve never reaches the intercept.
///
/// The curve is evaluated where it decides something: first the fitted part (with the lowest
/// cutoffs that fill its last groups of lanes), then upwards from the lowest cutoff,
/// [`AUTO_ROUND`] at a time, until it falls to the intercept. Every residual is the one of
/// [`residual_curve`] over the whole grid, bit for bit, so the choice is too.
pub fn auto_cutoff(xs: &[&[f64]], settings: &ResidualAnalysis) -> Result<Option<CutoffChoice>, SignalError> {
    let fs = settings.sample_rate_hz;
    let top = settings.fit_to * fs;
    let steps = top / settings.step_hz;
    if !(settings.step_hz > 0.0 && steps.is_finite() && steps <= MAX_GRID_STEPS as f64) {
        return Err(SignalError::Grid { step_hz: settings.step_hz, top_hz: top });
    }
    let steps = steps.floor() as usize;
    let cutoffs_hz: Vec<f64> = (1..=steps).map(|k| k as f64 * settings.step_hz).collect();
    let signals = Signals::new(xs);
    if cutoffs_hz.len() < 4 || signals.present < 8 {
        return Ok(None);
    }
    // Every grid point's filter, whether evaluated or not: a grid reaching the Nyquist
    // frequency is an error wherever the crossing falls.
    let biquads = grid_filters(&cutoffs_hz, fs, settings.convention)?;
    // One thread count for every round, the whole curve's: a round is shorter than the curve,
    // but the signals are as long.
    let threads = signals.threads_for(cutoffs_hz.len());
    let lo = settings.fit_from * fs;
    let fitted_from = cutoffs_hz.iter().position(|f| *f >= lo).unwrap_or(cutoffs_hz.len());
    let mut residuals: Vec<Option<f64>> = vec![None; cutoffs_hz.len()];
    let evaluate = |ks: &[usize], residuals: &mut [Option<f64>]| {
        let filters: Vec<Biquad> = ks.iter().map(|&k| biquads[k]).collect();
        for (&k, r) in ks.iter().zip(signals.residuals(&filters, threads)) {
            residuals[k] = Some(r);
        }
    };
    let fitted = cutoffs_hz.len() - fitted_from;
    let filling = (fitted.div_ceil(AUTO_ROUND) * AUTO_ROUND - fitted).min(fitted_from);
    evaluate(&(fitted_from..cutoffs_hz.len()).chain(0..filling).collect::<Vec<_>>(), &mut residuals);
    let pts: Vec<(f64, f64)> = (fitted_from..cutoffs_hz.len())
        .filter_map(|k| residuals[k].filter(|r| r.is_finite()).map(|r| (cutoffs_hz[k], r)))
        .collect();
    if pts.len() < 2 {
        return Ok(None);
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let mut cutoff = None;
    for k in 0..cutoffs_hz.len() {
        // Below the fitted part, the points are evaluated upwards from the lowest: the ones
        // below k are all known.
        if residuals[k].is_none() {
            evaluate(&(k..(k + AUTO_ROUND).min(fitted_from)).collect::<Vec<_>>(), &mut residuals);
        }
        let Some(r) = residuals[k] else { continue };
        if r <= intercept {
            cutoff = Some(match k.checked_sub(1).and_then(|j| residuals[j].map(|r0| (j, r0))) {
                None => cutoffs_hz[0],
                Some((j, r0)) => {
                    let (f0, f1) = (cutoffs_hz[j], cutoffs_hz[k]);
                    f0 + (r0 - intercept) / (r0 - r) * (f1 - f0)
                }
            });
            break;
        }
    }
    let (cutoffs_hz, residuals) = cutoffs_hz.iter().zip(&residuals).filter_map(|(f, r)| r.map(|r| (*f, r))).unzip();
    Ok(cutoff.map(|cutoff_hz| CutoffChoice {
        cutoff_hz,
        noise_rms: intercept,
        slope_per_hz: slope,
        cutoffs_hz,
        residuals,
    }))
}

/// A gap of missing samples, as a half-open index range.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Gap {
    pub start: usize,
    pub end: usize,
}

impl Gap {
    pub fn len(&self) -> usize {
        self.end - self.start
    }
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }
}

/// The interior gaps of `x` (missing runs with present samples on both sides).
pub fn interior_gaps(x: &[f64]) -> Vec<Gap> {
    let runs = present_runs(x);
    runs.windows(2).map(|w| Gap { start: w[0].end, end: w[1].start }).collect()
}

/// Fills interior gaps of at most `max_gap` samples with a natural cubic spline through the
/// present samples around them: up to `SPLINE_NEIGHBOURS` on each side (the spline's knots are
/// at those samples' indices). Returns the filled series and the gaps filled and left.
pub fn fill_gaps(x: &[f64], max_gap: usize) -> (Vec<f64>, Vec<Gap>, Vec<Gap>) {
    let mut out = x.to_vec();
    let (mut filled, mut left) = (Vec::new(), Vec::new());
    for gap in interior_gaps(x) {
        if gap.len() > max_gap {
            left.push(gap);
            continue;
        }
        let before: Vec<usize> = (0..gap.start).rev().filter(|&i| x[i].is_finite()).take(SPLINE_NEIGHBOURS).collect();
        let after: Vec<usize> = (gap.end..x.len()).filter(|&i| x[i].is_finite()).take(SPLINE_NEIGHBOURS).collect();
        let knots: Vec<usize> = before.into_iter().rev().chain(after).collect();
        let ts: Vec<f64> = knots.iter().map(|&i| i as f64).collect();
        let ys: Vec<f64> = knots.iter().map(|&i| x[i]).collect();
        let Some(spline) = NaturalSpline::new(&ts, &ys) else {
            left.push(gap);
            continue;
        };
        for (i, slot) in out.iter_mut().enumerate().take(gap.end).skip(gap.start) {
            *slot = spline.at(i as f64);
        }
        filled.push(gap);
    }
    (out, filled, left)
}

/// Present samples used on each side of a gap by [`fill_gaps`].
pub const SPLINE_NEIGHBOURS: usize = 4;

/// A natural cubic spline through (t, y) knots with increasing t.
pub struct NaturalSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl NaturalSpline {
    /// The spline through the knots; `None` unless there is at least one knot, `t` and `y` have
    /// the same length, every value is finite and `t` strictly increases.
    pub fn new(t: &[f64], y: &[f64]) -> Option<NaturalSpline> {
        let n = t.len();
        if n == 0 || y.len() != n || t.iter().chain(y).any(|v| !v.is_finite()) || t.windows(2).any(|w| w[1] <= w[0]) {
            return None;
        }
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for the interior second derivatives (Thomas algorithm).
            let mut c_prime = vec![0.0; n];
            let mut d_prime = vec![0.0; n];
            for i in 1..n - 1 {
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                let a = h0;
                let b = 2.0 * (h0 + h1);
                let c = h1;
                let d = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
                let denom = b - a * c_prime[i - 1];
                c_prime[i] = c / denom;
                d_prime[i] = (d - a * d_prime[i - 1]) / denom;
            }
            for i in (1..n - 1).rev() {
                m[i] = d_prime[i] - c_prime[i] * m[i + 1];
            }
        }
        Some(NaturalSpline { t: t.to_vec(), y: y.to_vec(), m })
    }

    pub fn at(&self, x: f64) -> f64 {
        let n = self.t.len();
        if n == 1 {
            return self.y[0];
        }
        let k = match self.t.iter().position(|&tk| tk > x) {
            Some(0) => 0,
            Some(k) => k - 1,
            None => n - 2,
        };
        let (t0, t1) = (self.t[k], self.t[k + 1]);
        let h = t1 - t0;
        let (a, b) = ((t1 - x) / h, (x - t0) / h);
        a * self.y[k]
            + b * self.y[k + 1]
            + ((a * a * a - a) * self.m[k] + (b * b * b - b) * self.m[k + 1]) * h * h / 6.0
    }
}

/// The first derivative by central differences, one-sided at the ends of each run of present
/// samples (numpy's `gradient` with `edge_order=1`); a run of one sample has none (NaN).
pub fn derivative(x: &[f64], sample_rate_hz: f64) -> Vec<f64> {
    let mut out = vec![f64::NAN; x.len()];
    for run in present_runs(x) {
        let (s, e) = (run.start, run.end);
        if e - s < 2 {
            continue;
        }
        out[s] = (x[s + 1] - x[s]) * sample_rate_hz;
        out[e - 1] = (x[e - 1] - x[e - 2]) * sample_rate_hz;
        for i in s + 1..e - 1 {
            out[i] = (x[i + 1] - x[i - 1]) * sample_rate_hz / 2.0;
        }
    }
    out
}

#[cfg(test)]
mod tests;
