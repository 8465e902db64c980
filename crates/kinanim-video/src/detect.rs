//! Round markers found in a frame and refined to a fraction of a pixel.
//!
//! 1. **A score per pixel**, linear in how much of the pixel the marker covers: for white
//!    markers the smallest of R, G and B (a white marker is bright in every channel; a coloured
//!    ball, skin or a red shirt is not); for a coloured marker or the ball, the pixel's chroma
//!    along the colour's (`dot(p − mean(p), c − mean(c)) / |c − mean(c)|`, zero for any grey),
//!    a coloured marker at least half as saturated as its colour.
//! 2. **Local background**: the frame in tiles of 64 × 64 pixels, each tile's median score and
//!    its noise (σ from neighbouring pixels' differences, which edges hardly move), from every
//!    other pixel of every eighth row; a pixel of every other row and column is a candidate
//!    where its score exceeds the tile's median by `max(min_contrast, 6 σ)`.
//! 3. **Regions at half maximum**: from each candidate peak (brightest first), the pixels at or
//!    above halfway between the background and the peak (4-connected), first with the tile's
//!    level, then with the median of a ring just outside that region: round for a marker over
//!    any background, a bright skin or a dark shirt alike. Kept when its area is that of a disk
//!    between the radius limits, its second moments are round (the axes' ratio at least
//!    `min_roundness`) and it fills the ellipse those moments describe.
//! 4. **Sub-pixel refinement**: the intensity-weighted centroid of the score less the local
//!    background (the median of a ring just outside the marker), inside a circular window a
//!    little wider than the marker whose edge pixels count by the fraction inside it,
//!    re-centred on the result until it moves less than 1e-5 px (at most 50 times); or, asked
//!    for ([`Refinement::Gaussian`]), then a Gaussian fitted there (less accurate on the test
//!    videos: 0.077 against 0.072 px RMS, worst 0.53 against 0.22 px).
//!
//! Each detection carries its radius, contrast, a position uncertainty (the centroid's standard
//! error from the ring's noise: `σ_noise √Σ(u − û)² / Σw`), and a quality score in 0–1
//! (roundness × `1 / (1 + σ / 0.2 px)`).

/// The colour markers have.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MarkerColour {
    /// White (or any bright neutral): scored by min(R, G, B).
    White,
    /// A saturated colour, sRGB: scored by chroma along it.
    Rgb([u8; 3]),
}

impl std::str::FromStr for MarkerColour {
    type Err = String;
    /// `white`, `#rrggbb` or `R,G,B`.
    fn from_str(s: &str) -> Result<MarkerColour, String> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("white") {
            return Ok(MarkerColour::White);
        }
        let bad = || format!("{s:?}: expected white, #rrggbb or R,G,B");
        let rgb: [u8; 3] = if let Some(hex) = t.strip_prefix('#') {
            if hex.len() != 6 {
                return Err(bad());
            }
            let c = |k: usize| u8::from_str_radix(&hex[k..k + 2], 16).map_err(|_| bad());
            [c(0)?, c(2)?, c(4)?]
        } else {
            let parts: Vec<&str> = t.split(',').map(str::trim).collect();
            let [r, g, b] = parts.as_slice() else { return Err(bad()) };
            [r.parse().map_err(|_| bad())?, g.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?]
        };
        let mean = rgb.iter().map(|&c| c as f64).sum::<f64>() / 3.0;
        let chroma = rgb.iter().map(|&c| (c as f64 - mean).powi(2)).sum::<f64>().sqrt();
        if chroma < 40.0 {
            return Err(format!("{s:?} is nearly grey: a coloured marker needs a saturated colour (or use white)"));
        }
        Ok(MarkerColour::Rgb(rgb))
    }
}

/// What a marker looks like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectOptions {
    pub colour: MarkerColour,
    /// The smallest and largest marker radius, pixels.
    pub min_radius_px: f64,
    pub max_radius_px: f64,
    /// The least score above the local background a marker shows (0–255).
    pub min_contrast: f64,
    /// The least ratio of the short to the long axis.
    pub min_roundness: f64,
    /// How the centre is refined to a fraction of a pixel.
    pub refinement: Refinement,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            colour: MarkerColour::White,
            min_radius_px: 1.5,
            max_radius_px: 25.0,
            min_contrast: 40.0,
            min_roundness: 0.6,
            refinement: Refinement::Centroid,
        }
    }
}

impl DetectOptions {
    /// A ball's look, as `kinanim track --ball-color` uses it: a saturated `colour`, 2–60 px in
    /// radius, 40 over its background, roundness 0.5 (a ball in the hand is partly covered).
    pub fn ball(colour: MarkerColour) -> DetectOptions {
        DetectOptions {
            colour,
            min_radius_px: 2.0,
            max_radius_px: 60.0,
            min_contrast: 40.0,
            min_roundness: 0.5,
            ..Default::default()
        }
    }
}

/// `--ball-color`'s default and the test videos' ball: #ff7f0e.
pub const BALL_ORANGE: MarkerColour = MarkerColour::Rgb([255, 127, 14]);

/// The sub-pixel step (the module's step 4). Measured on the test videos (`tests/throws.rs`,
/// `centroid_against_gaussian_fit`): the centroid is the default because it is the more
/// accurate there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Refinement {
    /// The intensity-weighted centroid above 30 % of the contrast, re-centred.
    #[default]
    Centroid,
    /// Then a least-squares fit of a round Gaussian on a flat background (centre, height,
    /// width, background; Levenberg–Marquardt) to the pixels within the marker's radius + 2.5
    /// px of the centroid; the centroid's σ and quality kept.
    Gaussian,
}

impl std::str::FromStr for Refinement {
    type Err = String;
    /// `centroid` or `gaussian`.
    fn from_str(s: &str) -> Result<Refinement, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "centroid" => Ok(Refinement::Centroid),
            "gaussian" => Ok(Refinement::Gaussian),
            _ => Err(format!("{s:?}: expected centroid or gaussian")),
        }
    }
}

/// A marker found in a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// The centre, pixels (u right, v down; the top-left pixel's centre at 0, 0).
    pub u: f64,
    pub v: f64,
    /// The radius of the disk of the same area, pixels.
    pub radius_px: f64,
    /// The peak score above the local background.
    pub contrast: f64,
    /// The standard error of the centre, pixels (each axis).
    pub sigma_px: f64,
    /// The axes' ratio of its second moments (1 for a disk).
    pub roundness: f64,
    /// 0–1: roundness × 1 / (1 + σ / 0.2 px).
    pub quality: f64,
}

const TILE: usize = 64;

/// The grid rows the tiles' statistics read: every fourth (every eighth row of the frame), 32
/// × 8 samples of a whole tile.
const STATS_EVERY: usize = 4;

/// An image to look at pixel by pixel: a score image, or an RGB frame scored (or its luma
/// taken) where asked, so a frame is never converted whole.
#[derive(Clone, Copy)]
enum Img<'a> {
    Score(&'a [u8]),
    White(&'a [u8]),
    Chroma(&'a [u8], [i32; 3]),
    Luma(&'a [u8]),
}

impl Img<'_> {
    #[inline(always)]
    fn at(&self, i: usize) -> u8 {
        match *self {
            Img::Score(s) => s[i],
            Img::White(rgb) => white(rgb, i),
            Img::Chroma(rgb, w) => chroma(&rgb[3 * i..3 * i + 3], w),
            Img::Luma(rgb) => luma(rgb, i),
        }
    }
}

#[inline(always)]
fn white(rgb: &[u8], i: usize) -> u8 {
    let p = &rgb[3 * i..3 * i + 3];
    p[0].min(p[1]).min(p[2])
}

#[inline(always)]
fn luma(rgb: &[u8], i: usize) -> u8 {
    let p = &rgb[3 * i..3 * i + 3];
    ((77 * p[0] as u32 + 150 * p[1] as u32 + 29 * p[2] as u32 + 128) >> 8) as u8
}

/// A colour's chroma weights, fixed point (× 1024, on 3 × (p − mean(p)), scaled by 1.2 so the
/// colour itself scores about its chroma).
///
/// Returned as the coefficients `a_k = 3 w_k − Σ w` of the channels themselves: the score
/// `Σ w_k (3 c_k − Σ c) = Σ a_k c_k`, the same integers in fewer steps.
fn chroma_weights(c: [u8; 3]) -> [i32; 3] {
    let mean = (c[0] as f64 + c[1] as f64 + c[2] as f64) / 3.0;
    let d = [c[0] as f64 - mean, c[1] as f64 - mean, c[2] as f64 - mean];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-6);
    let w: [i32; 3] = std::array::from_fn(|k| (1.2 * 1024.0 * d[k] / n / 3.0).round() as i32);
    let total: i32 = w.iter().sum();
    w.map(|w| 3 * w - total)
}

#[inline(always)]
fn chroma(p: &[u8], a: [i32; 3]) -> u8 {
    ((a[0] * p[0] as i32 + a[1] * p[1] as i32 + a[2] * p[2] as i32) >> 10).clamp(0, 255) as u8
}

/// How a look scores a pixel.
#[derive(Clone, Copy)]
enum Score {
    White,
    Chroma([i32; 3]),
}

impl Score {
    fn of(c: MarkerColour) -> Score {
        match c {
            MarkerColour::White => Score::White,
            MarkerColour::Rgb(c) => Score::Chroma(chroma_weights(c)),
        }
    }

    fn img(self, rgb: &[u8]) -> Img<'_> {
        match self {
            Score::White => Img::White(rgb),
            Score::Chroma(w) => Img::Chroma(rgb, w),
        }
    }

    /// The highest score any pixel within these channel bounds can have.
    fn bound(self, (max, min): Bounds) -> u8 {
        match self {
            Score::White => max[0].min(max[1]).min(max[2]),
            Score::Chroma(a) => {
                // The score is Σ a_k c_k >> 10: linear in the channels.
                let bound: i32 = (0..3).map(|k| a[k] * if a[k] > 0 { max[k] as i32 } else { min[k] as i32 }).sum();
                (bound >> 10).clamp(0, 255) as u8
            }
        }
    }

    /// The scores of every other pixel of one row (`rgb` that row's whole pixels) into `out`:
    /// two pixels at a time (exact chunks, which the loops are fastest over), then an odd
    /// width's last one.
    fn row(self, rgb: &[u8], out: &mut [u8]) {
        let pairs = rgb.chunks_exact(6);
        let last = pairs.remainder();
        match self {
            Score::White => {
                for (o, p) in out.iter_mut().zip(pairs) {
                    *o = white(p, 0);
                }
            }
            Score::Chroma(w) => {
                for (o, p) in out.iter_mut().zip(pairs) {
                    *o = chroma(&p[..3], w);
                }
            }
        }
        if let (Some(o), [_, _, _]) = (out.get_mut(rgb.len() / 6), last) {
            *o = match self {
                Score::White => white(last, 0),
                Score::Chroma(w) => chroma(last, w),
            };
        }
    }
}

/// A frame's grids for each look at once, in one pass over its even rows: of every other
/// pixel, the rows the tiles' statistics read (every eighth row of the frame) scored; and per
/// tile, its even rows' largest and smallest value of each channel, which bound any look's
/// score there (`bounds`, row by row of tiles). `(width + 1) / 2` wide.
fn grids(
    rgb: &[u8],
    width: usize,
    height: usize,
    scores: &[Score],
    scan: Option<(&[bool], &[bool])>,
    out: &mut [Vec<u8>],
    bounds: &mut Vec<Bounds>,
) -> usize {
    let gw = width.div_ceil(2);
    let gh = height.div_ceil(2);
    let tx = width.div_ceil(TILE);
    for g in out.iter_mut() {
        g.resize(gw * gh, 0);
    }
    bounds.clear();
    let mut acc = vec![Extremes::default(); tx];
    for gy in 0..gh {
        let row = &rgb[3 * (2 * gy) * width..3 * (2 * gy + 1) * width];
        let tile_row = (2 * gy / TILE) * tx;
        if gy % STATS_EVERY == 0 {
            for (score, g) in scores.iter().zip(out.iter_mut()) {
                let g = &mut g[gy * gw..(gy + 1) * gw];
                match scan {
                    None => score.row(row, g),
                    // Only the tiles whose background is asked for.
                    Some((_, near)) => {
                        for (i, (seg, o)) in row.chunks(3 * TILE).zip(g.chunks_mut(TILE / 2)).enumerate() {
                            if near[tile_row + i] {
                                score.row(seg, o);
                            }
                        }
                    }
                }
            }
        }
        // Only the tiles to be scanned need their extremes; the others keep the empty
        // bounds, under any threshold.
        for (i, (a, seg)) in acc.iter_mut().zip(row.chunks(3 * TILE)).enumerate() {
            if scan.is_none_or(|(m, _)| m[tile_row + i]) {
                a.add(seg);
            }
        }
        if (gy + 1) % (TILE / 2) == 0 || gy + 1 == gh {
            bounds.extend(acc.iter().map(Extremes::bounds));
            acc.iter_mut().for_each(|a| *a = Extremes::default());
        }
    }
    gw
}

/// A stretch of pixels' largest and smallest value of each channel.
type Bounds = ([u8; 3], [u8; 3]);

/// Running extremes of RGB pixels, 48 bytes (16 pixels) at a time: byte `j` holds channel
/// `j % 3`.
#[derive(Clone, Copy)]
struct Extremes {
    hi: [u8; 48],
    lo: [u8; 48],
}

impl Default for Extremes {
    fn default() -> Self {
        Extremes { hi: [0; 48], lo: [255; 48] }
    }
}

impl Extremes {
    /// Whole RGB pixels.
    fn add(&mut self, rgb: &[u8]) {
        let blocks = rgb.chunks_exact(48);
        let rest = blocks.remainder();
        let (mut hi, mut lo) = (self.hi, self.lo);
        for b in blocks {
            // Fixed-size arrays: the loop becomes three 16-byte max and min instructions.
            let b: &[u8; 48] = b.try_into().unwrap_or(&[0; 48]);
            for j in 0..48 {
                hi[j] = hi[j].max(b[j]);
                lo[j] = lo[j].min(b[j]);
            }
        }
        (self.hi, self.lo) = (hi, lo);
        for (j, &v) in rest.iter().enumerate() {
            self.hi[j] = self.hi[j].max(v);
            self.lo[j] = self.lo[j].min(v);
        }
    }

    fn bounds(&self) -> Bounds {
        let (mut max, mut min) = ([0u8; 3], [255u8; 3]);
        for j in 0..48 {
            max[j % 3] = max[j % 3].max(self.hi[j]);
            min[j % 3] = min[j % 3].min(self.lo[j]);
        }
        (max, min)
    }
}

/// A score image's grid (every other pixel of every other row), `(width + 1) / 2` wide.
fn grid(s: &[u8], width: usize, height: usize, out: &mut Vec<u8>) -> usize {
    let gw = width.div_ceil(2);
    out.clear();
    for y in (0..height).step_by(2) {
        out.extend(s[y * width..(y + 1) * width].iter().step_by(2));
    }
    gw
}

/// Per tile, from every fourth row of the grid (32 × 8 samples of a whole tile): the median
/// score, and the noise's σ from neighbouring samples' differences (1.4826 × their median
/// absolute value / √2: edges and a two-toned tile do not inflate it).
fn tile_background(
    g: &[u8],
    gw: usize,
    width: usize,
    height: usize,
    near: Option<&[bool]>,
) -> (Vec<(f32, f32)>, usize) {
    let tx = width.div_ceil(TILE);
    let ty = height.div_ceil(TILE);
    let gh = g.len() / gw.max(1);
    let mut out = Vec::with_capacity(tx * ty);
    let pct = |hist: &[u32; 256], n: u32, q: f64| {
        let want = ((q * n as f64).ceil() as u32).max(1);
        let mut acc = 0;
        for (k, c) in hist.iter().enumerate() {
            acc += c;
            if acc >= want {
                return k as f32;
            }
        }
        255.0
    };
    let half = TILE / 2;
    for j in 0..ty {
        for i in 0..tx {
            if near.is_some_and(|m| !m[j * tx + i]) {
                // Not asked for: a threshold no score passes.
                out.push((255.0, 1.0));
                continue;
            }
            // Two histograms of each, filled alternately: a flat tile's samples fall in the
            // same bin, and one histogram's increments would wait on each other.
            let mut hist = [[0u32; 256]; 2];
            let mut diffs = [[0u32; 256]; 2];
            let (x0, x1) = (i * half, ((i + 1) * half).min(gw));
            let (y0, y1) = (j * half, ((j + 1) * half).min(gh));
            let (mut n, mut nd) = (0u32, 0u32);
            for y in (y0..y1).step_by(STATS_EVERY) {
                let row = &g[y * gw + x0..y * gw + x1];
                let mut pairs = row.chunks_exact(2);
                for p in &mut pairs {
                    hist[0][p[0] as usize] += 1;
                    hist[1][p[1] as usize] += 1;
                    diffs[0][p[0].abs_diff(p[1]) as usize] += 1;
                }
                for &v in pairs.remainder() {
                    hist[0][v as usize] += 1;
                }
                for p in row.get(1..).unwrap_or(&[]).chunks_exact(2) {
                    diffs[1][p[0].abs_diff(p[1]) as usize] += 1;
                }
                n += row.len() as u32;
                nd += row.len().saturating_sub(1) as u32;
            }
            let hist: [u32; 256] = std::array::from_fn(|k| hist[0][k] + hist[1][k]);
            let diffs: [u32; 256] = std::array::from_fn(|k| diffs[0][k] + diffs[1][k]);
            let med = pct(&hist, n.max(1), 0.5);
            let sigma = if nd > 0 { 1.4826 * pct(&diffs, nd, 0.5) / std::f32::consts::SQRT_2 } else { 1.0 };
            out.push((med, sigma.max(1.0)));
        }
    }
    (out, tx)
}

/// A region's pixels, (x, y) (the detector takes no frame 2³² pixels wide or high).
type Region = Vec<(u32, u32)>;

/// The pixels of the region around `(x0, y0)` at or above `level` (4-connected) inside `rect`
/// (`[x0, y0, x1, y1)`, within the frame), at most `limit` of them, into `out` (emptied
/// first, its room kept from region to region): `true` the region, `false` the pixels reached
/// when it grew past the limit (a bright area, not a marker).
#[allow(clippy::too_many_arguments)]
fn flood(
    s: Img,
    width: usize,
    rect: [usize; 4],
    x0: usize,
    y0: usize,
    level: f64,
    limit: usize,
    marks: &mut Marks,
    out: &mut Region,
) -> bool {
    // The image's kind chosen once, not per pixel.
    match s {
        Img::Score(v) => flood_on(|i| v[i], width, rect, x0, y0, level, limit, marks, out),
        Img::White(rgb) => flood_on(|i| white(rgb, i), width, rect, x0, y0, level, limit, marks, out),
        Img::Chroma(rgb, w) => {
            flood_on(|i| chroma(&rgb[3 * i..3 * i + 3], w), width, rect, x0, y0, level, limit, marks, out)
        }
        Img::Luma(rgb) => flood_on(|i| luma(rgb, i), width, rect, x0, y0, level, limit, marks, out),
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn flood_on(
    at: impl Fn(usize) -> u8,
    width: usize,
    rect: [usize; 4],
    x0: usize,
    y0: usize,
    level: f64,
    limit: usize,
    marks: &mut Marks,
    out: &mut Region,
) -> bool {
    marks.now += 1;
    let (now, taken) = (marks.now, marks.taken);
    // A score is an integer: at or above `level` is at or above its ceiling.
    let level = level.ceil().clamp(0.0, 256.0) as u16;
    out.clear();
    out.push((x0 as u32, y0 as u32));
    marks.stamp[y0 * width + x0] = now;
    let mut k = 0;
    // Another marker's region is a barrier: touching markers stay two.
    macro_rules! visit {
        ($nx:expr, $ny:expr) => {{
            let (nx, ny) = ($nx, $ny);
            let i = ny * width + nx;
            let st = marks.stamp[i];
            if st != now && st != taken && at(i) as u16 >= level {
                marks.stamp[i] = now;
                out.push((nx as u32, ny as u32));
            }
        }};
    }
    while k < out.len() {
        let (x, y) = (out[k].0 as usize, out[k].1 as usize);
        k += 1;
        if x > rect[0] {
            visit!(x - 1, y);
        }
        if x + 1 < rect[2] {
            visit!(x + 1, y);
        }
        if y > rect[1] {
            visit!(x, y - 1);
        }
        if y + 1 < rect[3] {
            visit!(x, y + 1);
        }
        if out.len() > limit {
            return false;
        }
    }
    true
}

/// Pixel marks, reused from frame to frame: `stamp == now` is in the region being grown,
/// `stamp == taken` is part of a region already looked at, `stamp == climbed` on a candidate's
/// climb to its peak (by this look, in this frame); any other value is free, so nothing is
/// cleared between frames.
#[derive(Default)]
struct Marks {
    stamp: Vec<u32>,
    now: u32,
    taken: u32,
    climbed: u32,
}

impl Marks {
    /// A new look at a frame of `len` pixels. A look grows fewer regions than the frame has
    /// grid samples, far fewer than the stamps left before they wrap.
    fn begin(&mut self, len: usize) {
        if self.stamp.len() != len || self.now > u32::MAX - (1 << 26) {
            self.stamp.clear();
            self.stamp.resize(len, 0);
            self.now = 0;
        }
        self.climbed = self.now + 1;
        self.taken = self.now + 2;
        self.now += 2;
    }
}

/// The median score on the ring of radii `r0`–`r1` about (`u`, `v`), and its noise (1.4826 ×
/// the median absolute deviation); none where the ring leaves the frame.
fn ring_background(s: Img, width: usize, height: usize, u: f64, v: f64, r0: f64, r1: f64) -> Option<(f64, f64)> {
    let (xa, xb) = ((u - r1).floor() as i64, (u + r1).ceil() as i64);
    let (ya, yb) = ((v - r1).floor() as i64, (v + r1).ceil() as i64);
    if xa < 0 || ya < 0 || xb >= width as i64 || yb >= height as i64 {
        return None;
    }
    let mut ring: Vec<u8> = Vec::with_capacity(64);
    for y in ya..=yb {
        for x in xa..=xb {
            let d2 = (x as f64 - u).powi(2) + (y as f64 - v).powi(2);
            if (r0 * r0..=r1 * r1).contains(&d2) {
                ring.push(s.at(y as usize * width + x as usize));
            }
        }
    }
    ring_median(&mut ring)
}

/// A ring's median and its noise (1.4826 × the median absolute deviation, at least 0.5); none
/// for fewer than 8 values.
fn ring_median(ring: &mut [u8]) -> Option<(f64, f64)> {
    if ring.len() < 8 {
        return None;
    }
    let mid = ring.len() / 2;
    let bg = *ring.select_nth_unstable(mid).1;
    for q in ring.iter_mut() {
        *q = q.abs_diff(bg);
    }
    let dev = *ring.select_nth_unstable(mid).1;
    Some((bg as f64, (1.4826 * dev as f64).max(0.5)))
}

/// Area, centroid and the second moments' axes of a pixel region.
fn shape(region: &[(u32, u32)]) -> (f64, f64, f64, f64, f64) {
    let n = region.len() as f64;
    let (mu, mv) =
        (region.iter().map(|p| p.0 as f64).sum::<f64>() / n, region.iter().map(|p| p.1 as f64).sum::<f64>() / n);
    let (mut cuu, mut cvv, mut cuv) = (1.0 / 12.0, 1.0 / 12.0, 0.0);
    for &(x, y) in region {
        let (du, dv) = (x as f64 - mu, y as f64 - mv);
        cuu += du * du / n;
        cvv += dv * dv / n;
        cuv += du * dv / n;
    }
    let tr = cuu + cvv;
    let disc = ((cuu - cvv).powi(2) / 4.0 + cuv * cuv).sqrt();
    (n, mu, mv, tr / 2.0 + disc, (tr / 2.0 - disc).max(1e-9))
}

/// Finds markers, keeping its scratch (the grids, the pixel marks) from frame to frame.
#[derive(Default)]
pub struct Detector {
    grids: Vec<Vec<u8>>,
    bounds: Vec<Bounds>,
    /// Per tile, whether candidates are looked for there, and whether its background is
    /// measured (a look within areas).
    scan: Vec<bool>,
    near: Vec<bool>,
    marks: Marks,
    /// Room for the regions a look grows.
    regions: (Region, Region),
}

impl Detector {
    pub fn new() -> Detector {
        Detector::default()
    }

    /// Each look's markers in an RGB frame (`width × height × 3` bytes), in the looks' order,
    /// brightest first: every look scored in one pass over the frame, white markers refined on
    /// the frame's luma (full resolution in a 4:2:0 video, where the chroma a score mixes in is
    /// at half), coloured ones on their score. Nothing for a frame of the wrong size.
    pub fn detect_rgb(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        looks: &[DetectOptions],
    ) -> Vec<Vec<Detection>> {
        self.detect_rgb_within(rgb, width, height, looks, None)
    }

    /// [`Detector::detect_rgb`], candidates looked for only in the tiles that the rectangles
    /// `within` (`[u0, v0, u1, v1]`, pixels) touch, or everywhere (`None`). What is found
    /// there is what a whole look finds there: the background of those tiles and of the tiles
    /// around them is measured as a whole look measures it, and a region grows past the tiles
    /// as far as it reaches (a peak more than a tile from every scanned one, a bright area's
    /// slope, is passed over).
    pub fn detect_rgb_within(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        looks: &[DetectOptions],
        within: Option<&[[f64; 4]]>,
    ) -> Vec<Vec<Detection>> {
        let too_big = width > u32::MAX as usize || height > u32::MAX as usize;
        if width < 3
            || height < 3
            || too_big
            || width.checked_mul(height).and_then(|n| n.checked_mul(3)) != Some(rgb.len())
        {
            return vec![Vec::new(); looks.len()];
        }
        let scores: Vec<Score> = looks.iter().map(|o| Score::of(o.colour)).collect();
        self.grids.resize_with(looks.len(), Vec::new);
        let scan = within.map(|areas| {
            let (tx, ty) = (width.div_ceil(TILE), height.div_ceil(TILE));
            self.scan.clear();
            self.scan.resize(tx * ty, false);
            self.near.clear();
            self.near.resize(tx * ty, false);
            let fill = |m: &mut Vec<bool>, [x0, y0, x1, y1]: [usize; 4]| {
                for j in y0..y1.min(ty) {
                    m[j * tx + x0..j * tx + x1.min(tx)].iter_mut().for_each(|t| *t = true);
                }
            };
            for a in areas {
                let tile = |p: f64| (p.max(0.0) as usize) / TILE;
                let [x0, y0, x1, y1] = [tile(a[0]), tile(a[1]), tile(a[2]) + 1, tile(a[3]) + 1];
                if x0 >= tx || y0 >= ty || x1 <= x0 || y1 <= y0 {
                    continue;
                }
                fill(&mut self.scan, [x0, y0, x1, y1]);
                // Their neighbours' backgrounds too: a candidate's climb can end there.
                fill(&mut self.near, [x0.saturating_sub(1), y0.saturating_sub(1), x1 + 1, y1 + 1]);
            }
            (&self.scan[..], &self.near[..])
        });
        let gw = grids(rgb, width, height, &scores, scan, &mut self.grids, &mut self.bounds);
        let mut out = Vec::with_capacity(looks.len());
        for ((o, score), g) in looks.iter().zip(&scores).zip(&self.grids) {
            let (fine, o) = match (*score, o.colour) {
                // At least half the colour's own score: a skin or a wooden floor is warm too,
                // but far less saturated than an orange ball.
                (Score::Chroma(w), MarkerColour::Rgb(c)) => {
                    let own = chroma(&c, w) as f64;
                    (Img::Chroma(rgb, w), DetectOptions { min_contrast: o.min_contrast.max(0.5 * own), ..*o })
                }
                _ => (Img::Luma(rgb), *o),
            };
            let scan = Scan::Rgb { rgb, score: *score, bounds: &self.bounds, near: scan.map(|(_, near)| near) };
            out.push(detect_with(
                g,
                gw,
                scan,
                score.img(rgb),
                fine,
                width,
                height,
                &o,
                &mut self.marks,
                &mut self.regions,
            ));
        }
        out
    }

    /// The markers in one frame's score image (`width × height`), brightest first.
    pub fn detect_score(&mut self, s: &[u8], width: usize, height: usize, o: &DetectOptions) -> Vec<Detection> {
        let too_big = width > u32::MAX as usize || height > u32::MAX as usize;
        if width < 3 || height < 3 || too_big || width.checked_mul(height) != Some(s.len()) {
            return Vec::new();
        }
        self.grids.resize_with(1, Vec::new);
        let gw = grid(s, width, height, &mut self.grids[0]);
        detect_with(
            &self.grids[0],
            gw,
            Scan::Grid,
            Img::Score(s),
            Img::Score(s),
            width,
            height,
            o,
            &mut self.marks,
            &mut self.regions,
        )
    }
}

/// The markers of one look in an RGB frame (see [`Detector::detect_rgb`]).
pub fn detect_frame(rgb: &[u8], width: usize, height: usize, o: &DetectOptions) -> Vec<Detection> {
    Detector::new().detect_rgb(rgb, width, height, std::slice::from_ref(o)).pop().unwrap_or_default()
}

/// The markers in one frame's score image (`width × height`), brightest first.
pub fn detect(s: &[u8], width: usize, height: usize, o: &DetectOptions) -> Vec<Detection> {
    Detector::new().detect_score(s, width, height, o)
}

/// Where a look's candidates are read.
#[derive(Clone, Copy)]
enum Scan<'a> {
    /// A score image's grid, every row filled.
    Grid,
    /// An RGB frame's: the grid's rows of the tiles' statistics filled, the rest scored in the
    /// tiles whose channels' bounds let a score pass the tile's threshold.
    Rgb { rgb: &'a [u8], score: Score, bounds: &'a [Bounds], near: Option<&'a [bool]> },
}

/// Found on the grid `g` (`gw` wide, as `scan` says) of `s`, refined on `fine` (both
/// `width × height`).
#[allow(clippy::too_many_arguments)]
fn detect_with(
    g: &[u8],
    gw: usize,
    scan: Scan,
    s: Img,
    fine: Img,
    width: usize,
    height: usize,
    o: &DetectOptions,
    marks: &mut Marks,
    regions: &mut (Region, Region),
) -> Vec<Detection> {
    let near = match scan {
        Scan::Rgb { near, .. } => near,
        Scan::Grid => None,
    };
    let (tiles, tx) = tile_background(g, gw, width, height, near);
    let thresholds: Vec<u8> = tiles
        .iter()
        .map(|(m, sd)| (m + (o.min_contrast as f32).max(6.0 * sd)).floor().clamp(0.0, 255.0) as u8)
        .collect();
    // Candidates on the grid (a marker of radius √2 px or more covers one of its pixels), each
    // climbed to its peak at full resolution. A tile (of a frame) or a tile's stretch of a row
    // (of a score image) that nothing in it can pass the threshold, nearly all of them, is
    // passed over at once.
    let mut peaks: Vec<(u8, usize, usize)> = Vec::new();
    marks.begin(width * height);
    let half = TILE / 2;
    let mut scored = vec![0u8; half];
    for (gy, row) in g.chunks(gw).enumerate() {
        let y = 2 * gy;
        if y == 0 || y + 1 >= height {
            continue;
        }
        let tile_row = (y / TILE) * tx;
        for (i, seg) in row.chunks(half).enumerate() {
            let t = thresholds[tile_row + i];
            if t == 255 {
                continue;
            }
            let seg = match scan {
                Scan::Grid => {
                    if seg.iter().copied().max().unwrap_or(0) <= t {
                        continue;
                    }
                    seg
                }
                Scan::Rgb { rgb, score, bounds, .. } => {
                    if score.bound(bounds[tile_row + i]) <= t {
                        continue;
                    }
                    if gy % STATS_EVERY == 0 {
                        seg
                    } else {
                        let (x0, x1) = (i * TILE, ((i + 1) * TILE).min(width));
                        score.row(&rgb[3 * (y * width + x0)..3 * (y * width + x1)], &mut scored);
                        &scored[..seg.len()]
                    }
                }
            };
            for (k, &v) in seg.iter().enumerate() {
                let x = 2 * (i * half + k);
                if x == 0 || x + 1 >= width || v <= t {
                    continue;
                }
                // Only the row's local maxima on the grid, where a brighter neighbour is on
                // the same rise (the pixel between at least as bright): an isolated marker's
                // brightest grid sample is one, and a small marker beside a brighter one keeps
                // its own.
                let row = y * width;
                let rises = |n: Option<&u8>, between: usize| n.is_some_and(|&n| n > v) && s.at(row + between) >= v;
                if rises(seg.get(k.wrapping_sub(1)), x - 1) || rises(seg.get(k + 1), x + 1) {
                    continue;
                }
                // Every pixel a climb passes is stamped: a later climb reaching one would go
                // on the same way to the same peak, so it stops there.
                let (mut px, mut py) = (x, y);
                let new_peak = loop {
                    let here = py * width + px;
                    if marks.stamp[here] == marks.climbed {
                        break false;
                    }
                    marks.stamp[here] = marks.climbed;
                    let mut best = (s.at(here), px, py);
                    for (dx, dy) in [(0, 0), (1, 0), (2, 0), (0, 1), (2, 1), (0, 2), (1, 2), (2, 2)] {
                        let (qx, qy) = (px + dx, py + dy);
                        if qx < 1 || qy < 1 || qx > width || qy > height {
                            continue;
                        }
                        let (qx, qy) = (qx - 1, qy - 1);
                        let q = s.at(qy * width + qx);
                        if q > best.0 {
                            best = (q, qx, qy);
                        }
                    }
                    if (best.1, best.2) == (px, py) {
                        break true;
                    }
                    (px, py) = (best.1, best.2);
                };
                if new_peak && px >= 1 && py >= 1 && px < width - 1 && py < height - 1 {
                    peaks.push((s.at(py * width + px), px, py));
                }
            }
        }
    }
    peaks.sort_by(|a, b| b.0.cmp(&a.0).then(a.2.cmp(&b.2)).then(a.1.cmp(&b.1)));
    let pi = std::f64::consts::PI;
    let (amin, amax) = ((pi * o.min_radius_px.powi(2) * 0.4).max(3.0), pi * o.max_radius_px.powi(2) * 1.5);
    let limit = amax.ceil() as usize;
    let frame = [0, 0, width, height];
    let mut out = Vec::new();
    let (first, region) = regions;
    for (peak, x, y) in peaks {
        if marks.stamp[y * width + x] == marks.taken {
            continue;
        }
        let mark = |marks: &mut Marks, r: &[(u32, u32)]| {
            for &(a, b) in r {
                marks.stamp[b as usize * width + a as usize] = marks.taken;
            }
        };
        let tile = (y / TILE) * tx + x / TILE;
        if near.is_some_and(|m| !m[tile]) {
            // A climb over a tile from every scanned one: a bright area's slope, no marker's.
            continue;
        }
        let tile_bg = tiles[tile].0 as f64;
        // The half-maximum region between the tile's level and the peak, then again between
        // the ring just outside it and the peak: round for a disk over any background.
        let level = (tile_bg + peak as f64) / 2.0;
        if !flood(s, width, frame, x, y, level, limit, marks, first) {
            // A bright area: none of its peaks is a marker's.
            mark(marks, first);
            continue;
        }
        let (n, mu, mv, _, _) = shape(first);
        let r = (n / pi).sqrt();
        let Some((bg, _)) = ring_background(s, width, height, mu, mv, r + 1.5, r + 3.5) else { continue };
        if (peak as f64) - bg < o.min_contrast {
            mark(marks, first);
            continue;
        }
        if !flood(s, width, frame, x, y, (bg + peak as f64) / 2.0, limit, marks, region) {
            mark(marks, region);
            continue;
        }
        mark(marks, region);
        let (area, mu, mv, l1, l2) = shape(region);
        if area < amin || area > amax {
            continue;
        }
        let roundness = (l2 / l1).sqrt();
        let fill = area / (pi * 4.0 * (l1 * l2).sqrt());
        if roundness < o.min_roundness || !(0.7..=1.3).contains(&fill) {
            continue;
        }
        if let Some(d) = refine_on(fine, width, height, mu, mv, (area / pi).sqrt(), roundness) {
            if d.contrast >= o.min_contrast {
                out.push(match o.refinement {
                    Refinement::Centroid => d,
                    Refinement::Gaussian => fit_gaussian(fine, width, height, d).unwrap_or(d),
                });
            }
        }
    }
    out
}

/// The share of the marker's contrast below which pixels do not count in the centroid.
const LEVEL: f64 = 0.3;

/// The refined centre of a marker near (`u0`, `v0`) of about radius `r` (see the module's
/// step 4); none where the window leaves the frame or holds no signal.
fn refine_on(s: Img, width: usize, height: usize, u0: f64, v0: f64, r: f64, roundness: f64) -> Option<Detection> {
    let win = r + 2.0;
    let (ring0, ring1) = (win + 1.0, win + 3.0);
    let (mut u, mut v) = (u0, v0);
    let (inner2, outer2) = ((win - 0.5).max(0.0).powi(2), (win + 0.5).powi(2));
    let mut inside: Vec<(f64, f64, f64, f64)> = Vec::new();
    let mut ring: Vec<u8> = Vec::with_capacity(256);
    const PASSES: usize = 50;
    for pass in 0..PASSES {
        let (xa, xb) = ((u - ring1).floor() as i64, (u + ring1).ceil() as i64);
        let (ya, yb) = ((v - ring1).floor() as i64, (v + ring1).ceil() as i64);
        if xa < 0 || ya < 0 || xb >= width as i64 || yb >= height as i64 {
            return None;
        }
        // One pass over the box: the ring's values (its background, as `ring_background`
        // takes it) and the window's, by their cover.
        inside.clear();
        ring.clear();
        for y in ya..=yb {
            for x in xa..=xb {
                let (du, dv) = (x as f64 - u, y as f64 - v);
                let d2 = du * du + dv * dv;
                let at = || s.at(y as usize * width + x as usize);
                if (ring0 * ring0..=ring1 * ring1).contains(&d2) {
                    ring.push(at());
                }
                // Whole inside `win − ½`, none outside `win + ½`, the edge by its distance.
                let cover = if d2 <= inner2 {
                    1.0
                } else if d2 >= outer2 {
                    continue;
                } else {
                    (win + 0.5 - d2.sqrt()).clamp(0.0, 1.0)
                };
                if cover <= 0.0 {
                    continue;
                }
                inside.push((x as f64, y as f64, at() as f64, cover));
            }
        }
        let (bg, noise) = ring_median(&mut ring)?;
        let mut peak = 0.0f64;
        for p in inside.iter_mut() {
            // The value above the background, by its cover.
            let q = p.2 - bg;
            peak = peak.max(q);
            p.2 = q * p.3;
        }
        // Only what rises above a share of the contrast counts: a two-toned background (a
        // marker where a sleeve meets the skin) stays below it.
        let floor = LEVEL * peak;
        let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
        for &(x, y, q, _) in &inside {
            let w = (q - floor).max(0.0);
            sw += w;
            su += w * x;
            sv += w * y;
        }
        if sw <= 0.0 {
            return None;
        }
        let (nu, nv) = (su / sw, sv / sw);
        let moved = (nu - u).hypot(nv - v);
        u = nu;
        v = nv;
        // The uncertainty of the last pass only (the one returned).
        if moved < 1e-5 || pass + 1 == PASSES {
            let spread: f64 = inside
                .iter()
                .filter(|p| p.2 > floor)
                .map(|(x, y, _, _)| ((x - nu).powi(2) + (y - nv).powi(2)) / 2.0)
                .sum();
            let sigma = noise * spread.sqrt() / sw;
            let quality = roundness.clamp(0.0, 1.0) / (1.0 + sigma / 0.2);
            return Some(Detection { u, v, radius_px: r, contrast: peak, sigma_px: sigma, roundness, quality });
        }
    }
    None
}

/// The centre of a round Gaussian on a flat background fitted to the pixels near a refined
/// marker `d` (see [`Refinement::Gaussian`]); none where the window leaves the frame or the fit
/// does not settle inside it.
fn fit_gaussian(s: Img, width: usize, height: usize, d: Detection) -> Option<Detection> {
    let r = d.radius_px + 2.5;
    let (xa, xb) = ((d.u - r).floor() as i64, (d.u + r).ceil() as i64);
    let (ya, yb) = ((d.v - r).floor() as i64, (d.v + r).ceil() as i64);
    if xa < 0 || ya < 0 || xb >= width as i64 || yb >= height as i64 {
        return None;
    }
    let mut px: Vec<(f64, f64, f64)> = Vec::new();
    for y in ya..=yb {
        for x in xa..=xb {
            if (x as f64 - d.u).hypot(y as f64 - d.v) <= r {
                px.push((x as f64, y as f64, s.at(y as usize * width + x as usize) as f64));
            }
        }
    }
    // [background, height, u, v, width σ], started from the centroid's.
    let lowest = px.iter().map(|p| p.2).fold(f64::INFINITY, f64::min);
    let mut p = [lowest, d.contrast, d.u, d.v, (d.radius_px / 1.6).max(0.6)];
    let cost_of = |p: &[f64; 5]| -> f64 {
        px.iter()
            .map(|&(x, y, z)| {
                let g = (-((x - p[2]).powi(2) + (y - p[3]).powi(2)) / (2.0 * p[4] * p[4])).exp();
                (p[0] + p[1] * g - z).powi(2)
            })
            .sum()
    };
    let mut cost = cost_of(&p);
    let mut lambda = 1e-3;
    for _ in 0..100 {
        let mut jtj = [[0.0; 5]; 5];
        let mut jtr = [0.0; 5];
        for &(x, y, z) in &px {
            let (dx, dy) = (x - p[2], y - p[3]);
            let s2 = p[4] * p[4];
            let g = (-(dx * dx + dy * dy) / (2.0 * s2)).exp();
            let res = p[0] + p[1] * g - z;
            let j = [1.0, g, p[1] * g * dx / s2, p[1] * g * dy / s2, p[1] * g * (dx * dx + dy * dy) / (s2 * p[4])];
            for a in 0..5 {
                jtr[a] += j[a] * res;
                for b in 0..5 {
                    jtj[a][b] += j[a] * j[b];
                }
            }
        }
        let mut a = jtj;
        for (k, row) in a.iter_mut().enumerate() {
            row[k] += lambda * jtj[k][k].max(1e-12);
        }
        let step = solve5(a, jtr.map(|v| -v))?;
        let trial: [f64; 5] = std::array::from_fn(|k| p[k] + step[k]);
        let c = cost_of(&trial);
        if c.is_finite() && c <= cost && trial[4] > 0.1 {
            let moved = step[2].hypot(step[3]);
            p = trial;
            cost = c;
            lambda = (lambda / 3.0).max(1e-9);
            if moved < 1e-6 {
                break;
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e9 {
                break;
            }
        }
    }
    ((p[2] - d.u).hypot(p[3] - d.v) < d.radius_px).then_some(Detection { u: p[2], v: p[3], ..d })
}

/// `a x = b` for a 5 × 5 system, by elimination with partial pivoting; none when singular.
fn solve5(mut a: [[f64; 5]; 5], mut b: [f64; 5]) -> Option<[f64; 5]> {
    for c in 0..5 {
        let piv = (c..5).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[piv][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, piv);
        b.swap(c, piv);
        for r in c + 1..5 {
            let f = a[r][c] / a[c][c];
            for k in c..5 {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 5];
    for r in (0..5).rev() {
        x[r] = (b[r] - (r + 1..5).map(|k| a[r][k] * x[k]).sum::<f64>()) / a[r][r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disk of radius `r` at (`cu`, `cv`) over a flat background, each pixel's value its
    /// covered fraction (16 × 16 supersamples) between `bg` and `fg`.
    fn disk(w: usize, h: usize, cu: f64, cv: f64, r: f64, bg: f64, fg: f64) -> Vec<u8> {
        let mut s = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut c = 0;
                for j in 0..16 {
                    for i in 0..16 {
                        let (du, dv) = (
                            x as f64 - 0.5 + (i as f64 + 0.5) / 16.0 - cu,
                            y as f64 - 0.5 + (j as f64 + 0.5) / 16.0 - cv,
                        );
                        if du * du + dv * dv <= r * r {
                            c += 1;
                        }
                    }
                }
                let a = c as f64 / 256.0;
                s[y * w + x] = (bg + a * (fg - bg)).round() as u8;
            }
        }
        s
    }

    /// A noiseless anti-aliased disk: the centre to 0.02 px (the supersampling's 1/16 px steps
    /// and the 8-bit rounding of edge pixels limit it).
    #[test]
    fn a_disk_is_found_at_its_centre() {
        for (cu, cv, r) in [(40.3, 31.7, 4.0), (20.55, 22.05, 3.0), (50.0, 40.0, 7.5)] {
            let s = disk(96, 80, cu, cv, r, 60.0, 230.0);
            let d = detect(&s, 96, 80, &DetectOptions::default());
            assert_eq!(d.len(), 1, "{d:?}");
            assert!((d[0].u - cu).abs() < 0.02 && (d[0].v - cv).abs() < 0.02, "{:?} vs {cu},{cv}", d[0]);
            assert!((d[0].radius_px - r).abs() < 0.6, "{:?}", d[0]);
        }
    }

    /// An RGB frame of odd width (its rows end in half a pair of grid pixels): the white disk
    /// is found at its centre to the same 0.02 px as in the frame one column narrower.
    #[test]
    fn an_odd_width_frame_finds_what_an_even_one_does() {
        let mut found = Vec::new();
        for w in [96, 97] {
            let s = disk(w, 60, 84.4, 30.2, 3.0, 60.0, 230.0);
            let rgb: Vec<u8> = s.iter().flat_map(|&v| [v, v, v]).collect();
            let d = detect_frame(&rgb, w, 60, &DetectOptions::default());
            assert_eq!(d.len(), 1, "width {w}: {d:?}");
            assert!((d[0].u - 84.4).abs() < 0.02 && (d[0].v - 30.2).abs() < 0.02, "width {w}: {:?}", d[0]);
            found.push(d[0]);
        }
        assert_eq!(found[0], found[1]);
    }

    /// The Gaussian fit on the same noiseless disks: a round model of a round spot, centred
    /// where the disk is to the same 0.02 px (the model's shape differs from a disk's, but
    /// symmetrically, which leaves the centre).
    #[test]
    fn a_gaussian_fit_centres_a_disk_too() {
        let o = DetectOptions { refinement: Refinement::Gaussian, ..Default::default() };
        for (cu, cv, r) in [(40.3, 31.7, 4.0), (20.55, 22.05, 3.0), (50.0, 40.0, 7.5)] {
            let s = disk(96, 80, cu, cv, r, 60.0, 230.0);
            let d = detect(&s, 96, 80, &o);
            assert_eq!(d.len(), 1, "{d:?}");
            assert!((d[0].u - cu).abs() < 0.02 && (d[0].v - cv).abs() < 0.02, "{:?} vs {cu},{cv}", d[0]);
            // Off the pixel grid the two estimates differ in the last digits: the fit ran.
            let c = detect(&s, 96, 80, &DetectOptions::default());
            if cu.fract() != 0.0 {
                assert_ne!((d[0].u, d[0].v), (c[0].u, c[0].v), "the fit moved nothing: it did not run");
            }
        }
    }

    #[test]
    fn elongated_and_tiny_blobs_are_not_markers() {
        let mut s = vec![50u8; 80 * 60];
        for x in 10..40 {
            for y in 20..23 {
                s[y * 80 + x] = 240;
            }
        }
        s[50 * 80 + 60] = 250;
        assert!(detect(&s, 80, 60, &DetectOptions::default()).is_empty());
    }

    #[test]
    fn colours_parse() {
        assert_eq!("white".parse::<MarkerColour>(), Ok(MarkerColour::White));
        assert_eq!("#ff7f0e".parse::<MarkerColour>(), Ok(MarkerColour::Rgb([255, 127, 14])));
        assert_eq!("255, 127, 14".parse::<MarkerColour>(), Ok(MarkerColour::Rgb([255, 127, 14])));
        assert!("#808080".parse::<MarkerColour>().is_err());
        assert!("#12345".parse::<MarkerColour>().is_err());
    }
}
