//! Marker models: the named markers of a planar chain, root first.

use std::path::{Path, PathBuf};

use kinanim_core::Trial;
use serde::Deserialize;

/// A planar chain of markers. `chain[0]` is the root; segment `k` runs from `chain[k]` to
/// `chain[k + 1]`; joint `k` sits at the inner marker `chain[k + 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    /// Marker names of the chain, root first.
    pub chain: Vec<String>,
    /// Segment names, one fewer than markers.
    pub segments: Vec<String>,
    /// Other names each chain marker may carry in a file (matched like the name itself).
    pub aliases: Vec<Vec<String>>,
}

/// What can go wrong building a model or finding its markers in a trial.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{}: cannot read model: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: {message}", path.display())]
    Toml { path: PathBuf, message: String },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("model {model:?} needs marker {marker:?} (or one of {aliases:?}); the file has {available:?}")]
    MissingMarker { model: String, marker: String, aliases: Vec<String>, available: Vec<String> },
    #[error("model {model:?} marker {marker:?} is ambiguous: the file has {candidates:?} (name one exactly in a model file)")]
    AmbiguousMarker { model: String, marker: String, candidates: Vec<String> },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    name: Option<String>,
    chain: Vec<String>,
    segments: Option<Vec<String>>,
    #[serde(default)]
    aliases: std::collections::BTreeMap<String, Vec<String>>,
}

/// Lowercase with everything but letters and digits removed: `"RIGHT HIP"` → `"righthip"`.
pub fn normalize_name(s: &str) -> String {
    s.chars().filter(|c| c.is_alphanumeric()).flat_map(|c| c.to_lowercase()).collect()
}

impl Model {
    /// The paper's arm: hip (root) → shoulder → elbow → wrist → finger.
    pub fn arm5() -> Model {
        let al = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        Model {
            name: "arm5".into(),
            chain: al(&["hip", "shoulder", "elbow", "wrist", "finger"]),
            segments: al(&["trunk", "upper_arm", "forearm", "hand"]),
            aliases: vec![
                al(&["waist", "pelvis", "hip_marker", "lhip", "rhip", "gtr", "trochanter"]),
                al(&["sho", "lsho", "rsho", "acromion", "shoulder_marker"]),
                al(&["elb", "lelb", "relb", "elbow_marker"]),
                al(&["wri", "lwri", "rwri", "wrist_marker"]),
                al(&[
                    "index",
                    "fingertip",
                    "index_finger",
                    "indexfinger",
                    "fin",
                    "lfin",
                    "rfin",
                    "finger_tip",
                    "hand_tip",
                ]),
            ],
        }
    }

    /// A built-in model by name (`arm5`) or a TOML model file by path.
    pub fn load(spec: &str) -> Result<Model, ModelError> {
        if spec.eq_ignore_ascii_case("arm5") {
            return Ok(Model::arm5());
        }
        let path = Path::new(spec);
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io { path: path.into(), source })?;
        Model::from_toml(path, &text)
    }

    /// Parses a model file:
    ///
    /// ```toml
    /// name = "winter_leg"
    /// chain = ["rib", "hip", "knee", "ankle", "toe"]      # root first
    /// segments = ["trunk", "thigh", "leg", "foot"]        # optional
    /// [aliases]                                           # optional
    /// rib = ["rib cage"]
    /// hip = ["right hip"]
    /// ```
    pub fn from_toml(path: &Path, text: &str) -> Result<Model, ModelError> {
        let file: ModelFile = toml::from_str(text)
            .map_err(|e| ModelError::Toml { path: path.into(), message: e.to_string().replace('\n', " ") })?;
        let invalid = |message: String| ModelError::Invalid { path: path.into(), message };
        if file.chain.len() < 2 {
            return Err(invalid(format!("chain has {} markers; expected at least 2", file.chain.len())));
        }
        let norm: Vec<String> = file.chain.iter().map(|s| normalize_name(s)).collect();
        for (i, n) in norm.iter().enumerate() {
            if n.is_empty() {
                return Err(invalid(format!("chain marker {} has no letters or digits", i + 1)));
            }
            if norm[..i].contains(n) {
                return Err(invalid(format!("chain names marker {:?} twice", file.chain[i])));
            }
        }
        let segments = match file.segments {
            Some(s) if s.len() != file.chain.len() - 1 => {
                return Err(invalid(format!(
                    "{} segment names for {} markers; expected {}",
                    s.len(),
                    file.chain.len(),
                    file.chain.len() - 1
                )))
            }
            Some(s) => s,
            None => file.chain.windows(2).map(|w| format!("{}_{}", w[0], w[1])).collect(),
        };
        let mut aliases = vec![Vec::new(); file.chain.len()];
        for (key, list) in file.aliases {
            let Some(i) = norm.iter().position(|n| *n == normalize_name(&key)) else {
                return Err(invalid(format!("aliases given for {key:?}, which is not in the chain")));
            };
            aliases[i] = list;
        }
        Ok(Model { name: file.name.unwrap_or_else(|| "custom".into()), chain: file.chain, segments, aliases })
    }

    /// The joint names: the inner markers of the chain.
    pub fn joints(&self) -> &[String] {
        &self.chain[1..self.chain.len() - 1]
    }

    /// Finds each chain marker in the trial; returns trial marker indices in chain order.
    ///
    /// Matching: file labels, then the trial's unique names, are compared normalized (case,
    /// spaces and punctuation ignored) against the model's name and then its aliases. Two
    /// markers with the same label (a file that repeats it) make that name ambiguous: an error,
    /// not a guess; a model can still name the suffixed unique name (`RKNE_2`).
    pub fn resolve(&self, trial: &Trial) -> Result<Vec<usize>, ModelError> {
        let mut out = Vec::with_capacity(self.chain.len());
        for (i, wanted) in self.chain.iter().enumerate() {
            let mut found = None;
            'candidates: for candidate in std::iter::once(wanted).chain(self.aliases[i].iter()) {
                let c = normalize_name(candidate);
                // Labels first (a repeated label is ambiguous), then the unique names, so a
                // model can still name `RKNE_2` exactly.
                for by_label in [true, false] {
                    let hits: Vec<usize> = (0..trial.markers.len())
                        .filter(|&k| {
                            let m = &trial.markers[k];
                            normalize_name(if by_label { &m.label } else { &m.name }) == c
                        })
                        .collect();
                    match hits.len() {
                        0 => {}
                        1 => {
                            found = Some(hits[0]);
                            break 'candidates;
                        }
                        _ => {
                            return Err(ModelError::AmbiguousMarker {
                                model: self.name.clone(),
                                marker: wanted.clone(),
                                candidates: hits.iter().map(|&k| trial.markers[k].name.clone()).collect(),
                            })
                        }
                    }
                }
            }
            match found {
                Some(k) => out.push(k),
                None => {
                    return Err(ModelError::MissingMarker {
                        model: self.name.clone(),
                        marker: wanted.clone(),
                        aliases: self.aliases[i].clone(),
                        available: trial.marker_names().iter().map(|s| s.to_string()).collect(),
                    })
                }
            }
        }
        Ok(out)
    }
}
