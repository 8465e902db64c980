//! The files `kinanim export` writes for a batch: BVH, ASF + AMC, one .glb, or the processed
//! markers as C3D or TRC, all built in memory before anything is written.

use std::path::{Path, PathBuf};

use kinanim_core::LengthUnit;

use crate::analysis::InputError;
use crate::batch::Batch;

/// What to export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    Bvh,
    Asf,
    Glb,
    C3d,
    Trc,
}

impl ExportFormat {
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Bvh => "bvh",
            ExportFormat::Asf => "asf",
            ExportFormat::Glb => "glb",
            ExportFormat::C3d => "c3d",
            ExportFormat::Trc => "trc",
        }
    }
}

impl std::str::FromStr for ExportFormat {
    type Err = String;
    /// `bvh`, `asf`, `glb`, `c3d` or `trc`.
    fn from_str(s: &str) -> Result<ExportFormat, String> {
        let all = [ExportFormat::Bvh, ExportFormat::Asf, ExportFormat::Glb, ExportFormat::C3d, ExportFormat::Trc];
        let lower = s.to_ascii_lowercase();
        all.into_iter()
            .find(|f| f.extension() == lower)
            .ok_or_else(|| format!("{s:?}: expected bvh, asf, glb, c3d or trc"))
    }
}

/// How and where.
#[derive(Clone, Debug)]
pub struct ExportOptions {
    pub format: ExportFormat,
    /// The .glb's layout of several trials.
    pub layout: kinanim_export::gltf::Layout,
    /// The .glb gets a node per marker too.
    pub markers: bool,
    /// A file (for a single output with the format's extension) or a folder; none: the
    /// working folder.
    pub out: Option<PathBuf>,
}

/// What can go wrong building the exports.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{0}")]
    Input(#[from] InputError),
    #[error("{0}")]
    Gltf(#[from] kinanim_export::GltfError),
    #[error("{0}")]
    Write(#[from] kinanim_io::WriteError),
}

impl ExportOptions {
    /// Refuses what a sharded export cannot be: a .glb (one file of every trial) or an `out`
    /// that is a file rather than a folder.
    pub fn check_shard(&self, sharded: bool) -> Result<(), InputError> {
        let usage = |path: &str, message: &str| Err(InputError::Usage { path: path.into(), message: message.into() });
        if sharded && self.format == ExportFormat::Glb {
            return usage(
                "--shard",
                "a .glb holds every trial in one file: export it from the whole session, not by shards",
            );
        }
        if sharded && self.out.as_ref().and_then(|o| o.extension()).is_some_and(|e| !e.is_empty()) {
            return usage(
                "--out",
                "with --shard, --out is a folder (each shard writes its trials and a manifest there)",
            );
        }
        Ok(())
    }
}

/// The exports of a batch: the folder they go in and every file's path and bytes.
#[derive(Clone, Debug)]
pub struct Exports {
    pub folder: PathBuf,
    pub files: Vec<(PathBuf, Vec<u8>)>,
    pub warnings: Vec<String>,
}

/// Builds every export of the batch in memory, named as the batch names its outputs.
pub fn build_exports(batch: &Batch, options: &ExportOptions) -> Result<Exports, ExportError> {
    let analyses = &batch.analyses;
    let ext = options.format.extension();
    // Where each output goes: a named file for one output, else a folder.
    let single_output = options.format == ExportFormat::Glb || analyses.len() == 1;
    let out_is_file = options.out.as_ref().is_some_and(|o| {
        single_output && o.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case(ext))
    });
    let folder = match (&options.out, out_is_file) {
        (Some(o), false) => o.clone(),
        (Some(o), true) => o.parent().map(Path::to_path_buf).unwrap_or_default(),
        (None, _) => PathBuf::from("."),
    };
    let named = |stem: &str, e: &str| -> PathBuf {
        match (&options.out, out_is_file) {
            (Some(o), true) if e == ext => o.clone(),
            (Some(o), true) => o.with_extension(e),
            _ => folder.join(format!("{stem}.{e}")),
        }
    };
    let stem = |p: &Path| batch.output_name(p).display().to_string();
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut warnings = Vec::new();
    match options.format {
        ExportFormat::Glb => {
            let characters: Vec<_> = analyses.iter().map(|a| a.character()).collect::<Result<_, _>>()?;
            let glb = kinanim_export::gltf::GlbOptions {
                layout: options.layout,
                markers: options.markers,
                target: crate::analysis::session_target(analyses),
                ..kinanim_export::gltf::GlbOptions::default()
            };
            let bytes = kinanim_export::gltf::to_glb(&characters, &glb)?;
            let name = if analyses.len() == 1 { stem(&analyses[0].path) } else { "kinanim".to_string() };
            files.push((named(&name, "glb"), bytes));
        }
        ExportFormat::Bvh => {
            for a in analyses.iter() {
                let bvh = kinanim_export::bvh::from_character(&a.character()?)
                    .map_err(|e| InputError::Usage { path: a.path.clone(), message: e.to_string() })?;
                files.push((named(&stem(&a.path), "bvh"), bvh.to_text().into_bytes()));
            }
        }
        ExportFormat::Asf => {
            for a in analyses.iter() {
                let asf_path = named(&stem(&a.path), "asf");
                let asf_name = asf_path.file_name().and_then(|n| n.to_str()).unwrap_or("trial.asf").to_string();
                let (asf, amc) =
                    kinanim_export::asf::from_character(&a.character()?, &asf_name, a.trial.sample_rate_hz)
                        .map_err(|e| InputError::Usage { path: a.path.clone(), message: e.to_string() })?;
                files.push((asf_path.clone(), asf.into_bytes()));
                files.push((asf_path.with_extension("amc"), amc.into_bytes()));
            }
        }
        ExportFormat::C3d | ExportFormat::Trc => {
            for a in analyses.iter() {
                let path = named(&stem(&a.path), ext);
                let bytes = if options.format == ExportFormat::C3d {
                    kinanim_io::c3d_write::check(&a.trial).map_err(|what| kinanim_io::WriteError::Unsupported {
                        path: path.clone(),
                        format: "C3D",
                        what,
                    })?;
                    kinanim_io::c3d_write::to_bytes(&a.trial)
                } else {
                    if let Some((up, _)) = a.trial.up_axis.clone().filter(|(u, _)| *u != kinanim_core::SignedAxis::Y) {
                        warnings.push(format!(
                            "{}: the trial's up axis is {up}, but TRC files are read as Y up (OpenSim): analyse the \
                             TRC with --plane, or export .c3d, which keeps the up axis",
                            path.display()
                        ));
                    }
                    kinanim_io::trc::to_bytes_named(
                        &a.trial,
                        LengthUnit::Metre,
                        path.file_name().and_then(|n| n.to_str()).unwrap_or("kinanim.trc"),
                    )
                };
                files.push((path, bytes));
            }
        }
    }
    Ok(Exports { folder, files, warnings })
}
