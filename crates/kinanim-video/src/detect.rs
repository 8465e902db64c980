//! Round markers found in a frame and refined to a fraction of a pixel.
//!
//! 1. **A score per pixel**, linear in how much of the pixel the marker covers: for white
//!    markers the smallest of R, G and B (a white marker is bright in every channel; a coloured
//!    ball, skin or a red shirt is not); for a coloured marker or the ball, the pixel's chroma
//!    along the colour's (`dot(p − mean(p), c − mean(c)) / |c − mean(c)|`, zero for any grey).
//! 2. **Local background**: the frame in tiles of 64 × 64 pixels, each tile's median score and
//!    its spread (the median minus the 16th percentile, σ of Gaussian noise); a pixel is a
//!    candidate where its score exceeds the tile's median by `max(min_contrast, 6 σ)`.
//! 3. **Connected components** of candidate pixels (8-connected runs, union–find), kept when
//!    their area is that of a disk between the radius limits, their second moments are round
//!    (the axes' ratio at least `min_roundness`) and they fill the ellipse those moments
//!    describe.
//! 4. **Sub-pixel refinement**: the intensity-weighted centroid of the score less the local
//!    background (the median of a ring just outside the marker), inside a circular window a
//!    little wider than the marker whose edge pixels count by the fraction inside it,
//!    re-centred on the result until it moves less than 0.001 px.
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

/// The score image of a frame: one byte per pixel.
pub fn score(rgb: &[u8], colour: MarkerColour) -> Vec<u8> {
    match colour {
        MarkerColour::White => rgb.chunks_exact(3).map(|p| p[0].min(p[1]).min(p[2])).collect(),
        MarkerColour::Rgb(c) => {
            let mean = (c[0] as f32 + c[1] as f32 + c[2] as f32) / 3.0;
            let d = [c[0] as f32 - mean, c[1] as f32 - mean, c[2] as f32 - mean];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-6);
            let w = [d[0] / n, d[1] / n, d[2] / n];
            rgb.chunks_exact(3)
                .map(|p| {
                    let m = (p[0] as f32 + p[1] as f32 + p[2] as f32) / 3.0;
                    let s = w[0] * (p[0] as f32 - m) + w[1] * (p[1] as f32 - m) + w[2] * (p[2] as f32 - m);
                    // Scaled so the colour itself scores about its chroma, clamped to a byte.
                    (s * 1.2).clamp(0.0, 255.0) as u8
                })
                .collect()
        }
    }
}

const TILE: usize = 64;

/// Per tile: the median score and the noise's σ (median − 16th percentile, at least 1).
fn tile_background(s: &[u8], width: usize, height: usize) -> (Vec<(f32, f32)>, usize) {
    let tx = width.div_ceil(TILE);
    let ty = height.div_ceil(TILE);
    let mut out = Vec::with_capacity(tx * ty);
    for j in 0..ty {
        for i in 0..tx {
            let mut hist = [0u32; 256];
            let (x0, x1) = (i * TILE, ((i + 1) * TILE).min(width));
            let (y0, y1) = (j * TILE, ((j + 1) * TILE).min(height));
            for y in y0..y1 {
                for &v in &s[y * width + x0..y * width + x1] {
                    hist[v as usize] += 1;
                }
            }
            let n = ((x1 - x0) * (y1 - y0)) as u32;
            let pct = |q: f64| {
                let want = (q * n as f64).ceil() as u32;
                let mut acc = 0;
                for (k, c) in hist.iter().enumerate() {
                    acc += c;
                    if acc >= want.max(1) {
                        return k as f32;
                    }
                }
                255.0
            };
            let med = pct(0.5);
            out.push((med, (med - pct(0.16)).max(1.0)));
        }
    }
    (out, tx)
}

/// A connected component's sums.
#[derive(Clone, Copy, Default)]
struct Blob {
    area: f64,
    su: f64,
    sv: f64,
    suu: f64,
    svv: f64,
    suv: f64,
    peak: u8,
    bg: f32,
}

fn find(parent: &mut [usize], mut a: usize) -> usize {
    while parent[a] != a {
        parent[a] = parent[parent[a]];
        a = parent[a];
    }
    a
}

/// The markers in one frame's score image (`width × height`), in no particular order.
pub fn detect(s: &[u8], width: usize, height: usize, o: &DetectOptions) -> Vec<Detection> {
    if width == 0 || height == 0 || s.len() != width * height {
        return Vec::new();
    }
    let (tiles, tx) = tile_background(s, width, height);
    // Runs of candidate pixels, row by row: (row, start, end exclusive, component).
    let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    let mut prev: std::ops::Range<usize> = 0..0;
    let thresholds: Vec<f32> = tiles.iter().map(|(m, sd)| m + (o.min_contrast as f32).max(6.0 * sd)).collect();
    for y in 0..height {
        let row = &s[y * width..(y + 1) * width];
        let start_here = runs.len();
        let tile_row = (y / TILE) * tx;
        let mut x = 0;
        while x < width {
            let t = thresholds[tile_row + x / TILE];
            if (row[x] as f32) <= t {
                x += 1;
                continue;
            }
            let x0 = x;
            while x < width && (row[x] as f32) > thresholds[tile_row + x / TILE] {
                x += 1;
            }
            let id = parent.len();
            parent.push(id);
            // 8-connected to the previous row's runs overlapping [x0 − 1, x].
            for r in prev.clone() {
                let (_, a, b, c) = runs[r];
                if a <= x && b + 1 > x0 {
                    let (ra, rb) = (find(&mut parent, c), find(&mut parent, id));
                    if ra != rb {
                        parent[ra.max(rb)] = ra.min(rb);
                    }
                }
            }
            runs.push((y, x0, x, id));
        }
        prev = start_here..runs.len();
    }
    let mut blobs: std::collections::HashMap<usize, Blob> = std::collections::HashMap::new();
    for &(y, a, b, c) in &runs {
        let root = find(&mut parent, c);
        let bl = blobs.entry(root).or_default();
        let tile = tiles[(y / TILE) * tx + a / TILE];
        bl.bg = tile.0;
        for x in a..b {
            let (u, v) = (x as f64, y as f64);
            bl.area += 1.0;
            bl.su += u;
            bl.sv += v;
            bl.suu += u * u;
            bl.svv += v * v;
            bl.suv += u * v;
            bl.peak = bl.peak.max(s[y * width + x]);
        }
    }
    let (amin, amax) =
        (std::f64::consts::PI * o.min_radius_px.powi(2) * 0.5, std::f64::consts::PI * o.max_radius_px.powi(2) * 1.5);
    let mut keys: Vec<usize> = blobs.keys().copied().collect();
    keys.sort_unstable();
    let mut out = Vec::new();
    for k in keys {
        let b = blobs[&k];
        if b.area < amin.max(3.0) || b.area > amax {
            continue;
        }
        let (mu, mv) = (b.su / b.area, b.sv / b.area);
        // Second moments of the pixel mask (+1/12: each pixel is a unit square).
        let cuu = b.suu / b.area - mu * mu + 1.0 / 12.0;
        let cvv = b.svv / b.area - mv * mv + 1.0 / 12.0;
        let cuv = b.suv / b.area - mu * mv;
        let tr = cuu + cvv;
        let disc = ((cuu - cvv).powi(2) / 4.0 + cuv * cuv).sqrt();
        let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(1e-9));
        let roundness = (l2 / l1).sqrt();
        let fill = b.area / (std::f64::consts::PI * 4.0 * (l1 * l2).sqrt());
        if roundness < o.min_roundness || !(0.7..=1.3).contains(&fill) {
            continue;
        }
        let contrast = b.peak as f64 - b.bg as f64;
        if contrast < o.min_contrast {
            continue;
        }
        let r_eq = (b.area / std::f64::consts::PI).sqrt();
        if let Some(d) = refine(s, width, height, mu, mv, r_eq, roundness) {
            if d.contrast >= o.min_contrast * 0.5 {
                out.push(d);
            }
        }
    }
    out
}

/// The refined centre of a marker near (`u0`, `v0`) of about radius `r` (see the module's
/// step 4); none where the window leaves the frame or holds no signal.
pub fn refine(s: &[u8], width: usize, height: usize, u0: f64, v0: f64, r: f64, roundness: f64) -> Option<Detection> {
    let win = r + 2.0;
    let (ring0, ring1) = (win + 1.0, win + 3.0);
    let (mut u, mut v) = (u0, v0);
    let mut result = None;
    for _ in 0..20 {
        let (xa, xb) = ((u - ring1).floor() as i64, (u + ring1).ceil() as i64);
        let (ya, yb) = ((v - ring1).floor() as i64, (v + ring1).ceil() as i64);
        if xa < 0 || ya < 0 || xb >= width as i64 || yb >= height as i64 {
            return None;
        }
        let mut ring: Vec<u8> = Vec::with_capacity(64);
        for y in ya..=yb {
            for x in xa..=xb {
                let d = ((x as f64 - u).powi(2) + (y as f64 - v).powi(2)).sqrt();
                if (ring0..=ring1).contains(&d) {
                    ring.push(s[y as usize * width + x as usize]);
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
        let noise = (1.4826 * dev[dev.len() / 2]).max(0.5);
        let (mut sw, mut su, mut sv, mut peak) = (0.0, 0.0, 0.0, 0.0f64);
        let mut inside: Vec<(f64, f64)> = Vec::new();
        for y in ya..=yb {
            for x in xa..=xb {
                let (du, dv) = (x as f64 - u, y as f64 - v);
                let cover = (win + 0.5 - (du * du + dv * dv).sqrt()).clamp(0.0, 1.0);
                if cover <= 0.0 {
                    continue;
                }
                let w = (s[y as usize * width + x as usize] as f64 - bg).max(0.0) * cover;
                sw += w;
                su += w * x as f64;
                sv += w * y as f64;
                peak = peak.max(s[y as usize * width + x as usize] as f64 - bg);
                inside.push((x as f64, y as f64));
            }
        }
        if sw <= 0.0 {
            return None;
        }
        let (nu, nv) = (su / sw, sv / sw);
        let spread: f64 = inside.iter().map(|(x, y)| ((x - nu).powi(2) + (y - nv).powi(2)) / 2.0).sum();
        let sigma = noise * spread.sqrt() / sw;
        let moved = (nu - u).hypot(nv - v);
        u = nu;
        v = nv;
        let quality = roundness.clamp(0.0, 1.0) / (1.0 + sigma / 0.2);
        result = Some(Detection { u, v, radius_px: r, contrast: peak, sigma_px: sigma, roundness, quality });
        if moved < 1e-3 {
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
