//! Round markers found in a frame and refined to a fraction of a pixel.
//!
//! 1. **A score per pixel**, linear in how much of the pixel the marker covers: for white
//!    markers the smallest of R, G and B (a white marker is bright in every channel; a coloured
//!    ball, skin or a red shirt is not); for a coloured marker or the ball, the pixel's chroma
//!    along the colour's (`dot(p − mean(p), c − mean(c)) / |c − mean(c)|`, zero for any grey),
//!    a coloured marker at least half as saturated as its colour.
//! 2. **Local background**: the frame in tiles of 64 × 64 pixels, each tile's median score and
//!    its noise (σ from neighbouring pixels' differences, which edges hardly move); a pixel is
//!    a candidate where its score exceeds the tile's median by `max(min_contrast, 6 σ)`.
//! 3. **Regions at half maximum**: from each candidate peak (brightest first), the pixels at or
//!    above halfway between the background and the peak (4-connected), first with the tile's
//!    level, then with the median of a ring just outside that region: round for a marker over
//!    any background, a bright skin or a dark shirt alike. Kept when its area is that of a disk
//!    between the radius limits, its second moments are round (the axes' ratio at least
//!    `min_roundness`) and it fills the ellipse those moments describe.
//! 4. **Sub-pixel refinement**: the intensity-weighted centroid of the score less the local
//!    background (the median of a ring just outside the marker), inside a circular window a
//!    little wider than the marker whose edge pixels count by the fraction inside it,
//!    re-centred on the result until it moves less than 1e-5 px (at most 50 times).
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
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            colour: MarkerColour::White,
            min_radius_px: 1.5,
            max_radius_px: 25.0,
            min_contrast: 40.0,
            min_roundness: 0.6,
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
    fn len(&self) -> usize {
        match self {
            Img::Score(s) => s.len(),
            Img::White(rgb) | Img::Chroma(rgb, _) | Img::Luma(rgb) => rgb.len() / 3,
        }
    }

    #[inline(always)]
    fn at(&self, i: usize) -> u8 {
        match *self {
            Img::Score(s) => s[i],
            Img::White(rgb) => rgb[3 * i].min(rgb[3 * i + 1]).min(rgb[3 * i + 2]),
            Img::Chroma(rgb, w) => chroma(&rgb[3 * i..3 * i + 3], w),
            Img::Luma(rgb) => {
                let p = &rgb[3 * i..3 * i + 3];
                ((77 * p[0] as u32 + 150 * p[1] as u32 + 29 * p[2] as u32 + 128) >> 8) as u8
            }
        }
    }
}

/// A colour's chroma weights, fixed point (× 1024, on 3 × (p − mean(p)), scaled by 1.2 so the
/// colour itself scores about its chroma).
fn chroma_weights(c: [u8; 3]) -> [i32; 3] {
    let mean = (c[0] as f64 + c[1] as f64 + c[2] as f64) / 3.0;
    let d = [c[0] as f64 - mean, c[1] as f64 - mean, c[2] as f64 - mean];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-6);
    std::array::from_fn(|k| (1.2 * 1024.0 * d[k] / n / 3.0).round() as i32)
}

#[inline(always)]
fn chroma(p: &[u8], w: [i32; 3]) -> u8 {
    let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
    let sum = r + g + b;
    ((w[0] * (3 * r - sum) + w[1] * (3 * g - sum) + w[2] * (3 * b - sum)) >> 10).clamp(0, 255) as u8
}

/// Every other pixel of every other row: the grid the tiles' statistics and the candidates
/// come from, `(width + 1) / 2` wide.
fn grid(s: Img, width: usize, height: usize) -> (Vec<u8>, usize) {
    let gw = width.div_ceil(2);
    let mut g = Vec::with_capacity(gw * height.div_ceil(2));
    for y in (0..height).step_by(2) {
        for x in (0..width).step_by(2) {
            g.push(s.at(y * width + x));
        }
    }
    (g, gw)
}

/// Per tile, from the grid: the median score, and the noise's σ from neighbouring samples'
/// differences (1.4826 × their median absolute value / √2: edges and a two-toned tile do not
/// inflate it).
fn tile_background(g: &[u8], gw: usize, width: usize, height: usize) -> (Vec<(f32, f32)>, usize) {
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
            let mut hist = [0u32; 256];
            let mut diffs = [0u32; 256];
            let (x0, x1) = (i * half, ((i + 1) * half).min(gw));
            let (y0, y1) = (j * half, ((j + 1) * half).min(gh));
            let (mut n, mut nd) = (0u32, 0u32);
            for y in y0..y1 {
                let row = &g[y * gw + x0..y * gw + x1];
                for &v in row {
                    hist[v as usize] += 1;
                }
                for w in row.windows(2) {
                    diffs[w[0].abs_diff(w[1]) as usize] += 1;
                }
                n += row.len() as u32;
                nd += row.len().saturating_sub(1) as u32;
            }
            let med = pct(&hist, n.max(1), 0.5);
            let sigma = if nd > 0 { 1.4826 * pct(&diffs, nd, 0.5) / std::f32::consts::SQRT_2 } else { 1.0 };
            out.push((med, sigma.max(1.0)));
        }
    }
    (out, tx)
}

/// The pixels of the region around `(x0, y0)` at or above `level` (4-connected), at most
/// `limit` of them: `Ok` the region, `Err` the pixels reached when it grew past the limit (a
/// bright area, not a marker).
fn flood(
    s: Img,
    width: usize,
    height: usize,
    x0: usize,
    y0: usize,
    level: f64,
    limit: usize,
    marks: &mut Marks,
) -> Result<Vec<(usize, usize)>, Vec<(usize, usize)>> {
    marks.now += 1;
    let now = marks.now;
    let mut out = vec![(x0, y0)];
    marks.stamp[y0 * width + x0] = now;
    let mut k = 0;
    while k < out.len() {
        let (x, y) = out[k];
        k += 1;
        let neighbours = [
            (x > 0).then(|| (x - 1, y)),
            (x + 1 < width).then(|| (x + 1, y)),
            (y > 0).then(|| (x, y - 1)),
            (y + 1 < height).then(|| (x, y + 1)),
        ];
        for (nx, ny) in neighbours.into_iter().flatten() {
            let i = ny * width + nx;
            // Another marker's region is a barrier: touching markers stay two.
            if marks.stamp[i] != now && marks.stamp[i] != TAKEN && s.at(i) as f64 >= level {
                marks.stamp[i] = now;
                out.push((nx, ny));
            }
        }
        if out.len() > limit {
            return Err(out);
        }
    }
    Ok(out)
}

/// A frame's pixel marks: `stamp == now` is in the region being grown, `stamp == TAKEN` is
/// part of a region already looked at.
struct Marks {
    stamp: Vec<u32>,
    now: u32,
}

const TAKEN: u32 = u32::MAX;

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
            let d = (x as f64 - u).hypot(y as f64 - v);
            if (r0..=r1).contains(&d) {
                ring.push(s.at(y as usize * width + x as usize));
            }
        }
    }
    if ring.len() < 8 {
        return None;
    }
    ring.sort_unstable();
    let bg = ring[ring.len() / 2] as f64;
    let mut dev: Vec<f64> = ring.iter().map(|&q| (q as f64 - bg).abs()).collect();
    dev.sort_by(f64::total_cmp);
    Some((bg, (1.4826 * dev[dev.len() / 2]).max(0.5)))
}

/// Area, centroid and the second moments' axes of a pixel region.
fn shape(region: &[(usize, usize)]) -> (f64, f64, f64, f64, f64) {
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

/// The markers in an RGB frame (`width × height × 3` bytes), scored where looked at: white
/// markers refined on the frame's luma (full resolution in a 4:2:0 video, where the chroma a
/// score mixes in is at half), coloured ones on their score.
pub fn detect_frame(rgb: &[u8], width: usize, height: usize, o: &DetectOptions) -> Vec<Detection> {
    match o.colour {
        MarkerColour::White => detect_with(Img::White(rgb), Img::Luma(rgb), width, height, o),
        MarkerColour::Rgb(c) => {
            let w = chroma_weights(c);
            // At least half the colour's own score: a skin or a wooden floor is warm too, but
            // far less saturated than an orange ball.
            let own = chroma(&c, w) as f64;
            let o = DetectOptions { min_contrast: o.min_contrast.max(0.5 * own), ..*o };
            detect_with(Img::Chroma(rgb, w), Img::Chroma(rgb, w), width, height, &o)
        }
    }
}

/// The markers in one frame's score image (`width × height`), brightest first.
pub fn detect(s: &[u8], width: usize, height: usize, o: &DetectOptions) -> Vec<Detection> {
    detect_with(Img::Score(s), Img::Score(s), width, height, o)
}

/// Found in `s`, refined on `fine` (both `width × height`).
fn detect_with(s: Img, fine: Img, width: usize, height: usize, o: &DetectOptions) -> Vec<Detection> {
    if width < 3 || height < 3 || s.len() != width * height || fine.len() != s.len() {
        return Vec::new();
    }
    let (g, gw) = grid(s, width, height);
    let (tiles, tx) = tile_background(&g, gw, width, height);
    let thresholds: Vec<u16> = tiles
        .iter()
        .map(|(m, sd)| (m + (o.min_contrast as f32).max(6.0 * sd)).floor().clamp(0.0, 256.0) as u16)
        .collect();
    // Candidates on the grid (a marker of radius √2 px or more covers one of its pixels), each
    // climbed to its peak at full resolution.
    let mut peaks: Vec<(u8, usize, usize)> = Vec::new();
    let mut climbed = std::collections::HashSet::new();
    for (gy, row) in g.chunks(gw).enumerate() {
        let y = 2 * gy;
        if y == 0 || y + 1 >= height {
            continue;
        }
        let tile_row = (y / TILE) * tx;
        for (gx, &v) in row.iter().enumerate() {
            let x = 2 * gx;
            if x == 0 || x + 1 >= width {
                continue;
            }
            let t = thresholds[tile_row + x / TILE];
            if t >= 255 || v as u16 <= t {
                continue;
            }
            let (mut px, mut py) = (x, y);
            loop {
                let v = s.at(py * width + px);
                let mut best = (v, px, py);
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
                    break;
                }
                (px, py) = (best.1, best.2);
            }
            if px >= 1 && py >= 1 && px < width - 1 && py < height - 1 && climbed.insert((px, py)) {
                peaks.push((s.at(py * width + px), px, py));
            }
        }
    }
    peaks.sort_by(|a, b| b.0.cmp(&a.0).then(a.2.cmp(&b.2)).then(a.1.cmp(&b.1)));
    let pi = std::f64::consts::PI;
    let (amin, amax) = ((pi * o.min_radius_px.powi(2) * 0.4).max(3.0), pi * o.max_radius_px.powi(2) * 1.5);
    let limit = amax.ceil() as usize;
    let mut marks = Marks { stamp: vec![0; width * height], now: 0 };
    let mut out = Vec::new();
    for (peak, x, y) in peaks {
        if marks.stamp[y * width + x] == TAKEN {
            continue;
        }
        let mark = |marks: &mut Marks, r: &[(usize, usize)]| {
            for &(a, b) in r {
                marks.stamp[b * width + a] = TAKEN;
            }
        };
        let tile_bg = tiles[(y / TILE) * tx + x / TILE].0 as f64;
        // The half-maximum region between the tile's level and the peak, then again between
        // the ring just outside it and the peak: round for a disk over any background.
        let first = match flood(s, width, height, x, y, (tile_bg + peak as f64) / 2.0, limit, &mut marks) {
            Ok(r) => r,
            Err(big) => {
                // A bright area: none of its peaks is a marker's.
                mark(&mut marks, &big);
                continue;
            }
        };
        let (n, mu, mv, _, _) = shape(&first);
        let r = (n / pi).sqrt();
        let Some((bg, _)) = ring_background(s, width, height, mu, mv, r + 1.5, r + 3.5) else { continue };
        if (peak as f64) - bg < o.min_contrast {
            mark(&mut marks, &first);
            continue;
        }
        let region = match flood(s, width, height, x, y, (bg + peak as f64) / 2.0, limit, &mut marks) {
            Ok(r) => r,
            Err(big) => {
                mark(&mut marks, &big);
                continue;
            }
        };
        mark(&mut marks, &region);
        let (area, mu, mv, l1, l2) = shape(&region);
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
                out.push(d);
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
    let mut result = None;
    for _ in 0..50 {
        let (xa, xb) = ((u - ring1).floor() as i64, (u + ring1).ceil() as i64);
        let (ya, yb) = ((v - ring1).floor() as i64, (v + ring1).ceil() as i64);
        if xa < 0 || ya < 0 || xb >= width as i64 || yb >= height as i64 {
            return None;
        }
        let (bg, noise) = ring_background(s, width, height, u, v, ring0, ring1)?;
        let mut inside: Vec<(f64, f64, f64)> = Vec::new();
        let mut peak = 0.0f64;
        for y in ya..=yb {
            for x in xa..=xb {
                let (du, dv) = (x as f64 - u, y as f64 - v);
                let cover = (win + 0.5 - (du * du + dv * dv).sqrt()).clamp(0.0, 1.0);
                if cover <= 0.0 {
                    continue;
                }
                let q = s.at(y as usize * width + x as usize) as f64 - bg;
                peak = peak.max(q);
                inside.push((x as f64, y as f64, q * cover));
            }
        }
        // Only what rises above a share of the contrast counts: a two-toned background (a
        // marker where a sleeve meets the skin) stays below it.
        let floor = LEVEL * peak;
        let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
        for &(x, y, q) in &inside {
            let w = (q - floor).max(0.0);
            sw += w;
            su += w * x;
            sv += w * y;
        }
        if sw <= 0.0 {
            return None;
        }
        let (nu, nv) = (su / sw, sv / sw);
        let spread: f64 =
            inside.iter().filter(|p| p.2 > floor).map(|(x, y, _)| ((x - nu).powi(2) + (y - nv).powi(2)) / 2.0).sum();
        let sigma = noise * spread.sqrt() / sw;
        let moved = (nu - u).hypot(nv - v);
        u = nu;
        v = nv;
        let quality = roundness.clamp(0.0, 1.0) / (1.0 + sigma / 0.2);
        result = Some(Detection { u, v, radius_px: r, contrast: peak, sigma_px: sigma, roundness, quality });
        if moved < 1e-5 {
            break;
        }
    }
    result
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
