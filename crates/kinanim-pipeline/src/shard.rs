//! Beyond one machine: a run split into shards (`--shard I/N`), each analysing a deterministic
//! part of the inputs, and [`merge`] joining the shards' folders into what one unsharded run
//! writes, byte for byte.
//!
//! - The partition: the inputs as the whole run lists them ([`crate::inputs::expand_inputs`]:
//!   command-line order, folders sorted), file k (0-based) in shard `k mod N + 1` — round robin,
//!   so shards of a study sorted by subject get a share of every subject's sizes.
//! - Names: every output is named from the whole run's input list
//!   ([`crate::inputs::output_names`] over all the inputs), so a shard names a trial as the
//!   whole run would.
//! - Each shard's folder holds its outputs, its rows of the session summary (in the whole run's
//!   order) and a manifest, [`MANIFEST`] (JSON: the shard, the count, every input of the run,
//!   the outputs it wrote, its summary rows by input index). `merge` checks that the shards are
//!   one run's 1..N, each once, and copies the outputs and the joined summary.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The manifest's file name in a shard's folder.
pub const MANIFEST: &str = "kinanim-shard.json";

/// One shard of N (1-based), from `I/N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    index: usize,
    of: usize,
}

impl Shard {
    /// `index` in 1..=`of`.
    pub fn new(index: usize, of: usize) -> Option<Shard> {
        (of >= 1 && (1..=of).contains(&index)).then_some(Shard { index, of })
    }
    pub fn index(self) -> usize {
        self.index
    }
    pub fn of(self) -> usize {
        self.of
    }
    /// Whether the k-th input (0-based, in the whole run's order) is this shard's.
    pub fn owns(self, k: usize) -> bool {
        k % self.of + 1 == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("{s:?}: expected I/N with 1 ≤ I ≤ N (e.g. 2/8)");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (i, n) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        Shard::new(i, n).ok_or_else(bad)
    }
}

/// What a shard's folder says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The manifest's format, 1.
    pub kinanim_shard: u32,
    /// `analyze` or `export`.
    pub command: String,
    /// The run's options (its command line without `--shard` and `--out`): shards of one run
    /// share them, so a shard analysed with other settings is refused.
    pub options: Vec<String>,
    pub shard: usize,
    pub of: usize,
    /// Every input of the whole run, in its order, as given.
    pub inputs: Vec<String>,
    /// The files this shard wrote, relative to its folder, in the order written.
    pub outputs: Vec<String>,
    /// The summary file's name and its header (analyze: `session_summary.csv`).
    pub summary: Option<SummaryPart>,
}

/// A shard's rows of a session summary: the header and (input index, row) pairs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryPart {
    pub file: String,
    pub header: String,
    pub rows: Vec<(usize, String)>,
}

/// What can go wrong merging.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("{}: {message}", path.display())]
    Shard { path: PathBuf, message: String },
    #[error("{}: cannot read: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Write(#[from] kinanim_io::WriteError),
}

/// The merged run: every file's path (relative to the output folder) and bytes, summary last.
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    pub command: String,
    pub shards: usize,
    /// The run's inputs (never to be overwritten by the merge).
    pub inputs: Vec<String>,
    pub files: Vec<(PathBuf, Vec<u8>)>,
}

/// Reads the shards' folders and joins them (nothing is written: see [`Merged::files`]).
pub fn merge(dirs: &[PathBuf]) -> Result<Merged, MergeError> {
    let mut manifests: Vec<(PathBuf, Manifest)> = Vec::new();
    for d in dirs {
        let path = d.join(MANIFEST);
        let bytes = std::fs::read(&path).map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => MergeError::Shard {
                path: path.clone(),
                message: "no manifest: not a shard's folder, or its shard has not finished (or failed)".into(),
            },
            _ => MergeError::Io { path: path.clone(), source },
        })?;
        let m: Manifest = serde_json::from_slice(&bytes).map_err(|e| MergeError::Shard {
            path: path.clone(),
            message: format!("not a kinanim shard manifest: {e}"),
        })?;
        if m.kinanim_shard != 1 {
            return Err(MergeError::Shard {
                path,
                message: format!("manifest format {} (this kinanim reads 1)", m.kinanim_shard),
            });
        }
        manifests.push((d.clone(), m));
    }
    let Some((first_dir, first)) = manifests.first().cloned() else {
        return Err(MergeError::Shard { path: PathBuf::from("merge"), message: "no shard folders given".into() });
    };
    let mut seen = vec![None::<PathBuf>; first.of];
    for (d, m) in &manifests {
        let here = d.join(MANIFEST);
        if m.of != first.of || m.inputs != first.inputs || m.command != first.command || m.options != first.options {
            return Err(MergeError::Shard {
                path: here,
                message: format!(
                    "not a shard of the same run as {} ({} {} of {} over {} inputs with {:?}, against {} {} of {} over {} \
                     with {:?})",
                    first_dir.display(),
                    m.command,
                    m.shard,
                    m.of,
                    m.inputs.len(),
                    m.options.join(" "),
                    first.command,
                    first.shard,
                    first.of,
                    first.inputs.len(),
                    first.options.join(" ")
                ),
            });
        }
        match seen.get_mut(m.shard.wrapping_sub(1)) {
            Some(slot @ None) => *slot = Some(d.clone()),
            Some(Some(other)) => {
                return Err(MergeError::Shard {
                    path: here,
                    message: format!("shard {}/{} given twice (also {})", m.shard, m.of, other.display()),
                })
            }
            None => return Err(MergeError::Shard { path: here, message: format!("shard {} of {}", m.shard, m.of) }),
        }
    }
    if let Some(k) = seen.iter().position(Option::is_none) {
        return Err(MergeError::Shard {
            path: first_dir.join(MANIFEST),
            message: format!("shard {}/{} is missing", k + 1, first.of),
        });
    }
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut rows: Vec<(usize, String)> = Vec::new();
    let mut summary: Option<(String, String)> = None;
    // Shards in order 1..N, each one's outputs as it wrote them.
    let mut ordered = manifests.clone();
    ordered.sort_by_key(|(_, m)| m.shard);
    for (d, m) in &ordered {
        for rel in &m.outputs {
            let rel_path = PathBuf::from(rel);
            if rel_path.is_absolute() || rel_path.components().any(|c| matches!(c, std::path::Component::ParentDir)) {
                return Err(MergeError::Shard {
                    path: d.join(MANIFEST),
                    message: format!("output {rel:?} is outside the shard's folder"),
                });
            }
            let path = d.join(&rel_path);
            let bytes = std::fs::read(&path).map_err(|source| MergeError::Io { path: path.clone(), source })?;
            files.push((rel_path, bytes));
        }
        if let Some(s) = &m.summary {
            summary.get_or_insert_with(|| (s.file.clone(), s.header.clone()));
            rows.extend(s.rows.iter().cloned());
        }
    }
    if files.is_empty() && rows.iter().all(|r| r.1.contains(",error,")) {
        // The unsharded run writes nothing when every input fails.
        return Err(MergeError::Shard {
            path: first_dir.join(MANIFEST),
            message: "every input of the run failed in its shard: nothing to merge (see the shards' summaries)".into(),
        });
    }
    if let Some((file, header)) = summary {
        rows.sort_by_key(|r| r.0);
        let mut text = header;
        for (_, r) in rows {
            text.push_str(&r);
        }
        files.push((PathBuf::from(file), text.into_bytes()));
    }
    // The whole run's order: per-trial outputs by the shard that wrote them interleave; sort
    // by path so the listing is the same however the shards were cut.
    files.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(Merged { command: first.command, shards: first.of, inputs: first.inputs, files })
}

/// The indices (in `all`) a shard analyses.
pub fn selection(all: &[PathBuf], shard: Option<Shard>) -> Vec<usize> {
    (0..all.len()).filter(|&k| shard.is_none_or(|s| s.owns(k))).collect()
}

/// The relative path of `path` under `dir` for a manifest (`/` separators on Windows too);
/// `None` for a name that is not UTF-8 (a manifest is JSON).
pub fn relative(path: &Path, dir: &Path) -> Option<String> {
    let rel = path.strip_prefix(dir).unwrap_or(path).to_str()?;
    Some(if cfg!(windows) { rel.replace('\\', "/") } else { rel.to_string() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_inputs() {
        let all: Vec<PathBuf> = (0..10).map(|k| PathBuf::from(format!("t{k}"))).collect();
        let mut covered = Vec::new();
        for i in 1..=3 {
            covered.extend(selection(&all, Some(Shard::new(i, 3).unwrap())));
        }
        covered.sort();
        assert_eq!(covered, (0..10).collect::<Vec<_>>());
        assert_eq!("2/8".parse::<Shard>(), Ok(Shard { index: 2, of: 8 }));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
