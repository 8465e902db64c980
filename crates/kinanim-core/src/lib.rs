//! kinanim's data model.
//!
//! One convention, stated once: a [`Trial`] holds named markers × frames × 3 coordinates, `f64`,
//! in **metres** (SI inside; readers convert from the file's units). Planar (2-D) data have
//! `dims == 2` and z stored as `0.0`. A missing sample is `NaN` in every coordinate and carries
//! [`Provenance::Missing`]; missing samples are data, never errors.
//!
//! Frames are indexed `0..n_frames` inside; `frame_numbers` keeps the numbers as the file wrote
//! them (1-based when the file has none), for reporting.

use std::fmt;

pub mod memory;
pub mod simd;
pub mod threads;

/// Where a sample came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Provenance {
    /// As read from the file (after unit conversion).
    Raw,
    /// Filled in by interpolation across a gap.
    Interpolated,
    /// Replaced by a filtered value.
    Filtered,
    /// Not present: the coordinates are NaN.
    Missing,
    /// Found in a video's frame by the tracker.
    Tracked,
    /// Placed or corrected by hand (digitized in the studio).
    Manual,
}

impl Provenance {
    /// The word files use: `raw`, `interpolated`, `filtered`, `missing`, `tracked`, `manual`.
    pub fn name(self) -> &'static str {
        match self {
            Provenance::Raw => "raw",
            Provenance::Interpolated => "interpolated",
            Provenance::Filtered => "filtered",
            Provenance::Missing => "missing",
            Provenance::Tracked => "tracked",
            Provenance::Manual => "manual",
        }
    }
}

impl std::str::FromStr for Provenance {
    type Err = String;
    fn from_str(s: &str) -> Result<Provenance, String> {
        let all = [
            Provenance::Raw,
            Provenance::Interpolated,
            Provenance::Filtered,
            Provenance::Missing,
            Provenance::Tracked,
            Provenance::Manual,
        ];
        let lower = s.trim().to_ascii_lowercase();
        all.into_iter()
            .find(|p| p.name() == lower)
            .ok_or_else(|| format!("{s:?}: expected tracked, manual, interpolated, raw, filtered or missing"))
    }
}

/// A length unit a file can be written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LengthUnit {
    Millimetre,
    Centimetre,
    Metre,
}

impl std::str::FromStr for LengthUnit {
    type Err = String;
    /// As [`LengthUnit::parse`].
    fn from_str(s: &str) -> Result<LengthUnit, String> {
        LengthUnit::parse(s).ok_or_else(|| format!("unknown unit {s:?}; expected mm, cm or m"))
    }
}

impl LengthUnit {
    /// Metres per one of this unit.
    pub fn metres_per_unit(self) -> f64 {
        match self {
            LengthUnit::Millimetre => 1e-3,
            LengthUnit::Centimetre => 1e-2,
            LengthUnit::Metre => 1.0,
        }
    }

    /// The unit named by `s` (`mm`, `cm`, `m`, and spelled-out forms), case-insensitively.
    pub fn parse(s: &str) -> Option<LengthUnit> {
        match s.trim().to_ascii_lowercase().as_str() {
            "mm" | "millimeter" | "millimeters" | "millimetre" | "millimetres" => Some(LengthUnit::Millimetre),
            "cm" | "centimeter" | "centimeters" | "centimetre" | "centimetres" => Some(LengthUnit::Centimetre),
            "m" | "meter" | "meters" | "metre" | "metres" => Some(LengthUnit::Metre),
            _ => None,
        }
    }

    /// The short symbol written to files: `mm`, `cm` or `m`.
    pub fn symbol(self) -> &'static str {
        match self {
            LengthUnit::Millimetre => "mm",
            LengthUnit::Centimetre => "cm",
            LengthUnit::Metre => "m",
        }
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

/// A lab axis (0 = x, 1 = y, 2 = z), possibly negated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SignedAxis {
    pub axis: usize,
    pub negate: bool,
}

impl SignedAxis {
    pub const X: SignedAxis = SignedAxis { axis: 0, negate: false };
    pub const Y: SignedAxis = SignedAxis { axis: 1, negate: false };
    pub const Z: SignedAxis = SignedAxis { axis: 2, negate: false };

    /// The unit vector of this axis in lab coordinates (an axis past z gives the zero vector).
    pub fn unit(self) -> [f64; 3] {
        let mut u = [0.0; 3];
        if let Some(c) = u.get_mut(self.axis) {
            *c = if self.negate { -1.0 } else { 1.0 };
        }
        u
    }

    /// Reads `x`, `+Y`, `-z` … (case-insensitive, blanks ignored).
    pub fn parse(s: &str) -> Option<SignedAxis> {
        let t = s.trim();
        let (negate, name) = match t.strip_prefix('-') {
            Some(rest) => (true, rest.trim()),
            None => (false, t.strip_prefix('+').unwrap_or(t).trim()),
        };
        let axis = match name {
            "x" | "X" => 0,
            "y" | "Y" => 1,
            "z" | "Z" => 2,
            _ => return None,
        };
        Some(SignedAxis { axis, negate })
    }
}

impl fmt::Display for SignedAxis {
    /// `+x`, `-z` …
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = ["x", "y", "z"].get(self.axis).copied().unwrap_or("?");
        write!(f, "{}{name}", if self.negate { "-" } else { "+" })
    }
}

/// One marker's samples over a trial.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    /// Unique name within the trial (a repeated file label gets a suffix, see [`unique_names`]).
    pub name: String,
    /// The label exactly as the file wrote it (may repeat across markers, may be empty).
    pub label: String,
    /// Position per frame, metres; `[NaN; 3]` where missing.
    pub positions_m: Vec<[f64; 3]>,
    /// Provenance per frame.
    pub provenance: Vec<Provenance>,
    /// A tracker's quality per frame, 0–1 (NaN where it gives none), when the source has one.
    pub quality: Option<Vec<f64>>,
}

impl Marker {
    /// A marker whose provenance is derived from the samples: `Raw` where present, `Missing`
    /// where any coordinate is NaN (and then all coordinates are set to NaN).
    pub fn from_raw(name: impl Into<String>, label: impl Into<String>, mut positions_m: Vec<[f64; 3]>) -> Marker {
        let provenance = positions_m
            .iter_mut()
            .map(|p| {
                if p.iter().any(|c| !c.is_finite()) {
                    *p = [f64::NAN; 3];
                    Provenance::Missing
                } else {
                    Provenance::Raw
                }
            })
            .collect();
        Marker { name: name.into(), label: label.into(), positions_m, provenance, quality: None }
    }

    /// Whether frame `i` has a sample.
    pub fn is_present(&self, i: usize) -> bool {
        self.provenance.get(i).is_some_and(|p| *p != Provenance::Missing)
    }

    /// Number of frames with a sample.
    pub fn present_count(&self) -> usize {
        self.provenance.iter().filter(|p| **p != Provenance::Missing).count()
    }
}

/// Analog channels kept from a file (C3D), in the file's scaled units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Analog {
    pub sample_rate_hz: f64,
    pub labels: Vec<String>,
    pub units: Vec<String>,
    /// One vector of samples per channel.
    pub channels: Vec<Vec<f64>>,
}

/// The sample rates a trial may have: one frame in 1000 s to a million frames a second. Outside
/// it, times and velocities stop being numbers worth computing with (1e-300 Hz gives infinite
/// times).
pub const SAMPLE_RATE_RANGE_HZ: std::ops::RangeInclusive<f64> = 1e-3..=1e6;

/// A trial: markers sampled at a fixed rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// 2 for planar data, 3 for spatial data.
    pub dims: usize,
    pub sample_rate_hz: f64,
    /// Frame numbers as the file numbered them, one per frame.
    pub frame_numbers: Vec<i64>,
    /// Time of the first frame, seconds (frame i is at `start_time_s + i / sample_rate_hz`).
    pub start_time_s: f64,
    pub markers: Vec<Marker>,
    /// The unit the file stored lengths in (the data are converted to metres).
    pub source_unit: LengthUnit,
    pub analog: Option<Analog>,
    /// Things the reader noticed and the user should hear about (never errors).
    pub warnings: Vec<String>,
    /// The lab axis the file says points up, and where it says so (C3D's `POINT:Y_SCREEN`, a
    /// CSV's `# up=`, TRC's Y by OpenSim's convention); `None` where the file does not say (2-D
    /// files are read as they are: y up).
    pub up_axis: Option<(SignedAxis, String)>,
    /// A target the file names (a CSV's `# target_m=X,Y`), metres in the lab frame: read as if
    /// the user had given it.
    pub target_m: Option<[f64; 2]>,
}

impl Trial {
    /// Keeps the markers whose entry in `keep` (in the markers' order) is true; a marker past
    /// the end of `keep` stays.
    pub fn keep_markers(&mut self, keep: &[bool]) {
        let mut k = 0;
        self.markers.retain(|_| {
            k += 1;
            keep.get(k - 1).copied().unwrap_or(true)
        });
    }

    /// A trial from its parts, checked ([`Trial::check`]): no analog channels, no warnings, no
    /// stated up axis or target (set those fields afterwards).
    pub fn new(
        dims: usize,
        sample_rate_hz: f64,
        frame_numbers: Vec<i64>,
        start_time_s: f64,
        markers: Vec<Marker>,
        source_unit: LengthUnit,
    ) -> Result<Trial, InvariantError> {
        let t = Trial {
            dims,
            sample_rate_hz,
            frame_numbers,
            start_time_s,
            markers,
            source_unit,
            analog: None,
            warnings: Vec::new(),
            up_axis: None,
            target_m: None,
        };
        t.check()?;
        Ok(t)
    }

    pub fn n_frames(&self) -> usize {
        self.frame_numbers.len()
    }

    /// Time of frame `i`, seconds.
    pub fn time_s(&self, i: usize) -> f64 {
        self.start_time_s + i as f64 / self.sample_rate_hz
    }

    pub fn marker(&self, name: &str) -> Option<&Marker> {
        self.markers.iter().find(|m| m.name == name)
    }

    pub fn marker_names(&self) -> Vec<&str> {
        self.markers.iter().map(|m| m.name.as_str()).collect()
    }

    /// Checks the invariants every reader and transform must keep; returns what is broken.
    pub fn check(&self) -> Result<(), InvariantError> {
        let n = self.n_frames();
        if !SAMPLE_RATE_RANGE_HZ.contains(&self.sample_rate_hz) {
            return Err(InvariantError::SampleRate { sample_rate_hz: self.sample_rate_hz });
        }
        if self.dims != 2 && self.dims != 3 {
            return Err(InvariantError::Dims { dims: self.dims });
        }
        if !self.start_time_s.is_finite() {
            return Err(InvariantError::StartTime { start_time_s: self.start_time_s });
        }
        for m in &self.markers {
            if m.positions_m.len() != n || m.provenance.len() != n || m.quality.as_ref().is_some_and(|q| q.len() != n) {
                return Err(InvariantError::Length { marker: m.name.clone(), samples: m.positions_m.len(), frames: n });
            }
        }
        let mut names: Vec<&str> = self.marker_names();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(InvariantError::DuplicateName { name: w[0].to_string() });
        }
        Ok(())
    }
}

/// A broken [`Trial`] invariant (a bug in whoever built the trial).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum InvariantError {
    #[error("sample rate {sample_rate_hz} Hz is outside 0.001 to 1000000 Hz")]
    SampleRate { sample_rate_hz: f64 },
    #[error("dims is {dims}; expected 2 or 3")]
    Dims { dims: usize },
    #[error("marker {marker:?} has {samples} samples for {frames} frames")]
    Length { marker: String, samples: usize, frames: usize },
    #[error("marker name {name:?} appears twice")]
    DuplicateName { name: String },
    #[error("start time {start_time_s} s is not a finite number")]
    StartTime { start_time_s: f64 },
}

/// Makes labels unique: an empty label becomes `unnamed_K` (K its 1-based position), a repeated
/// one gets `_2`, `_3` … (skipping names already taken). Returns the names and one warning per
/// renamed label.
pub fn unique_names(labels: &[String]) -> (Vec<String>, Vec<String>) {
    use std::collections::HashSet;
    let mut taken: HashSet<String> = HashSet::new();
    // Names that appear once and are not empty keep their name: reserve them first so a suffix
    // never steals a later marker's own name.
    let mut counts = std::collections::HashMap::<&str, usize>::new();
    for l in labels {
        *counts.entry(l.as_str()).or_default() += 1;
    }
    for l in labels {
        if !l.is_empty() {
            taken.insert(l.clone());
        }
    }
    let mut seen: HashSet<&str> = HashSet::new();
    let mut next_suffix = std::collections::HashMap::<&str, usize>::new();
    let mut names = Vec::with_capacity(labels.len());
    let mut warnings = Vec::new();
    for (k, l) in labels.iter().enumerate() {
        if l.is_empty() {
            let mut name = format!("unnamed_{}", k + 1);
            let mut n = 2;
            while taken.contains(&name) {
                name = format!("unnamed_{}_{n}", k + 1);
                n += 1;
            }
            taken.insert(name.clone());
            warnings.push(format!("marker {} has an empty label; named it {name:?}", k + 1));
            names.push(name);
        } else if seen.insert(l.as_str()) {
            names.push(l.clone());
        } else {
            // The next suffix to try for this label, so k repeats cost O(k), not O(k²).
            let n = next_suffix.entry(l.as_str()).or_insert(2);
            let mut name = format!("{l}_{n}");
            while taken.contains(&name) {
                *n += 1;
                name = format!("{l}_{n}");
            }
            *n += 1;
            taken.insert(name.clone());
            warnings.push(format!(
                "label {l:?} appears {} times; marker {} renamed {name:?}",
                counts[l.as_str()],
                k + 1
            ));
            names.push(name);
        }
    }
    (names, warnings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unique_names_suffixes_repeats_and_names_empty_labels() {
        let labels: Vec<String> = ["RKNE", "RKNE_2", "RKNE", "", "A", "A"].iter().map(|s| s.to_string()).collect();
        let (names, warnings) = unique_names(&labels);
        assert_eq!(names, ["RKNE", "RKNE_2", "RKNE_3", "unnamed_4", "A", "A_2"]);
        assert_eq!(warnings.len(), 3);
    }

    #[test]
    fn from_raw_marks_any_nan_coordinate_missing() {
        let m = Marker::from_raw("a", "a", vec![[1.0, 2.0, 0.0], [f64::NAN, 1.0, 0.0]]);
        assert_eq!(m.provenance, [Provenance::Raw, Provenance::Missing]);
        assert!(m.positions_m[1].iter().all(|c| c.is_nan()));
        assert_eq!(m.present_count(), 1);
    }

    #[test]
    fn units_convert_to_metres() {
        assert_eq!(LengthUnit::parse("MM"), Some(LengthUnit::Millimetre));
        assert_eq!(LengthUnit::parse("cm").map(|u| u.metres_per_unit()), Some(1e-2));
        assert_eq!(LengthUnit::parse("furlong"), None);
    }
}

/// Reproducible random numbers for simulation and resampling.
pub mod rng {
    use std::f64::consts::PI;

    /// SplitMix64 (Steele, Lea & Flood 2014): tiny, fast, and good enough for reproducible
    /// simulation noise and for seeding larger generators.
    #[derive(Clone, Debug)]
    pub struct SplitMix64(u64);

    impl SplitMix64 {
        pub fn new(seed: u64) -> Self {
            SplitMix64(seed)
        }
        pub fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [0, 1).
        pub fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        }
        /// Standard normal (Box–Muller, one value per call).
        pub fn normal(&mut self) -> f64 {
            let u1 = 1.0 - self.uniform(); // (0, 1]
            let u2 = self.uniform();
            (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
        }
    }
}
