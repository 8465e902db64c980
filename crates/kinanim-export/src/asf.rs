//! Acclaim ASF (skeleton) + AMC (motion), the two-file pair.
//!
//! The ASF has one bone per segment, named after it, its `direction` the segment's rest
//! direction and its `length` the mean length, with `axis 0 0 0 XYZ` (bone axes aligned with
//! the world) and `dof rx ry rz`; `:units length 1.0` with lengths in metres, `angle deg`. The
//! root sits at the root marker (`order TX TY TZ RZ RX RY`). In the AMC the root carries the
//! root marker's position and the trunk's rotation about Z; each bone after the first carries
//! the rotation of the joint at its start (θ) about Z; the first bone carries none (the root
//! rotation turns it).

use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::Character;

fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("{x}")
    }
}

/// What is wrong with an ASF or AMC file, and where.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AsfError {
    #[error("{}:{line}: expected {expected}, found {found:?}", path.display())]
    Syntax { path: PathBuf, line: usize, expected: String, found: String },
    #[error("{}:{line}: unknown bone {bone:?}", path.display())]
    UnknownBone { path: PathBuf, line: usize, bone: String },
}

/// A bone of an ASF skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Bone {
    pub name: String,
    pub direction: [f64; 3],
    pub length: f64,
    pub dof: Vec<String>,
    pub parent: Option<String>,
}

/// An ASF skeleton (what kinanim writes and needs back).
#[derive(Clone, Debug, PartialEq)]
pub struct Asf {
    pub name: String,
    pub root_order: Vec<String>,
    pub bones: Vec<Bone>,
}

/// An AMC motion: per frame, per name (`root` or a bone), its values in dof order.
#[derive(Clone, Debug, PartialEq)]
pub struct Amc {
    pub frames: Vec<Vec<(String, Vec<f64>)>>,
}

/// The ASF and AMC texts of a character. `asf_file_name` is what the AMC's header names.
pub fn from_character(
    c: &Character,
    asf_file_name: &str,
    sample_rate_hz: f64,
) -> Result<(String, String), crate::CharacterError> {
    c.check()?;
    if c.motion.rotation_3d.is_some() {
        return Err(crate::CharacterError::PlanarOnly { name: c.name.clone(), format: "ASF/AMC" });
    }
    let sk = &c.skeleton;
    let bones: Vec<&crate::Joint> = sk.joints.iter().filter(|j| j.segment.is_some()).collect();
    let mut asf = String::new();
    let _ = writeln!(asf, "# kinanim ASF: lengths in metres, Y up, right-handed, motion in the XY plane, viewer on +Z");
    let _ = writeln!(asf, "# rest pose = frame {} of the trial; {} frames/s", sk.rest_frame + 1, num(sample_rate_hz));
    let token = crate::bvh::file_name_token;
    let _ = writeln!(asf, ":version 1.10\n:name {}\n:units\n  mass 1.0\n  length 1.0\n  angle deg", token(&sk.name));
    let _ = writeln!(asf, ":documentation\n  Written by kinanim from planar marker kinematics.");
    let _ = writeln!(asf, ":root\n  order TX TY TZ RZ RX RY\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0");
    let _ = writeln!(asf, ":bonedata");
    for (k, j) in bones.iter().enumerate() {
        let o = sk.joints[k + 1].rest_offset_m;
        let length = (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt();
        let d = if length > 0.0 { [o[0] / length, o[1] / length, o[2] / length] } else { [0.0, 1.0, 0.0] };
        let name = token(j.segment.as_deref().unwrap_or("bone"));
        let _ = writeln!(asf, "  begin\n    id {}\n    name {name}", k + 1);
        let _ = writeln!(asf, "    direction {} {} {}\n    length {}", num(d[0]), num(d[1]), num(d[2]), num(length));
        let _ = writeln!(asf, "    axis 0 0 0 XYZ\n    dof rx ry rz");
        let _ = writeln!(asf, "    limits (-inf inf)\n           (-inf inf)\n           (-inf inf)\n  end");
    }
    let _ = writeln!(asf, ":hierarchy\n  begin");
    // Names other programs read as one token (`the trunk` → `the_trunk`).
    let names: Vec<String> = bones.iter().map(|j| token(j.segment.as_deref().unwrap_or("bone"))).collect();
    if let Some(first) = names.first() {
        let _ = writeln!(asf, "    root {first}");
    }
    for w in names.windows(2) {
        let _ = writeln!(asf, "    {} {}", w[0], w[1]);
    }
    let _ = writeln!(asf, "  end");

    let m = &c.motion;
    let mut amc = String::new();
    let _ = writeln!(amc, "#!OML:ASF {asf_file_name}\n# kinanim AMC: {} frames/s", num(sample_rate_hz));
    let _ = writeln!(amc, ":FULLY-SPECIFIED\n:DEGREES");
    for i in 0..m.n_frames() {
        let p = m.root_m[i];
        let _ = writeln!(amc, "{}", i + 1);
        let _ = writeln!(
            amc,
            "root {} {} {} {} 0 0",
            num(p[0]),
            num(p[1]),
            num(p[2]),
            num(m.rotation_rad[0][i].to_degrees())
        );
        for (k, name) in names.iter().enumerate() {
            let rz = if k == 0 { 0.0 } else { m.rotation_rad[k][i].to_degrees() };
            let _ = writeln!(amc, "{name} 0 0 {}", num(rz));
        }
    }
    Ok((asf, amc))
}

fn parse_numbers(path: &Path, line: usize, words: &[&str]) -> Result<Vec<f64>, AsfError> {
    words
        .iter()
        .map(|w| {
            w.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| AsfError::Syntax {
                path: path.to_path_buf(),
                line,
                expected: "a number".into(),
                found: w.to_string(),
            })
        })
        .collect()
}

impl Asf {
    /// Parses the parts of an ASF that describe the chain: name, root order, bones, hierarchy.
    pub fn parse(path: &Path, text: &str) -> Result<Asf, AsfError> {
        let syntax = |line: usize, expected: &str, found: &str| AsfError::Syntax {
            path: path.to_path_buf(),
            line,
            expected: expected.into(),
            found: found.into(),
        };
        let mut asf = Asf { name: String::new(), root_order: Vec::new(), bones: Vec::new() };
        let mut section = "";
        let mut current: Option<Bone> = None;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let words: Vec<&str> = raw.split_whitespace().collect();
            let Some(&first) = words.first() else { continue };
            if first.starts_with('#') {
                continue;
            }
            if let Some(s) = first.strip_prefix(':') {
                section = match s {
                    "name" => {
                        asf.name = words[1..].join(" ");
                        "name"
                    }
                    "root" => "root",
                    "bonedata" => "bonedata",
                    "hierarchy" => "hierarchy",
                    _ => "other",
                };
                continue;
            }
            match (section, first) {
                ("root", "order") => asf.root_order = words[1..].iter().map(|s| s.to_string()).collect(),
                ("bonedata", "begin") => {
                    current =
                        Some(Bone { name: String::new(), direction: [0.0; 3], length: 0.0, dof: vec![], parent: None })
                }
                ("bonedata", "end") => {
                    let bone = current.take().ok_or_else(|| syntax(line, "begin before end", first))?;
                    asf.bones.push(bone);
                }
                ("bonedata", key) => {
                    let Some(b) = current.as_mut() else { continue };
                    match key {
                        "name" => b.name = words.get(1).map_or(String::new(), |s| s.to_string()),
                        "direction" => {
                            let v = parse_numbers(path, line, &words[1..])?;
                            if v.len() != 3 {
                                return Err(syntax(line, "three direction components", raw.trim()));
                            }
                            b.direction = [v[0], v[1], v[2]];
                        }
                        "length" => {
                            b.length = *parse_numbers(path, line, &words[1..])?
                                .first()
                                .ok_or_else(|| syntax(line, "a length", raw.trim()))?
                        }
                        "dof" => b.dof = words[1..].iter().map(|s| s.to_string()).collect(),
                        _ => {}
                    }
                }
                ("hierarchy", "begin") | ("hierarchy", "end") => {}
                ("hierarchy", parent) => {
                    for child in &words[1..] {
                        let b = asf.bones.iter_mut().find(|b| b.name == *child).ok_or_else(|| {
                            AsfError::UnknownBone { path: path.to_path_buf(), line, bone: child.to_string() }
                        })?;
                        b.parent = (parent != "root").then(|| parent.to_string());
                    }
                }
                _ => {}
            }
        }
        Ok(asf)
    }

    /// World positions of the root and every bone's end at one AMC frame, for a planar chain
    /// whose bones rotate about Z only (what kinanim writes): `[root, end of bone 1, …]`.
    pub fn planar_positions(&self, frame: &[(String, Vec<f64>)]) -> Vec<[f64; 3]> {
        let get = |name: &str| frame.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice()).unwrap_or(&[]);
        let root = get("root");
        let idx = |ch: &str| self.root_order.iter().position(|o| o.eq_ignore_ascii_case(ch));
        let val = |ch: &str| idx(ch).and_then(|k| root.get(k)).copied().unwrap_or(0.0);
        let mut p = [val("TX"), val("TY"), val("TZ")];
        let mut angle = val("RZ").to_radians();
        let mut out = vec![p];
        for b in &self.bones {
            let v = get(&b.name);
            let rz = b.dof.iter().position(|d| d == "rz").and_then(|k| v.get(k)).copied().unwrap_or(0.0);
            angle += rz.to_radians();
            let (s, c) = angle.sin_cos();
            let d = [b.direction[0] * b.length, b.direction[1] * b.length, b.direction[2] * b.length];
            p = [p[0] + c * d[0] - s * d[1], p[1] + s * d[0] + c * d[1], p[2] + d[2]];
            out.push(p);
        }
        out
    }
}

impl Amc {
    pub fn parse(path: &Path, text: &str) -> Result<Amc, AsfError> {
        let mut frames: Vec<Vec<(String, Vec<f64>)>> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let words: Vec<&str> = raw.split_whitespace().collect();
            let Some(&first) = words.first() else { continue };
            if first.starts_with('#') || first.starts_with(':') {
                continue;
            }
            if words.len() == 1 && first.parse::<u64>().is_ok() {
                frames.push(Vec::new());
                continue;
            }
            let frame = frames.last_mut().ok_or_else(|| AsfError::Syntax {
                path: path.to_path_buf(),
                line,
                expected: "a frame number".into(),
                found: raw.trim().to_string(),
            })?;
            frame.push((first.to_string(), parse_numbers(path, line, &words[1..])?));
        }
        Ok(Amc { frames })
    }
}
