//! Cameras around a thrower, with known truth, for the 3-D tests: written apart from
//! kinanim-camera (its own look-at, projection and lens model), modelling the world — pinhole
//! cameras with 12–16 mm lenses on a 1920 × 1080 sensor of 5 µm pixels, 5–7 m from the volume,
//! radial and tangential distortion as OpenCV states it, a calibration frame of known points,
//! Gaussian pixel noise, a camera that loses a marker for some frames, a camera started late.
//!
//! World axes: x toward the target, y up, z to the thrower's side (right-handed), metres.
//! Pixels: u right, v down, the top-left pixel's centre at (0, 0).

/// One true camera.
#[derive(Clone, Debug)]
pub struct TrueCamera {
    pub name: String,
    pub focal_mm: f64,
    pub pixel_um: f64,
    pub width_px: u32,
    pub height_px: u32,
    pub centre_m: [f64; 3],
    pub look_at_m: [f64; 3],
    /// k1, k2, p1, p2 (OpenCV's).
    pub lens: [f64; 4],
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

impl TrueCamera {
    pub fn focal_px(&self) -> f64 {
        self.focal_mm * 1000.0 / self.pixel_um
    }

    /// The camera's axes in the world (rows: right, down, forward).
    pub fn axes(&self) -> [[f64; 3]; 3] {
        let forward = unit(sub(self.look_at_m, self.centre_m));
        let right = unit(cross(forward, [0.0, 1.0, 0.0]));
        let down = cross(forward, right);
        [right, down, forward]
    }

    /// Where the camera sees a world point, pixels; `None` behind it or off the sensor.
    pub fn see(&self, x: [f64; 3]) -> Option<[f64; 2]> {
        let [r, d, f] = self.axes();
        let rel = sub(x, self.centre_m);
        let (xc, yc, zc) = (dot(rel, r), dot(rel, d), dot(rel, f));
        if zc <= 0.0 {
            return None;
        }
        let (a, b) = (xc / zc, yc / zc);
        let [k1, k2, p1, p2] = self.lens;
        let rr = a * a + b * b;
        let s = 1.0 + k1 * rr + k2 * rr * rr;
        let ad = a * s + 2.0 * p1 * a * b + p2 * (rr + 2.0 * a * a);
        let bd = b * s + p1 * (rr + 2.0 * b * b) + 2.0 * p2 * a * b;
        let fpx = self.focal_px();
        let u = fpx * ad + (f64::from(self.width_px) - 1.0) / 2.0;
        let v = fpx * bd + (f64::from(self.height_px) - 1.0) / 2.0;
        let inside =
            u >= -0.5 && v >= -0.5 && u <= f64::from(self.width_px) - 0.5 && v <= f64::from(self.height_px) - 0.5;
        inside.then_some([u, v])
    }
}

/// Three cameras around the throwing area (volume centre about (0.3, 1.2, 0)): a side camera
/// with a 12 mm lens at 5 m, one in front at the side with 16 mm at 6 m, one behind the other
/// side with 16 mm at 7 m (1.9–2.2 mm of the volume per pixel). `distorted`: each lens distorts as such lenses do (barrel, a little
/// tangential); otherwise every lens is ideal.
pub fn three_cameras(distorted: bool) -> Vec<TrueCamera> {
    let centre = [0.3, 1.2, 0.0];
    let place = |azimuth_deg: f64, distance: f64, height: f64| {
        let a = azimuth_deg.to_radians();
        [centre[0] + distance * a.sin(), height, centre[2] + distance * a.cos()]
    };
    let lens = |l: [f64; 4]| if distorted { l } else { [0.0; 4] };
    let cam = |name: &str, focal_mm: f64, centre_m: [f64; 3], l: [f64; 4]| TrueCamera {
        name: name.into(),
        focal_mm,
        pixel_um: 5.0,
        width_px: 1920,
        height_px: 1080,
        centre_m,
        look_at_m: centre,
        lens: lens(l),
    };
    vec![
        cam("side", 12.0, place(0.0, 5.0, 1.3), [-0.16, 0.09, 0.0008, -0.0005]),
        cam("front", 16.0, place(70.0, 6.0, 1.6), [-0.11, 0.05, -0.0004, 0.0003]),
        cam("back", 16.0, place(-110.0, 7.0, 1.1), [-0.09, 0.04, 0.0002, 0.0006]),
    ]
}

/// [`three_cameras`] and a fourth, above the other side in front, with a 14 mm lens at 6 m.
pub fn four_cameras(distorted: bool) -> Vec<TrueCamera> {
    let mut cams = three_cameras(distorted);
    let mut fourth = cams[1].clone();
    let a = (-40.0f64).to_radians();
    fourth.name = "high".into();
    fourth.focal_mm = 14.0;
    fourth.centre_m = [0.3 + 6.0 * a.sin(), 2.4, 6.0 * a.cos()];
    fourth.lens = if distorted { [-0.1, 0.05, 0.0003, -0.0002] } else { [0.0; 4] };
    cams.push(fourth);
    cams
}

/// Three markers rigidly on a segment from `proximal` to `distal` (a cluster, as on a
/// forearm's shell plate), per frame: along the segment at 40, 60 and 75 % of it, offset across
/// it (toward the lab's +z, the thrower's side, and the third axis) by 6–8 cm.
pub fn cluster(proximal: &[[f64; 3]], distal: &[[f64; 3]]) -> [Vec<[f64; 3]>; 3] {
    let offsets = [(0.40, 0.06, 0.0), (0.60, 0.06, 0.05), (0.75, -0.01, 0.07)];
    std::array::from_fn(|k| {
        let (along, side, third) = offsets[k];
        proximal
            .iter()
            .zip(distal)
            .map(|(p, q)| {
                let d = sub(*q, *p);
                let len = dot(d, d).sqrt();
                let dir = unit(d);
                let z = [0.0, 0.0, 1.0];
                let e = unit(sub(z, dir.map(|c| c * dot(z, dir))));
                let f = cross(dir, e);
                std::array::from_fn(|i| p[i] + along * len * dir[i] + side * e[i] + third * f[i])
            })
            .collect()
    })
}

/// A calibration frame: a lattice 2.4 m long (x), 2.0 m high, 1.6 m deep (z), 7 × 6 × 5 points,
/// around the volume the throw uses; ids `p000`….
pub fn calibration_frame() -> Vec<(String, [f64; 3])> {
    let mut out = Vec::new();
    for i in 0..7 {
        for j in 0..6 {
            for k in 0..5 {
                let x = [-0.9 + 2.4 * i as f64 / 6.0, 0.2 + 2.0 * j as f64 / 5.0, -0.8 + 1.6 * k as f64 / 4.0];
                out.push((format!("p{i}{j}{k}"), x));
            }
        }
    }
    out
}

/// Seeded Gaussian noise (SplitMix64 and Box–Muller).
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Noise {
        Noise(seed)
    }
    /// A uniform draw in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A standard normal draw.
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// A 2-D trial's markers (picture x right, y up; z = 0) given lateral motion: each marker moves
/// to the side as a throw does (the arm swings slightly across the body, the trunk leans), and
/// the chain sits at the body's side, z from 0.18 m (hip) to 0.28 m (finger).
pub fn with_lateral_motion(chain_m: &[Vec<[f64; 3]>], rate_hz: f64) -> Vec<Vec<[f64; 3]>> {
    chain_m
        .iter()
        .enumerate()
        .map(|(k, track)| {
            let z0 = 0.18 + 0.025 * k as f64;
            track
                .iter()
                .enumerate()
                .map(|(f, p)| {
                    let t = f as f64 / rate_hz;
                    let swing = 0.06 * (k as f64 / 4.0) * (2.0 * std::f64::consts::PI * t / 1.6).sin();
                    [p[0], p[1], z0 + swing + 0.01 * (t * 1.3).cos()]
                })
                .collect()
        })
        .collect()
}
