//! Which files a run reads and what it names its outputs: folders expanded to trials (never
//! its own outputs), output names that do not collide, outputs that never overwrite an input.

use std::path::{Path, PathBuf};

use crate::InputError;

/// Files named on the command line, folders expanded to their trial files (sorted).
///
/// A folder scan passes over the files kinanim writes as outputs (their first line is
/// `# kinanim angles`, `# kinanim summary`, `# kinanim session` or `# kinanim filter`), so a run
/// whose `--out` is its input folder does not read its own outputs back as trials. A file named
/// twice (the same file by any path) is analysed once.
pub fn expand_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, InputError> {
    let mut files = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let entries = std::fs::read_dir(p)
                .map_err(|e| InputError::Usage { path: p.clone(), message: format!("cannot list folder: {e}") })?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && kinanim_io::Format::from_path(f).is_some() && !is_kinanim_output(f))
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(InputError::Usage {
                    path: p.clone(),
                    message: "no .csv, .txt, .trc, .c3d or .kva trial files in this folder".into(),
                });
            }
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    let mut seen = std::collections::HashSet::new();
    files.retain(|f| seen.insert(std::fs::canonicalize(f).unwrap_or_else(|_| f.clone())));
    Ok(files)
}

/// Whether a file is one kinanim wrote as an output (not a trial): its first line says so.
pub fn is_kinanim_output(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 32];
    let n = std::fs::File::open(path).and_then(|mut f| f.read(&mut head)).unwrap_or(0);
    let text = String::from_utf8_lossy(&head[..n]);
    ["angles", "summary", "session", "filter"].iter().any(|w| text.starts_with(&format!("# kinanim {w}")))
}

/// Output names (without extension, relative to the output folder) for input files: the file's
/// stem; where stems collide, inputs from one folder keep their extension (`t.csv`, `t.trc`) and
/// inputs from different folders go in subfolders named by their path below the colliding
/// files' common folder (`d1/trial`, `d2/trial`). The name depends only on the files it collides
/// with, not on the order, the threads, or the rest of the batch.
pub fn output_names(files: &[PathBuf]) -> Vec<PathBuf> {
    let abs: Vec<PathBuf> =
        files.iter().map(|f| normalized(&std::path::absolute(f).unwrap_or_else(|_| f.clone()))).collect();
    let stems: Vec<String> = files.iter().map(|f| stem(f)).collect();
    (0..files.len())
        .map(|i| {
            let clash: Vec<usize> =
                (0..files.len()).filter(|&j| j != i && stems[j] == stems[i] && abs[j] != abs[i]).collect();
            if clash.is_empty() {
                return PathBuf::from(&stems[i]);
            }
            let dir = |k: usize| abs[k].parent().map(Path::to_path_buf).unwrap_or_default();
            let same_folder = clash.iter().any(|&j| dir(j) == dir(i));
            let name = if same_folder {
                files[i].file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| stems[i].clone())
            } else {
                stems[i].clone()
            };
            let mut common = dir(i);
            for &j in &clash {
                let d = dir(j);
                while !d.starts_with(&common) {
                    if !common.pop() {
                        break;
                    }
                }
            }
            let rel = dir(i).strip_prefix(&common).map(Path::to_path_buf).unwrap_or_default();
            rel.join(name)
        })
        .collect()
}

/// Refuses, before anything is written, outputs that are inputs, devices or written twice.
/// `model` is the `--model` given: a model file is an input too.
pub fn check_outputs(files: &[PathBuf], model: &str, outputs: &[(PathBuf, String)]) -> Result<(), InputError> {
    let mut inputs = files.to_vec();
    if !["arm5", "ball", "auto"].iter().any(|m| model.eq_ignore_ascii_case(m)) {
        inputs.push(PathBuf::from(model));
    }
    kinanim_io::check_outputs(&inputs, outputs).map_err(InputError::Output)
}

/// `path` with `.` and `..` resolved lexically (`/a/b/../c` → `/a/c`), so names built from it
/// never climb out of the output folder.
fn normalized(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

pub fn stem(path: &Path) -> String {
    path.file_stem().and_then(|s| s.to_str()).unwrap_or("trial").to_string()
}

/// A trial from any file kinanim reads: the trial formats, and a BVH's joints and End Sites as
/// markers (its unit stated by `read.units`, else cm with a warning).
pub fn read_any(path: &Path, read: &kinanim_io::ReadOptions) -> Result<kinanim_core::Trial, InputError> {
    let is_bvh = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("bvh"));
    if !is_bvh {
        return Ok(kinanim_io::read_trial(path, read)?);
    }
    let usage = |message: String| InputError::Usage { path: path.to_path_buf(), message };
    let bytes = kinanim_io::read_regular_file(path)?;
    let text = String::from_utf8(bytes)
        .map_err(|e| usage(format!("byte {}: not UTF-8 text", e.utf8_error().valid_up_to())))?;
    let bvh = kinanim_export::bvh::Bvh::parse(path, &text).map_err(|e| usage(e.to_string()))?;
    let unit = read.units.unwrap_or(kinanim_core::LengthUnit::Centimetre);
    let mut trial = bvh.to_trial(unit).map_err(|e| usage(e.to_string()))?;
    if read.units.is_none() {
        trial.warnings.push("BVH does not state its length unit: read as cm (give --units)".into());
    }
    if let Some(r) = read.rate_hz {
        trial.sample_rate_hz = r;
    }
    Ok(trial)
}

/// Warnings for writing `trial` to `output`: a TRC is read back as Y up (OpenSim), so a trial
/// with another up axis would lose it.
pub fn conversion_warnings(trial: &kinanim_core::Trial, output: &Path) -> Vec<String> {
    let to_trc = kinanim_io::Format::from_path(output) == Some(kinanim_io::Format::Trc);
    match &trial.up_axis {
        Some((up, _)) if to_trc && *up != kinanim_core::SignedAxis::Y => vec![format!(
            "the trial's up axis is {up}, but TRC files are read as Y up (OpenSim): analyse the TRC with \
             --plane, or convert to .csv or .c3d, which keep the up axis"
        )],
        _ => Vec::new(),
    }
}
