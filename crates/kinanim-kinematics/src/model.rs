//! Marker models: the named markers of a planar chain, root first.

use std::path::{Path, PathBuf};

use kinanim_core::Trial;
use serde::Deserialize;

/// A planar chain of markers. `chain[0]` is the root; segment `k` runs from `chain[k]` to
/// `chain[k + 1]`; joint `k` sits at the inner marker `chain[k + 1]`.
///
/// Build one with [`Model::arm5`], [`Model::from_toml`] or [`Model::new`]: each checks that
/// the chain has at least two distinct markers and that every per-marker list fits it.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    /// Marker names of the chain, root first.
    pub chain: Vec<String>,
    /// Segment names, one fewer than markers.
    pub segments: Vec<String>,
    /// Other names each chain marker may carry in a file (matched like the name itself).
    pub aliases: Vec<Vec<String>>,
    /// Per joint (inner marker, `chain[1..len-1]`): how its clinical angle is read.
    pub clinical: Vec<Clinical>,
}

/// The neutral posture of a joint: where its clinical angle is zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Neutral {
    /// The two segments in line (elbow, knee): clinical angle = the turn from the proximal
    /// segment's direction to the distal one, `α − 180°` wrapped.
    Straight,
    /// The distal segment folded back along the proximal one (arm5's shoulder: the hanging arm
    /// lies along the trunk): clinical angle = α itself.
    Aligned,
    /// The distal segment at a right angle to the proximal one, turned 90° in the flexion sense
    /// (an ankle: the foot ahead of the shank): clinical angle = the turn minus 90°.
    Perpendicular,
}

/// A turning sense in the picture, seen from the viewer (+normal).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Turn {
    Counterclockwise,
    Clockwise,
}

/// How a joint's clinical angle is read: its zero and its positive (flexion) sense.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Clinical {
    pub neutral: Neutral,
    /// The sense in which the distal segment turns when the joint flexes.
    pub flexion: Turn,
}

impl Default for Clinical {
    /// Straight, flexing clockwise: `flexion = 180° − α` wrapped (a knee seen with the walk
    /// going to the picture's right).
    fn default() -> Self {
        Clinical { neutral: Neutral::Straight, flexion: Turn::Clockwise }
    }
}

impl Clinical {
    /// The clinical angle for the paper's α (radians), wrapped into (−π, π].
    #[inline]
    pub fn angle_rad(&self, alpha_rad: f64) -> f64 {
        let sense = match self.flexion {
            Turn::Counterclockwise => 1.0,
            Turn::Clockwise => -1.0,
        };
        match self.neutral {
            Neutral::Straight => wrap_pi(sense * wrap_pi(alpha_rad - std::f64::consts::PI)),
            Neutral::Aligned => wrap_pi(sense * alpha_rad),
            Neutral::Perpendicular => {
                wrap_pi(sense * wrap_pi(alpha_rad - std::f64::consts::PI) - std::f64::consts::FRAC_PI_2)
            }
        }
    }
}

/// Wraps an angle into (−π, π].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::PI;
    // Inside ±3 the general formula's floor is 0 and it returns `a` itself: skip it.
    if a.abs() < 3.0 {
        return a;
    }
    let w = a - 2.0 * PI * floor((a + PI) / (2.0 * PI));
    // floor puts −π at −π: (−π, π] wants π.
    if w <= -PI {
        w + 2.0 * PI
    } else if w > PI {
        w - 2.0 * PI
    } else {
        w
    }
}

/// `f64::floor`, inline: without SSE4.1 the standard one is a call into libm. Equal to it
/// for every value but −0 (this gives +0), which `wrap_pi` never passes.
#[inline]
fn floor(x: f64) -> f64 {
    // 2⁵²: from there on every double is an integer.
    if !(x.abs() < 4_503_599_627_370_496.0) {
        return x;
    }
    let i = x as i64 as f64;
    if i > x {
        i - 1.0
    } else {
        i
    }
}

/// A body side, as side prefixes and suffixes in labels name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

impl std::str::FromStr for Side {
    type Err = String;
    /// `left` or `right` (`l`, `r`; any case).
    fn from_str(s: &str) -> Result<Side, String> {
        match s.to_ascii_lowercase().as_str() {
            "left" | "l" => Ok(Side::Left),
            "right" | "r" => Ok(Side::Right),
            _ => Err(format!("{s:?}: expected left or right")),
        }
    }
}

impl Side {
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
    /// The normalized forms a side takes in a label: `l`/`left` before or after the name.
    fn words(self) -> [&'static str; 2] {
        match self {
            Side::Left => ["l", "left"],
            Side::Right => ["r", "right"],
        }
    }
}

/// The markers a model found in a trial.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// Trial marker indices in chain order.
    pub indices: Vec<usize>,
    /// The body side the chain was taken from, if its labels carry one.
    pub side: Option<Side>,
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
    #[error("model {model:?} needs marker {marker:?}{}; the file has {available:?}", or_aliases(aliases))]
    MissingMarker { model: String, marker: String, aliases: Vec<String>, available: Vec<String> },
    #[error(
        "model {model:?} marker {marker:?} is ambiguous: the file has label {label:?} on {}; name the one you mean in \
         the model's chain as {} (the k-th marker labelled {label:?}, as kinanim names repeats)",
        positions(candidates), occurrence_names(label, candidates.len())
    )]
    AmbiguousMarker { model: String, marker: String, label: String, candidates: Vec<(usize, String)> },
    #[error(
        "model {model:?} matches both body sides: left {} and right {}; choose one with --side left|right",
        left.join(" → "), right.join(" → ")
    )]
    BothSides { model: String, left: Vec<String>, right: Vec<String> },
    #[error("model {model:?} on the {side} side needs marker {marker:?}; the {side} side has {found:?}")]
    SideIncomplete { model: String, side: &'static str, marker: String, found: Vec<String> },
}

fn or_aliases(aliases: &[String]) -> String {
    if aliases.is_empty() {
        String::new()
    } else {
        format!(" (or one of {aliases:?})")
    }
}

fn positions(c: &[(usize, String)]) -> String {
    let items: Vec<String> = c.iter().map(|(k, name)| format!("marker {} (named {name:?})", k + 1)).collect();
    items.join(" and ")
}

fn occurrence_names(label: &str, n: usize) -> String {
    let items: Vec<String> = (1..=n).map(|k| format!("\"{label}_{k}\"")).collect();
    items.join(" or ")
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    name: Option<String>,
    chain: Vec<String>,
    segments: Option<Vec<String>>,
    #[serde(default)]
    aliases: std::collections::BTreeMap<String, Vec<String>>,
    #[serde(default)]
    joints: std::collections::BTreeMap<String, JointFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointFile {
    neutral: Option<String>,
    flexion: Option<String>,
}

/// toml's message on one line: the place and what is wrong, without the quoted source lines and
/// the caret under them (`TOML parse error at line 2, column 1: invalid array: expected `]``).
fn toml_message(m: &str) -> String {
    let is_snippet = |l: &str| {
        let t = l.trim();
        t.starts_with('|')
            || t.split_once(" |").is_some_and(|(n, _)| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
    };
    let parts: Vec<&str> = m.lines().map(str::trim).filter(|l| !l.is_empty() && !is_snippet(l)).collect();
    parts.join(": ")
}

/// Lowercase with everything but letters and digits removed: `"RIGHT HIP"` → `"righthip"`.
pub fn normalize_name(s: &str) -> String {
    s.chars().filter(|c| c.is_alphanumeric()).flat_map(|c| c.to_lowercase()).collect()
}

/// One chain marker's match in a trial.
#[derive(Clone, Debug, PartialEq)]
enum Hit {
    None,
    One(usize),
    /// A repeated label: its label and the markers carrying it.
    Many(String, Vec<usize>),
}

impl Model {
    /// The paper's arm: hip (root) → shoulder → elbow → wrist → finger. Side prefixes (`LSHO`,
    /// `R.Elbow`, `left_wrist` …) are recognized by matching, not listed here.
    ///
    /// Clinical angles, with the target to the picture's right: shoulder aligned (the hanging
    /// arm, α ≈ 0; flexion raises the arm forward, counterclockwise); elbow and wrist straight,
    /// flexing counterclockwise (the forearm and the hand turn up toward the target).
    pub fn arm5() -> Model {
        let al = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let ccw = |neutral| Clinical { neutral, flexion: Turn::Counterclockwise };
        Model {
            name: "arm5".into(),
            chain: al(&["hip", "shoulder", "elbow", "wrist", "finger"]),
            segments: al(&["trunk", "upper_arm", "forearm", "hand"]),
            aliases: vec![
                al(&["waist", "pelvis", "hip_marker", "gtr", "trochanter"]),
                al(&["sho", "acromion", "shoulder_marker"]),
                al(&["elb", "elbow_marker"]),
                al(&["wri", "wrist_marker"]),
                al(&["index", "fingertip", "index_finger", "indexfinger", "fin", "finger_tip", "hand_tip"]),
            ],
            clinical: vec![ccw(Neutral::Aligned), ccw(Neutral::Straight), ccw(Neutral::Straight)],
        }
    }

    /// The one-marker `ball` model: the marker named `ball`, or a file's only marker (as
    /// Tracker's `mass_A`). It has no segments or joints; what it gives is the ball's flight.
    pub fn ball() -> Model {
        Model {
            name: "ball".into(),
            chain: vec!["ball".into()],
            segments: Vec::new(),
            aliases: vec![Vec::new()],
            clinical: Vec::new(),
        }
    }

    /// Whether this is the one-marker [`Model::ball`].
    pub fn is_ball(&self) -> bool {
        self.chain.len() == 1
    }

    /// A model from its parts, checked: at least two distinct chain markers, one segment name
    /// fewer, one alias list per marker, one clinical rule per joint (`None`: the defaults).
    pub fn new(
        name: impl Into<String>,
        chain: Vec<String>,
        segments: Option<Vec<String>>,
        aliases: Option<Vec<Vec<String>>>,
        clinical: Option<Vec<Clinical>>,
    ) -> Result<Model, String> {
        if chain.len() < 2 {
            return Err(format!("chain has {} markers; expected at least 2", chain.len()));
        }
        let norm: Vec<String> = chain.iter().map(|s| normalize_name(s)).collect();
        for (i, n) in norm.iter().enumerate() {
            if n.is_empty() {
                return Err(format!("chain marker {} has no letters or digits", i + 1));
            }
            if norm[..i].contains(n) {
                return Err(format!("chain names marker {:?} twice", chain[i]));
            }
        }
        let segments = match segments {
            Some(s) if s.len() != chain.len() - 1 => {
                return Err(format!(
                    "{} segment names for {} markers; expected {}",
                    s.len(),
                    chain.len(),
                    chain.len() - 1
                ))
            }
            Some(s) => s,
            None => chain.windows(2).map(|w| format!("{}_{}", w[0], w[1])).collect(),
        };
        let aliases = aliases.unwrap_or_else(|| vec![Vec::new(); chain.len()]);
        if aliases.len() != chain.len() {
            return Err(format!("{} alias lists for {} markers", aliases.len(), chain.len()));
        }
        let joints = chain.len() - 2;
        let clinical = clinical.unwrap_or_else(|| vec![Clinical::default(); joints]);
        if clinical.len() != joints {
            return Err(format!("{} clinical rules for {joints} joints", clinical.len()));
        }
        Ok(Model { name: name.into(), chain, segments, aliases, clinical })
    }

    /// A built-in model by name (`arm5`, `ball`) or a TOML model file by path (at most 1 MiB,
    /// a regular file).
    pub fn load(spec: &str) -> Result<Model, ModelError> {
        if spec.eq_ignore_ascii_case("arm5") {
            return Ok(Model::arm5());
        }
        if spec.eq_ignore_ascii_case("ball") {
            return Ok(Model::ball());
        }
        let path = Path::new(spec);
        let io = |source| ModelError::Io { path: path.into(), source };
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(ModelError::Invalid {
                path: path.into(),
                message: "is not a regular file (a model is a TOML file, or arm5 or ball)".into(),
            });
        }
        const MAX_MODEL_BYTES: u64 = 1 << 20;
        if meta.len() > MAX_MODEL_BYTES {
            return Err(ModelError::Invalid {
                path: path.into(),
                message: format!("{} bytes; a model file is at most 1 MiB", meta.len()),
            });
        }
        use std::io::Read;
        let mut text = String::new();
        std::fs::File::open(path).map_err(io)?.take(MAX_MODEL_BYTES + 1).read_to_string(&mut text).map_err(io)?;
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
            .map_err(|e| ModelError::Toml { path: path.into(), message: toml_message(&e.to_string()) })?;
        let invalid = |message: String| ModelError::Invalid { path: path.into(), message };
        let norm: Vec<String> = file.chain.iter().map(|s| normalize_name(s)).collect();
        let mut aliases = vec![Vec::new(); file.chain.len()];
        for (key, list) in file.aliases {
            let Some(i) = norm.iter().position(|n| *n == normalize_name(&key)) else {
                return Err(invalid(format!("aliases given for {key:?}, which is not in the chain")));
            };
            aliases[i] = list;
        }
        let joints = file.chain.len().saturating_sub(2);
        let mut clinical = vec![Clinical::default(); joints];
        for (key, j) in file.joints {
            let Some(i) = norm.iter().position(|n| *n == normalize_name(&key)).filter(|&i| i >= 1 && i <= joints)
            else {
                return Err(invalid(format!("[joints.{key}]: {key:?} is not an inner marker (a joint) of the chain")));
            };
            let c = &mut clinical[i - 1];
            match j.neutral.as_deref().map(str::to_ascii_lowercase).as_deref() {
                None | Some("straight") => {}
                Some("aligned") => {
                    // An aligned joint flexes counterclockwise unless told otherwise.
                    *c = Clinical { neutral: Neutral::Aligned, flexion: Turn::Counterclockwise };
                }
                Some("perpendicular") => {
                    // An ankle seen with the walk to the picture's right: the foot turned 90°
                    // counterclockwise from the shank; dorsiflexion turns it further.
                    *c = Clinical { neutral: Neutral::Perpendicular, flexion: Turn::Counterclockwise };
                }
                Some(other) => {
                    return Err(invalid(format!(
                        "[joints.{key}] neutral = {other:?}; expected \"straight\", \"aligned\" or \"perpendicular\""
                    )))
                }
            }
            match j.flexion.as_deref().map(str::to_ascii_lowercase).as_deref() {
                None => {}
                Some("counterclockwise" | "ccw") => c.flexion = Turn::Counterclockwise,
                Some("clockwise" | "cw") => c.flexion = Turn::Clockwise,
                Some(other) => {
                    return Err(invalid(format!(
                        "[joints.{key}] flexion = {other:?}; expected \"clockwise\" or \"counterclockwise\""
                    )))
                }
            }
        }
        let name = file.name.unwrap_or_else(|| "custom".into());
        Model::new(name, file.chain, file.segments, Some(aliases), Some(clinical)).map_err(invalid)
    }

    /// The joint names: the inner markers of the chain.
    pub fn joints(&self) -> &[String] {
        self.chain.get(1..self.chain.len().saturating_sub(1)).unwrap_or(&[])
    }

    /// Finds each chain marker in the trial; returns trial marker indices in chain order (see
    /// [`Model::resolve_side`]; no side chosen).
    pub fn resolve(&self, trial: &Trial) -> Result<Vec<usize>, ModelError> {
        self.resolve_side(trial, None).map(|r| r.indices)
    }

    /// Finds each chain marker in the trial, from one body side.
    ///
    /// Matching compares names normalized (case, spaces and punctuation ignored) with the
    /// model's name for each marker, then its aliases:
    /// * **exactly**: a file label, else a trial name (`RKNE_2`, kinanim's name for the second
    ///   marker labelled `RKNE`), else `LABEL_k`, the k-th marker labelled `LABEL`. A label on
    ///   two markers is ambiguous: an error listing them by position, never a guess.
    /// * **with a side**: the label is the name with `l`/`left` or `r`/`right` before or after
    ///   it (`LHIP`, `L.Hip`, `left_hip`, `hip_L`, `HipRight` …).
    ///
    /// A chain takes every marker from one side, a marker that has no sided label (a midline
    /// marker) from its exact match. Where both sides give a whole chain, `side` chooses; without
    /// it that is an error listing both chains. Where neither side does, the exact matches
    /// must give the chain.
    pub fn resolve_side(&self, trial: &Trial, side: Option<Side>) -> Result<Resolved, ModelError> {
        if self.is_ball() {
            let ball = trial
                .markers
                .iter()
                .position(|m| normalize_name(&m.label) == "ball" || normalize_name(&m.name) == "ball");
            return match ball.or((trial.markers.len() == 1).then_some(0)) {
                Some(k) => Ok(Resolved { indices: vec![k], side: None }),
                None => Err(ModelError::MissingMarker {
                    model: self.name.clone(),
                    marker: "ball (or a file with one marker)".into(),
                    aliases: Vec::new(),
                    available: trial.marker_names().iter().map(|s| s.to_string()).collect(),
                }),
            };
        }
        // Normalized labels and names, each to the markers carrying it: matching is linear in the
        // markers and the chain, not their product (a 20 000-marker chain took 36 s).
        let mut label_index: std::collections::HashMap<String, Vec<usize>> = std::collections::HashMap::new();
        let mut name_index: std::collections::HashMap<String, Vec<usize>> = std::collections::HashMap::new();
        for (k, m) in trial.markers.iter().enumerate() {
            label_index.entry(normalize_name(&m.label)).or_default().push(k);
            name_index.entry(normalize_name(&m.name)).or_default().push(k);
        }
        let empty: Vec<usize> = Vec::new();
        // `aliases` may be shorter than the chain in a hand-built model: no aliases there.
        let aliases = |i: usize| -> &[String] { self.aliases.get(i).map(Vec::as_slice).unwrap_or(&[]) };
        let candidates = |i: usize| -> Vec<String> {
            std::iter::once(&self.chain[i]).chain(aliases(i).iter()).map(|c| normalize_name(c)).collect()
        };
        let by_label = |wanted: &str| -> &Vec<usize> { label_index.get(wanted).unwrap_or(&empty) };
        let exact = |i: usize| -> Hit {
            for (ci, c) in candidates(i).iter().enumerate() {
                if c.is_empty() {
                    continue;
                }
                let hits = by_label(c);
                match hits.len() {
                    0 => {}
                    1 => return Hit::One(hits[0]),
                    _ => return Hit::Many(label_of(trial, hits[0]), hits.clone()),
                }
                if let Some([k]) = name_index.get(c.as_str()).map(Vec::as_slice) {
                    return Hit::One(*k);
                }
                // `LABEL_k`: the k-th marker labelled LABEL.
                let raw = if ci == 0 { &self.chain[i] } else { &aliases(i)[ci - 1] };
                if let Some((base, k)) = raw.rsplit_once('_') {
                    if let Ok(k) = k.parse::<usize>() {
                        let hits = by_label(&normalize_name(base));
                        if k >= 1 && hits.len() >= 2 && k <= hits.len() {
                            return Hit::One(hits[k - 1]);
                        }
                    }
                }
            }
            Hit::None
        };
        let sided = |i: usize, s: Side| -> Hit {
            // `KNE_1`: the first marker whose label is the side's form of `KNE`.
            let raws: Vec<&String> = std::iter::once(&self.chain[i]).chain(aliases(i).iter()).collect();
            for raw in &raws {
                if let Some((base, k)) = raw.rsplit_once('_') {
                    if let Ok(k) = k.parse::<usize>() {
                        let b = normalize_name(base);
                        let mut hits: Vec<usize> = s
                            .words()
                            .iter()
                            .flat_map(|w| [format!("{w}{b}"), format!("{b}{w}")])
                            .flat_map(|f| by_label(&f).clone())
                            .collect();
                        hits.sort_unstable();
                        hits.dedup();
                        if k >= 1 && hits.len() >= 2 && k <= hits.len() {
                            return Hit::One(hits[k - 1]);
                        }
                    }
                }
            }
            for c in candidates(i).iter().filter(|c| !c.is_empty()) {
                let mut hits: Vec<usize> = s
                    .words()
                    .iter()
                    .flat_map(|w| [format!("{w}{c}"), format!("{c}{w}")])
                    .flat_map(|f| by_label(&f).clone())
                    .collect();
                hits.sort_unstable();
                hits.dedup();
                match hits.len() {
                    0 => {}
                    1 => return Hit::One(hits[0]),
                    _ => return Hit::Many(label_of(trial, hits[0]), hits),
                }
            }
            Hit::None
        };
        let n = self.chain.len();
        let exact_hits: Vec<Hit> = (0..n).map(exact).collect();
        // A side's chain: its sided hits, midline markers from the exact hits; and whether any
        // marker came from the side.
        let chain_of = |s: Side| -> (Vec<Hit>, bool) {
            let mut used_side = false;
            let hits = (0..n)
                .map(|i| match sided(i, s) {
                    Hit::None => exact_hits[i].clone(),
                    h => {
                        used_side = true;
                        h
                    }
                })
                .collect();
            (hits, used_side)
        };
        let complete = |h: &[Hit]| h.iter().all(|h| *h != Hit::None);
        let (left, used_left) = chain_of(Side::Left);
        let (right, used_right) = chain_of(Side::Right);
        let describe = |h: &[Hit]| -> Vec<String> {
            h.iter()
                .map(|h| match h {
                    Hit::One(k) => trial.markers[*k].name.clone(),
                    Hit::Many(l, _) => format!("{l} (ambiguous)"),
                    Hit::None => "?".into(),
                })
                .collect()
        };
        let (hits, chosen) = match side {
            Some(s) => {
                let hits = if s == Side::Left { left } else { right };
                if let Some(i) = hits.iter().position(|h| *h == Hit::None) {
                    return Err(ModelError::SideIncomplete {
                        model: self.name.clone(),
                        side: s.name(),
                        marker: self.chain[i].clone(),
                        found: describe(&hits).into_iter().filter(|d| d != "?").collect(),
                    });
                }
                // A side is reported only where a label carried it.
                let used = if s == Side::Left { used_left } else { used_right };
                (hits, used.then_some(s))
            }
            None => {
                let l = used_left && complete(&left);
                let r = used_right && complete(&right);
                match (l, r) {
                    (true, true) => {
                        return Err(ModelError::BothSides {
                            model: self.name.clone(),
                            left: describe(&left),
                            right: describe(&right),
                        })
                    }
                    (true, false) => (left, Some(Side::Left)),
                    (false, true) => (right, Some(Side::Right)),
                    (false, false) => {
                        // Say what the most nearly complete chain lacks.
                        let found = |h: &[Hit]| h.iter().filter(|h| **h != Hit::None).count();
                        let best_side = [(Side::Left, &left, used_left), (Side::Right, &right, used_right)]
                            .into_iter()
                            .filter(|(_, h, used)| *used && found(h) > found(&exact_hits))
                            .max_by_key(|(_, h, _)| found(h));
                        if let Some((s, h, _)) = best_side {
                            if let Some(i) = h.iter().position(|h| *h == Hit::None) {
                                return Err(ModelError::SideIncomplete {
                                    model: self.name.clone(),
                                    side: s.name(),
                                    marker: self.chain[i].clone(),
                                    found: describe(h).into_iter().filter(|d| d != "?").collect(),
                                });
                            }
                        }
                        if let Some(i) = exact_hits.iter().position(|h| *h == Hit::None) {
                            return Err(ModelError::MissingMarker {
                                model: self.name.clone(),
                                marker: self.chain[i].clone(),
                                aliases: aliases(i).to_vec(),
                                available: trial.marker_names().iter().map(|s| s.to_string()).collect(),
                            });
                        }
                        (exact_hits, None)
                    }
                }
            }
        };
        let mut indices = Vec::with_capacity(n);
        for (i, h) in hits.into_iter().enumerate() {
            match h {
                Hit::One(k) => indices.push(k),
                Hit::Many(label, ks) => {
                    return Err(ModelError::AmbiguousMarker {
                        model: self.name.clone(),
                        marker: self.chain[i].clone(),
                        label,
                        candidates: ks.iter().map(|&k| (k, trial.markers[k].name.clone())).collect(),
                    })
                }
                Hit::None => {
                    return Err(ModelError::MissingMarker {
                        model: self.name.clone(),
                        marker: self.chain[i].clone(),
                        aliases: aliases(i).to_vec(),
                        available: trial.marker_names().iter().map(|s| s.to_string()).collect(),
                    })
                }
            }
        }
        Ok(Resolved { indices, side: chosen })
    }
}

/// The file label of marker `k`, as written.
fn label_of(trial: &Trial, k: usize) -> String {
    trial.markers[k].label.clone()
}
