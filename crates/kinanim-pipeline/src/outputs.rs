//! Writing a command's outputs. Every output is planned and checked before the first is written
//! ([`crate::inputs::check_outputs`]: no input is ever overwritten, no two outputs share a path,
//! nothing stands in a folder's way), folders are created, and each file goes through a
//! temporary file and a rename ([`kinanim_io::write_atomic`]). A shard's manifest is written
//! last, so a shard that stopped half-way cannot be merged as if it had finished.

use std::path::{Path, PathBuf};

use crate::analysis::InputError;
use crate::batch::Batch;
use crate::shard::{Manifest, Merged, Shard, SummaryPart, MANIFEST};

/// Why outputs could not be written. [`OutputError::Input`] is the input's fault (a planned
/// output would overwrite an input, say); the others are the machine's.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{0}")]
    Input(#[from] InputError),
    #[error("{0}")]
    Write(#[from] kinanim_io::WriteError),
    #[error("{}: cannot create folder: {reason}", path.display())]
    Folder { path: PathBuf, reason: String },
    #[error("{}: cannot remove the old manifest: {source}", path.display())]
    StaleManifest { path: PathBuf, source: std::io::Error },
    #[error("cannot serialize {}: {source}", path.display())]
    Json { path: PathBuf, source: serde_json::Error },
}

/// Creates an output folder and its parents; a file in the way is an error saying so.
pub fn create_folder(path: &Path) -> Result<(), OutputError> {
    if path.exists() && !path.is_dir() {
        return Err(OutputError::Folder { path: path.to_path_buf(), reason: "a file is in the way".into() });
    }
    std::fs::create_dir_all(path).map_err(|e| OutputError::Folder { path: path.to_path_buf(), reason: e.to_string() })
}

/// Creates the folder a file goes into (none for a bare file name).
fn create_parent(path: &Path) -> Result<(), OutputError> {
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(parent) => create_folder(parent),
        None => Ok(()),
    }
}

/// `value` as pretty JSON and a newline ([`crate::json_file`]), written atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), OutputError> {
    let bytes = crate::json_file(value).map_err(|source| OutputError::Json { path: path.to_path_buf(), source })?;
    Ok(kinanim_io::write_atomic(path, &bytes)?)
}

/// One shard of a run: which shard, and the command line every shard of the run shares (the
/// options without `--shard` and `--out`), recorded in the manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct ShardRun {
    pub shard: Shard,
    pub options: Vec<String>,
}

/// Before a shard analyses anything, its folder loses a previous run's manifest.
pub fn drop_stale_manifest(out: &Path) -> Result<(), OutputError> {
    let path = out.join(MANIFEST);
    match std::fs::remove_file(&path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(OutputError::StaleManifest { path, source }),
    }
}

/// `analyze --out DIR`: `<name>.json` and `<name>.angles.csv` per analysed trial and the
/// session summary; with a shard, its manifest. The folder is made even when no trial analysed
/// (a shard whose files all failed still writes its summary rows).
pub fn write_analyses(batch: &Batch, out: &Path, model: &str, shard: Option<&ShardRun>) -> Result<(), OutputError> {
    let mut outputs = Vec::new();
    for a in &batch.analyses {
        let name = batch.output_name(&a.path);
        let shown = a.path.display().to_string();
        outputs.push((out.join(format!("{}.json", name.display())), shown.clone()));
        outputs.push((out.join(format!("{}.angles.csv", name.display())), shown));
    }
    outputs.push((out.join("session_summary.csv"), "the session summary".to_string()));
    crate::inputs::check_outputs(&batch.files, model, &outputs)?;
    create_folder(out)?;
    // Every file written as it is computed (a long trial's JSON is never held whole), then
    // all flushed to the disk at once (`write_atomic_all_with`): one flush for a session
    // instead of two per trial.
    let rows = crate::batch::summary_rows(batch);
    let summary = crate::batch::summary_text(&rows).into_bytes();
    let mut files: Vec<(PathBuf, kinanim_io::FileWriter)> = Vec::with_capacity(outputs.len());
    for (a, pair) in batch.analyses.iter().zip(outputs.chunks(2)) {
        create_parent(&pair[0].0)?;
        files.push((
            pair[0].0.clone(),
            Box::new(move |w: &mut dyn std::io::Write| {
                serde_json::to_writer_pretty(&mut *w, &a.report())?;
                w.write_all(b"\n")
            }),
        ));
        files.push((pair[1].0.clone(), Box::new(move |w: &mut dyn std::io::Write| a.write_angles_csv(w))));
    }
    files.push((out.join("session_summary.csv"), Box::new(|w: &mut dyn std::io::Write| w.write_all(&summary))));
    kinanim_io::write_atomic_all_with(&files)?;
    if let Some(run) = shard {
        let written: Vec<PathBuf> = outputs[..2 * batch.analyses.len()].iter().map(|o| o.0.clone()).collect();
        let summary =
            SummaryPart { file: "session_summary.csv".into(), header: crate::batch::SUMMARY_HEADER.into(), rows };
        write_manifest(out, "analyze", run, batch, &written, Some(summary))?;
    }
    Ok(())
}

/// `export`: the built files (checked, then written, `wrote` told of each); with a shard, its
/// manifest in `out`.
pub fn write_exports(
    batch: &Batch,
    exports: &crate::export::Exports,
    model: &str,
    shard: Option<(&ShardRun, &Path)>,
    wrote: &mut dyn FnMut(&Path),
) -> Result<(), OutputError> {
    if !exports.folder.as_os_str().is_empty() {
        create_folder(&exports.folder)?;
    }
    let label = |p: &Path| match p.extension() {
        Some(e) => format!("the .{} export", e.to_string_lossy()),
        None => "the export".to_string(),
    };
    let planned: Vec<(PathBuf, String)> = exports.files.iter().map(|(p, _)| (p.clone(), label(p))).collect();
    crate::inputs::check_outputs(&batch.files, model, &planned)?;
    for (path, bytes) in &exports.files {
        create_parent(path)?;
        kinanim_io::write_atomic(path, bytes)?;
        wrote(path);
    }
    if let Some((run, out)) = shard {
        let written: Vec<PathBuf> = exports.files.iter().map(|f| f.0.clone()).collect();
        write_manifest(out, "export", run, batch, &written, None)?;
    }
    Ok(())
}

/// A shard's manifest, written last into its folder.
fn write_manifest(
    out: &Path,
    command: &str,
    run: &ShardRun,
    batch: &Batch,
    outputs: &[PathBuf],
    summary: Option<SummaryPart>,
) -> Result<(), OutputError> {
    let outputs = outputs
        .iter()
        .map(|p| {
            crate::shard::relative(p, out).ok_or_else(|| InputError::Usage {
                path: p.clone(),
                message: "a shard's output names must be UTF-8 (the manifest is JSON)".into(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let manifest = Manifest {
        kinanim_shard: 1,
        command: command.into(),
        options: run.options.clone(),
        shard: run.shard.index(),
        of: run.shard.of(),
        inputs: batch.files.iter().map(|f| f.display().to_string()).collect(),
        outputs,
        summary,
    };
    write_json(&out.join(MANIFEST), &manifest)
}

/// `merge`: the merged files into `out`. The shards' own files and the run's inputs are
/// inputs here: never overwritten.
pub fn write_merged(merged: &Merged, shards: &[PathBuf], out: &Path) -> Result<(), OutputError> {
    let planned: Vec<(PathBuf, String)> =
        merged.files.iter().map(|(p, _)| (out.join(p), "the merged outputs".to_string())).collect();
    let mut inputs: Vec<PathBuf> = merged.inputs.iter().map(PathBuf::from).collect();
    for d in shards {
        inputs.push(d.join(MANIFEST));
        inputs.extend(merged.files.iter().map(|(p, _)| d.join(p)).filter(|p| p.exists()));
    }
    kinanim_io::check_outputs(&inputs, &planned).map_err(InputError::Output)?;
    create_folder(out)?;
    for (rel, bytes) in &merged.files {
        let path = out.join(rel);
        create_parent(&path)?;
        kinanim_io::write_atomic(&path, bytes)?;
    }
    Ok(())
}

/// `coord --out DIR`: session.csv, session.json, coord.json and the index plots (SVG and PNG).
pub fn write_coordination(
    batch: &Batch,
    model: &str,
    out: &Path,
    coordination: &crate::session::Coordination,
    json: &crate::session::CoordJson,
) -> Result<(), OutputError> {
    let mut planned: Vec<(PathBuf, String)> =
        ["session.csv", "session.json", "coord.json"].iter().map(|n| (out.join(n), n.to_string())).collect();
    let plots = crate::view::coord_plots(&coordination.blocks);
    for (name, _) in &plots {
        for e in ["svg", "png"] {
            planned.push((out.join(format!("{name}.{e}")), format!("{name}.{e}")));
        }
    }
    crate::inputs::check_outputs(&batch.files, model, &planned)?;
    create_folder(out)?;
    kinanim_io::write_atomic(&out.join("session.csv"), crate::session::session_csv(&coordination.rows).as_bytes())?;
    write_json(&out.join("session.json"), &coordination.rows)?;
    write_json(&out.join("coord.json"), json)?;
    for (name, p) in &plots {
        kinanim_io::write_atomic(&out.join(format!("{name}.svg")), p.to_svg().as_bytes())?;
        let (w, h) = kinanim_render::plot::SVG_SIZE;
        kinanim_io::write_atomic(&out.join(format!("{name}.png")), &p.to_png(w, h))?;
    }
    Ok(())
}
