//! Euler and Cardan angles: a rotation as three rotations about moving (intrinsic) axes, in
//! any of the 12 sequences, the convention of the ISB recommendations (Wu et al. 2002, 2005:
//! Z-X-Y for the elbow and wrist, Y-X-Y for the shoulder, and the X-Z-Y often used for the
//! shoulder instead).
//!
//! For a sequence i-j-k the rotation is `R = R_i(a) · R_j(b) · R_k(c)` (`R` takes vectors from
//! the moving frame to the fixed one). Ranges as scipy's `Rotation.as_euler` with an upper-case
//! sequence: a and c in (−π, π]; b in [−π/2, π/2] for Cardan sequences (three different axes),
//! [0, π] for Euler sequences (first axis repeated). At a gimbal lock (b at ±π/2, or 0 or π,
//! to 1e-12 in the matrix) only a ± c is defined: c is set to 0, as scipy does there, and the
//! angles are flagged (as near a lock within `near_lock_rad`). scipy treats anything within
//! about 1e-7 rad of the lock as locked; between 1e-12 and that, kinanim still splits a and c
//! (each ill-conditioned, and flagged).

use std::fmt;
use std::str::FromStr;

/// One of the 12 sequences, as its three axes (0 = X, 1 = Y, 2 = Z).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sequence([usize; 3]);

impl Sequence {
    /// All 12, in alphabetical order.
    pub const ALL: [&'static str; 12] =
        ["XYX", "XYZ", "XZX", "XZY", "YXY", "YXZ", "YZX", "YZY", "ZXY", "ZXZ", "ZYX", "ZYZ"];

    /// Z-X-Y: the ISB's elbow and wrist, and BVH's usual channel order.
    pub const ZXY: Sequence = Sequence([2, 0, 1]);

    pub fn axes(self) -> [usize; 3] {
        self.0
    }

    /// Whether the first axis is repeated (a proper Euler sequence).
    pub fn is_euler(self) -> bool {
        self.0[0] == self.0[2]
    }
}

impl FromStr for Sequence {
    type Err = String;
    /// `ZXY`, `z-x-y`, `Y X Y` …: three axes, no two neighbours the same.
    fn from_str(s: &str) -> Result<Sequence, String> {
        let axes: Vec<usize> = s
            .chars()
            .filter(|c| !matches!(c, '-' | ' ' | '_'))
            .map(|c| match c.to_ascii_uppercase() {
                'X' => Ok(0),
                'Y' => Ok(1),
                'Z' => Ok(2),
                _ => Err(format!("{s:?}: a sequence is three of X, Y, Z (as ZXY or Y-X-Y)")),
            })
            .collect::<Result<_, _>>()?;
        match axes[..] {
            [a, b, c] if a != b && b != c => Ok(Sequence([a, b, c])),
            _ => Err(format!(
                "{s:?}: a sequence is three axes, no two neighbours the same (12 in all: {})",
                Sequence::ALL.join(", ")
            )),
        }
    }
}

impl fmt::Display for Sequence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for a in self.0 {
            write!(f, "{}", ['X', 'Y', 'Z'][a])?;
        }
        Ok(())
    }
}

/// Three angles and whether they are at or near a gimbal lock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Angles {
    pub rad: [f64; 3],
    /// The middle angle within `near_lock_rad` of its singular value: the first and third are
    /// then ill-defined (at the lock itself only their sum or difference is).
    pub near_lock: bool,
}

/// The angles of the rotation matrix `r` (rows; a proper rotation) in `seq`; `near_lock_rad`
/// how close to the singular middle angle counts as near a lock.
pub fn angles(r: &[[f64; 3]; 3], seq: Sequence, near_lock_rad: f64) -> Angles {
    let [i, j, k] = seq.0;
    if seq.is_euler() {
        // i-j-i; m the third axis, s +1 where (i, j, m) is cyclic.
        let m = 3 - i - j;
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        let b = (r[i][j].hypot(r[i][m])).atan2(r[i][i]);
        let near = b.abs() < near_lock_rad || (std::f64::consts::PI - b).abs() < near_lock_rad;
        let locked = r[i][j].hypot(r[i][m]) < 1e-12;
        let (a, c) = if locked {
            // Only a ± c is defined: c = 0, so R = R_i(a) R_j(b) with R_j(b) diagonal, and
            // R's j column is R_i(a)'s.
            ((s * r[m][j]).atan2(r[j][j]), 0.0)
        } else {
            (r[j][i].atan2(-s * r[m][i]), r[i][j].atan2(s * r[i][m]))
        };
        Angles { rad: [a, b, c], near_lock: near }
    } else {
        // i-j-k, all different; s +1 where (i, j, k) is cyclic.
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        let b = (s * r[i][k]).atan2(r[i][i].hypot(r[i][j]));
        let near = (std::f64::consts::FRAC_PI_2 - b.abs()).abs() < near_lock_rad;
        let locked = r[i][i].hypot(r[i][j]) < 1e-12;
        let (a, c) = if locked {
            // c = 0: R = R_i(a) R_j(b), whose j column is R_i(a)'s.
            ((s * r[k][j]).atan2(r[j][j]), 0.0)
        } else {
            ((-s * r[j][k]).atan2(r[k][k]), (-s * r[i][j]).atan2(r[i][i]))
        };
        Angles { rad: [a, b, c], near_lock: near }
    }
}

/// The rotation matrix of three angles in `seq` (`R_i(a) · R_j(b) · R_k(c)`).
pub fn matrix(rad: [f64; 3], seq: Sequence) -> [[f64; 3]; 3] {
    let about = |axis: usize, t: f64| {
        let (s, c) = t.sin_cos();
        let mut m = [[0.0; 3]; 3];
        let (p, q) = ((axis + 1) % 3, (axis + 2) % 3);
        m[axis][axis] = 1.0;
        m[p][p] = c;
        m[q][q] = c;
        m[p][q] = -s;
        m[q][p] = s;
        m
    };
    let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| {
        let mut o = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                o[r][c] = (0..3).map(|k| a[r][k] * b[k][c]).sum();
            }
        }
        o
    };
    let [i, j, k] = seq.0;
    mul(mul(about(i, rad[0]), about(j, rad[1])), about(k, rad[2]))
}

/// Unwraps each angle's series across frames (no jump over π between neighbours), NaN kept.
pub fn unwrap(series: &mut [f64]) {
    let mut last: Option<f64> = None;
    for x in series.iter_mut() {
        if !x.is_finite() {
            continue;
        }
        if let Some(p) = last {
            *x -= std::f64::consts::TAU * ((*x - p) / std::f64::consts::TAU).round();
        }
        last = Some(*x);
    }
}
