//! BVH: a HIERARCHY of joints with offsets and channels, then the MOTION, one line per frame.
//!
//! The writer puts the skeleton's root at OFFSET 0 with six channels (its positions are the
//! root marker's, in metres) and three rotation channels on every other joint (planar motion
//! needs only Z, but Blender's importer rejects a joint with one); the chain's last marker is
//! the End Site. Numbers are written with the shortest representation that reads back to the
//! same `f64`, so a file read and written again keeps every channel exactly. The reader
//! handles what real files do: tabs or spaces, CRLF, any channel order, `End Site`, names with
//! colons (Mixamo).

use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::Character;

/// One channel of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    fn parse(s: &str) -> Option<Channel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "xposition" => Channel::Xposition,
            "yposition" => Channel::Yposition,
            "zposition" => Channel::Zposition,
            "xrotation" => Channel::Xrotation,
            "yrotation" => Channel::Yrotation,
            "zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }
}

/// A joint of a BVH hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: [f64; 3],
    pub channels: Vec<Channel>,
    /// The End Site's offset, for a joint that has one.
    pub end_site: Option<[f64; 3]>,
}

/// A whole BVH file.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Joints in file order (a parent before its children).
    pub joints: Vec<BvhJoint>,
    pub frame_time_s: f64,
    /// One row per frame: every joint's channels in file order.
    pub frames: Vec<Vec<f64>>,
}

impl Bvh {
    /// The names of [`Bvh::world_positions`]' points: every joint, then each End Site as
    /// `<joint>_End`, in file order.
    pub fn point_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.joints.iter().map(|j| j.name.clone()).collect();
        names.extend(self.joints.iter().filter(|j| j.end_site.is_some()).map(|j| format!("{}_End", j.name)));
        names
    }

    /// Forward kinematics of frame `frame`, in the file's units and axes: each joint's world
    /// position, then each End Site's (the order of [`Bvh::point_names`]). A joint's transform
    /// is its parent's, then a translation by its OFFSET plus its position channels, then its
    /// rotation channels in the order the file lists them (`Zrotation Xrotation Yrotation` is
    /// Rz·Rx·Ry), degrees. A frame past the end, or a short row, gives NaN.
    pub fn world_positions(&self, frame: usize) -> Vec<[f64; 3]> {
        let n = self.joints.len() + self.joints.iter().filter(|j| j.end_site.is_some()).count();
        let Some(row) = self.frames.get(frame) else { return vec![[f64::NAN; 3]; n] };
        type M = ([[f64; 3]; 3], [f64; 3]);
        let mul = |a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]| {
            let mut c = [[0.0; 3]; 3];
            for (i, ci) in c.iter_mut().enumerate() {
                for (j, cij) in ci.iter_mut().enumerate() {
                    *cij = (0..3).map(|k| a[i][k] * b[k][j]).sum();
                }
            }
            c
        };
        let apply = |m: &M, v: [f64; 3]| -> [f64; 3] {
            let r = &m.0;
            [
                r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2] + m.1[0],
                r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2] + m.1[1],
                r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2] + m.1[2],
            ]
        };
        let mut world: Vec<M> = Vec::with_capacity(self.joints.len());
        let mut col = 0usize;
        for j in &self.joints {
            let mut t = j.offset;
            let mut r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            for ch in &j.channels {
                let v = row.get(col).copied().unwrap_or(f64::NAN);
                col += 1;
                let (s, c) = v.to_radians().sin_cos();
                let rot = match ch {
                    Channel::Xposition => {
                        t[0] += v;
                        continue;
                    }
                    Channel::Yposition => {
                        t[1] += v;
                        continue;
                    }
                    Channel::Zposition => {
                        t[2] += v;
                        continue;
                    }
                    Channel::Xrotation => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
                    Channel::Yrotation => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
                    Channel::Zrotation => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
                };
                r = mul(&r, &rot);
            }
            let m = match j.parent.and_then(|p| world.get(p)) {
                Some(pm) => (mul(&pm.0, &r), apply(pm, t)),
                None => (r, t),
            };
            world.push(m);
        }
        let mut out: Vec<[f64; 3]> = world.iter().map(|m| m.1).collect();
        for (j, m) in self.joints.iter().zip(&world) {
            if let Some(e) = j.end_site {
                out.push(apply(m, e));
            }
        }
        out
    }
}

impl Bvh {
    /// The joints' and End Sites' positions over the frames as a 3-D trial (one marker per
    /// point, [`Bvh::point_names`]), the file's numbers read as `unit`, Y up (BVH's convention).
    /// The rate is one over the frame time, taken as a camera rate where it is one to 1e-5
    /// (`0.0333333` s is 30 Hz).
    pub fn to_trial(
        &self,
        unit: kinanim_core::LengthUnit,
    ) -> Result<kinanim_core::Trial, kinanim_core::InvariantError> {
        let per_metre = 1.0 / unit.metres_per_unit();
        let per_metre = per_metre.round();
        let names = self.point_names();
        let mut columns: Vec<Vec<[f64; 3]>> = vec![Vec::with_capacity(self.frames.len()); names.len()];
        for f in 0..self.frames.len() {
            for (col, p) in columns.iter_mut().zip(self.world_positions(f)) {
                col.push(p.map(|c| c / per_metre));
            }
        }
        let (unique, _) = kinanim_core::unique_names(&names);
        let markers = unique
            .into_iter()
            .zip(names)
            .zip(columns)
            .map(|((name, label), p)| kinanim_core::Marker::from_raw(name, label, p))
            .collect();
        let raw = 1.0 / self.frame_time_s;
        const CAMERA_RATES_HZ: [f64; 14] =
            [23.976, 24.0, 25.0, 29.97, 30.0, 50.0, 59.94, 60.0, 100.0, 119.88, 120.0, 240.0, 250.0, 500.0];
        let rate = CAMERA_RATES_HZ.iter().copied().find(|c| (c * self.frame_time_s - 1.0).abs() < 1e-5).unwrap_or(raw);
        let mut t = kinanim_core::Trial::new(3, rate, (1..=self.frames.len() as i64).collect(), 0.0, markers, unit)?;
        t.up_axis = Some((kinanim_core::SignedAxis::Y, "BVH (Y up)".into()));
        Ok(t)
    }
}

/// What is wrong with a BVH file, and where.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BvhError {
    #[error("{}:{line}:{column}: expected {expected}, found {found:?}", path.display())]
    Syntax { path: PathBuf, line: usize, column: usize, expected: String, found: String },
    #[error("{}: the file ends inside the {section}", path.display())]
    Truncated { path: PathBuf, section: &'static str },
    #[error("{}:{line}: frame {frame} has {found} values; the hierarchy has {expected} channels", path.display())]
    FrameWidth { path: PathBuf, line: usize, frame: usize, found: usize, expected: usize },
}

/// The shortest decimal that reads back to `x`.
fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("{x}")
    }
}

impl Bvh {
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// The file's text. Linear in the joints however deep the hierarchy: children are listed
    /// once, the nesting is walked without recursion, and indentation stops growing at 16 tabs
    /// (readers ignore it; a 20 000-joint chain indented in full was 400 MB).
    pub fn to_text(&self) -> String {
        const MAX_INDENT: usize = 16;
        let mut s = String::from("HIERARCHY\n");
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent.filter(|&p| p < self.joints.len() && p != i) {
                children[p].push(i);
            }
        }
        enum Step {
            Open(usize, usize),
            Close(usize, usize),
        }
        let mut stack: Vec<Step> = self
            .joints
            .iter()
            .enumerate()
            .rev()
            .filter(|(_, j)| j.parent.is_none())
            .map(|(i, _)| Step::Open(i, 0))
            .collect();
        while let Some(step) = stack.pop() {
            match step {
                Step::Open(i, depth) => {
                    let tab = "\t".repeat(depth.min(MAX_INDENT));
                    let j = &self.joints[i];
                    let kind = if j.parent.is_none() { "ROOT" } else { "JOINT" };
                    let _ = writeln!(s, "{tab}{kind} {}", j.name);
                    let _ = writeln!(s, "{tab}{{");
                    let o = j.offset;
                    let _ = writeln!(s, "{tab}\tOFFSET {} {} {}", num(o[0]), num(o[1]), num(o[2]));
                    let names: Vec<&str> = j.channels.iter().map(|c| c.name()).collect();
                    let _ = writeln!(s, "{tab}\tCHANNELS {} {}", names.len(), names.join(" "));
                    stack.push(Step::Close(i, depth));
                    for &c in children[i].iter().rev() {
                        stack.push(Step::Open(c, depth + 1));
                    }
                }
                Step::Close(i, depth) => {
                    let tab = "\t".repeat(depth.min(MAX_INDENT));
                    if let Some(e) = self.joints[i].end_site {
                        let _ = writeln!(s, "{tab}\tEnd Site");
                        let _ = writeln!(s, "{tab}\t{{");
                        let _ = writeln!(s, "{tab}\t\tOFFSET {} {} {}", num(e[0]), num(e[1]), num(e[2]));
                        let _ = writeln!(s, "{tab}\t}}");
                    }
                    let _ = writeln!(s, "{tab}}}");
                }
            }
        }
        let _ = writeln!(s, "MOTION\nFrames: {}\nFrame Time: {}", self.frames.len(), num(self.frame_time_s));
        for row in &self.frames {
            let cells: Vec<String> = row.iter().map(|v| num(*v)).collect();
            s.push_str(&cells.join(" "));
            s.push('\n');
        }
        s
    }

    /// Parses a BVH file's text.
    pub fn parse(path: &Path, text: &str) -> Result<Bvh, BvhError> {
        let mut tokens = Tokens::new(path, text);
        tokens.expect_word("HIERARCHY")?;
        let mut joints: Vec<BvhJoint> = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        // The hierarchy: ROOT/JOINT name { OFFSET … CHANNELS n … (JOINT …)* (End Site { OFFSET … })? }
        loop {
            let (word, line, column) = tokens.next_or("the hierarchy")?;
            match word.to_ascii_uppercase().as_str() {
                "ROOT" | "JOINT" => {
                    if (word.eq_ignore_ascii_case("ROOT")) != stack.is_empty() {
                        return Err(tokens.syntax(line, column, "ROOT only at the top and JOINT inside a joint", word));
                    }
                    let name = tokens.rest_of_line();
                    if name.is_empty() {
                        return Err(tokens.syntax(line, column, "a joint name", ""));
                    }
                    tokens.expect_word("{")?;
                    tokens.expect_word("OFFSET")?;
                    let offset = [tokens.number()?, tokens.number()?, tokens.number()?];
                    tokens.expect_word("CHANNELS")?;
                    let (n_text, l, c) = tokens.next_or("the hierarchy")?;
                    let n: usize = n_text
                        .parse()
                        .ok()
                        .filter(|n| *n <= 6)
                        .ok_or_else(|| tokens.syntax(l, c, "a channel count from 0 to 6", n_text))?;
                    let mut channels = Vec::with_capacity(n);
                    for _ in 0..n {
                        let (ch, l, c) = tokens.next_or("the hierarchy")?;
                        channels.push(
                            Channel::parse(ch)
                                .ok_or_else(|| tokens.syntax(l, c, "a channel name (Xposition … Zrotation)", ch))?,
                        );
                    }
                    joints.push(BvhJoint { name, parent: stack.last().copied(), offset, channels, end_site: None });
                    stack.push(joints.len() - 1);
                }
                "END" => {
                    tokens.expect_word("Site")?;
                    tokens.expect_word("{")?;
                    tokens.expect_word("OFFSET")?;
                    let offset = [tokens.number()?, tokens.number()?, tokens.number()?];
                    tokens.expect_word("}")?;
                    let Some(&j) = stack.last() else {
                        return Err(tokens.syntax(line, column, "End Site inside a joint", word));
                    };
                    joints[j].end_site = Some(offset);
                }
                "}" => {
                    if stack.pop().is_none() {
                        return Err(tokens.syntax(line, column, "MOTION or a joint", word));
                    }
                }
                "MOTION" if stack.is_empty() && !joints.is_empty() => break,
                _ => return Err(tokens.syntax(line, column, "JOINT, End Site or }", word)),
            }
        }
        tokens.expect_word("Frames:")?;
        let (n_text, l, c) = tokens.next_or("the motion header")?;
        let n_frames: usize = n_text.parse().map_err(|_| tokens.syntax(l, c, "a frame count", n_text))?;
        tokens.expect_word("Frame")?;
        tokens.expect_word("Time:")?;
        let frame_time_s = tokens.number()?;
        let width: usize = joints.iter().map(|j| j.channels.len()).sum();
        // Frame lines: the rest of the text, one frame per non-empty line. Never trust the header
        // count for memory: grow as lines come.
        let mut frames = Vec::new();
        for (k, (line_no, line)) in tokens.remaining_lines().into_iter().enumerate() {
            let mut row = Vec::with_capacity(width);
            for (col, cell) in cells(line) {
                row.push(cell.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| BvhError::Syntax {
                    path: path.to_path_buf(),
                    line: line_no,
                    column: col,
                    expected: "a number".into(),
                    found: cell.to_string(),
                })?);
            }
            if row.len() != width {
                return Err(BvhError::FrameWidth {
                    path: path.to_path_buf(),
                    line: line_no,
                    frame: k + 1,
                    found: row.len(),
                    expected: width,
                });
            }
            frames.push(row);
        }
        if frames.len() != n_frames {
            return Err(BvhError::Truncated {
                path: path.to_path_buf(),
                section: "motion (fewer frames than Frames: says)",
            });
        }
        Ok(Bvh { joints, frame_time_s, frames })
    }
}

/// Whitespace-separated cells of a line with their 1-based character columns.
fn cells(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for (i, ch) in line.char_indices() {
        if ch.is_whitespace() {
            if let Some(s) = start.take() {
                out.push((line[..s].chars().count() + 1, &line[s..i]));
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        out.push((line[..s].chars().count() + 1, &line[s..]));
    }
    out
}

/// A token stream over lines, remembering where each token is.
struct Tokens<'a> {
    path: &'a Path,
    lines: Vec<(usize, &'a str)>,
    line: usize,
    cells: Vec<(usize, &'a str)>,
    cell: usize,
}

impl<'a> Tokens<'a> {
    fn new(path: &'a Path, text: &'a str) -> Tokens<'a> {
        let lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r'))).collect();
        Tokens { path, lines, line: 0, cells: Vec::new(), cell: 0 }
    }

    fn syntax(&self, line: usize, column: usize, expected: &str, found: &str) -> BvhError {
        BvhError::Syntax { path: self.path.to_path_buf(), line, column, expected: expected.into(), found: found.into() }
    }

    fn next(&mut self) -> Option<(&'a str, usize, usize)> {
        while self.cell >= self.cells.len() {
            let (_, l) = *self.lines.get(self.line)?;
            self.cells = cells(l);
            self.cell = 0;
            self.line += 1;
        }
        let (col, tok) = self.cells[self.cell];
        self.cell += 1;
        Some((tok, self.lines[self.line - 1].0, col))
    }

    fn next_or(&mut self, section: &'static str) -> Result<(&'a str, usize, usize), BvhError> {
        self.next().ok_or(BvhError::Truncated { path: self.path.to_path_buf(), section })
    }

    fn expect_word(&mut self, word: &str) -> Result<(), BvhError> {
        let (tok, line, column) = self.next_or("the hierarchy")?;
        if tok.eq_ignore_ascii_case(word) {
            Ok(())
        } else {
            Err(self.syntax(line, column, word, tok))
        }
    }

    fn number(&mut self) -> Result<f64, BvhError> {
        let (tok, line, column) = self.next_or("the hierarchy")?;
        tok.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| self.syntax(line, column, "a number", tok))
    }

    /// The rest of the current line as one string (a joint name may hold spaces).
    fn rest_of_line(&mut self) -> String {
        let rest: Vec<&str> = self.cells[self.cell..].iter().map(|c| c.1).collect();
        self.cell = self.cells.len();
        rest.join(" ")
    }

    /// The lines after the current one that hold anything, with their numbers.
    fn remaining_lines(&mut self) -> Vec<(usize, &'a str)> {
        let rest = self.lines[self.line..].iter().filter(|(_, l)| !l.trim().is_empty()).copied().collect();
        self.line = self.lines.len();
        rest
    }
}

/// A name other programs can read as one token: blanks and braces become `_` (`rib cage` →
/// `rib_cage`), an empty name `joint`.
pub fn file_name_token(name: &str) -> String {
    let t: String = name.chars().map(|c| if c.is_whitespace() || "{}#".contains(c) { '_' } else { c }).collect();
    if t.is_empty() {
        "joint".into()
    } else {
        t
    }
}

/// The BVH of one character: root with six channels, three rotations on each other joint, the
/// last marker as End Site. Rotations in degrees, `Zrotation Xrotation Yrotation` (Rz·Rx·Ry):
/// planar motion about Z (X and Y are zero); a 3-D character's rotations as those Cardan
/// angles, each series unwrapped (no jump over 180° between frames).
pub fn from_character(c: &Character) -> Result<Bvh, crate::CharacterError> {
    c.check()?;
    let sk = &c.skeleton;
    let m = &c.motion;
    let last = sk.joints.len() - 1;
    let rot = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    let joints = sk.joints[..last]
        .iter()
        .enumerate()
        .map(|(k, j)| BvhJoint {
            name: file_name_token(&j.name),
            parent: k.checked_sub(1),
            offset: j.rest_offset_m,
            channels: if k == 0 {
                [Channel::Xposition, Channel::Yposition, Channel::Zposition].into_iter().chain(rot).collect()
            } else {
                rot.to_vec()
            },
            end_site: (k == last - 1).then(|| sk.joints[last].rest_offset_m),
        })
        .collect();
    // Per joint, per frame: Z, X, Y degrees.
    let angles: Vec<Vec<[f64; 3]>> = match &m.rotation_3d {
        Some(r3) => r3.iter().map(|series| zxy_degrees(series)).collect(),
        None => m.rotation_rad.iter().map(|r| r.iter().map(|a| [a.to_degrees(), 0.0, 0.0]).collect()).collect(),
    };
    let frames = (0..m.n_frames())
        .map(|i| {
            let mut row = Vec::with_capacity(6 + 3 * (last - 1));
            row.extend_from_slice(&m.root_m[i]);
            for a in &angles {
                row.extend_from_slice(&a[i]);
            }
            row
        })
        .collect();
    Ok(Bvh { joints, frame_time_s: 1.0 / m.sample_rate_hz, frames })
}

/// Quaternions `[x, y, z, w]` as BVH's `Zrotation Xrotation Yrotation` degrees (intrinsic
/// Z-X-Y), continuous from frame to frame: of the two triples that give each rotation, (a, b,
/// c) and (a + 180°, 180° − b, c + 180°), the one nearer the last frame's, each angle moved by
/// whole turns to be nearest too (so an X passing ±90° does not make Z and Y jump by 180°).
fn zxy_degrees(series: &[[f64; 4]]) -> Vec<[f64; 3]> {
    use std::f64::consts::{PI, TAU};
    let zxy = kinanim_kinematics::euler::Sequence::ZXY;
    let mut last: Option<[f64; 3]> = None;
    series
        .iter()
        .map(|q| {
            let r = crate::quaternion(*q).to_rotation_matrix();
            let m = r.matrix();
            let rows: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
            let [a, b, c] = kinanim_kinematics::euler::angles(&rows, zxy, 0.0).rad;
            let chosen = match last {
                None => [a, b, c],
                Some(p) => {
                    let near = |t: [f64; 3]| -> [f64; 3] {
                        std::array::from_fn(|k| t[k] - TAU * ((t[k] - p[k]) / TAU).round())
                    };
                    let (u, v) = (near([a, b, c]), near([a + PI, PI - b, c + PI]));
                    let dist = |t: &[f64; 3]| (0..3).map(|k| (t[k] - p[k]).abs()).sum::<f64>();
                    if dist(&v) < dist(&u) {
                        v
                    } else {
                        u
                    }
                }
            };
            last = Some(chosen);
            chosen.map(f64::to_degrees)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (review): each angle unwrapped alone jumped Z and Y by 180° where X passed
    /// ±90°. A turn about a tilted axis taking X through 90° gives continuous angles, each
    /// frame's Rz·Rx·Ry still the rotation.
    #[test]
    fn zxy_angles_stay_continuous_through_x_at_90_degrees() {
        use nalgebra::{UnitQuaternion, Vector3};
        // Rz(0.3) · Rx(θ) · Ry(0.2) with θ from 0 to 150° (never exactly 90°): its Z-X-Y angles
        // are (0.3, θ, 0.2) all along; the principal range alone would jump to (0.3 + π, π − θ,
        // 0.2 + π) past 90°.
        let (z, y) = (
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2),
        );
        let thetas: Vec<f64> = (0..200).map(|i| (150.0 * i as f64 / 199.0 + 0.01).to_radians()).collect();
        let qs: Vec<UnitQuaternion<f64>> =
            thetas.iter().map(|t| z * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), *t) * y).collect();
        let stored: Vec<[f64; 4]> = qs.iter().map(|q| [q.i, q.j, q.k, q.w]).collect();
        let deg = zxy_degrees(&stored);
        for (d, t) in deg.iter().zip(&thetas) {
            // Near the lock (within 1°) the split between Z and Y is ill-conditioned.
            if (t.to_degrees() - 90.0).abs() > 1.0 {
                assert!(
                    (d[0] - 0.3f64.to_degrees()).abs() < 1e-6 && (d[1] - t.to_degrees()).abs() < 1e-6,
                    "{d:?} at θ {t}"
                );
            }
        }
        for (i, (d, q)) in deg.iter().zip(&qs).enumerate() {
            let r = kinanim_kinematics::euler::matrix(d.map(f64::to_radians), kinanim_kinematics::euler::Sequence::ZXY);
            let m = q.to_rotation_matrix();
            for a in 0..3 {
                for b in 0..3 {
                    // Rotation matrices composed in double precision.
                    assert!((r[a][b] - m[(a, b)]).abs() < 1e-9, "frame {i}");
                }
            }
            if i > 0 {
                let step = (0..3).map(|k| (d[k] - deg[i - 1][k]).abs()).fold(0.0, f64::max);
                // 3 rad over 199 frames is 0.86° a frame about the axis; near the lock the
                // Cardan angles move faster, but never by half a turn.
                assert!(step < 20.0, "frame {i}: a jump of {step}°");
            }
        }
    }
}
