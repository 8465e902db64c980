//! A batch of trial files analysed together: in parallel, in input order whatever the thread
//! count, the failures set aside with their errors.

use std::path::{Path, PathBuf};

use crate::analysis::{analyze_file, Analysis, AnalyzeSettings, InputError};

/// The analyses of a batch of files, in input order, and the files that failed.
pub struct Batch {
    pub analyses: Vec<Analysis>,
    pub failures: Vec<(PathBuf, InputError)>,
    pub total: usize,
    /// Every input file, in input order.
    pub files: Vec<PathBuf>,
    /// Their output names ([`crate::inputs::output_names`] of `files`), computed once.
    names: Vec<PathBuf>,
}

impl Batch {
    /// The output name of an input file (see [`crate::inputs::output_names`]), from every file of the batch,
    /// failed ones included, so a failing file changes no other's name.
    pub fn output_name(&self, path: &Path) -> PathBuf {
        self.files
            .iter()
            .position(|f| f == path)
            .and_then(|k| self.names.get(k).cloned())
            .unwrap_or_else(|| PathBuf::from(crate::inputs::stem(path)))
    }

    /// The batch's outcome once its outputs are written: an error counting the failed files
    /// (listed in [`Batch::failures`]) when there are any.
    pub fn outcome(&self) -> Result<(), InputError> {
        if self.failures.is_empty() {
            Ok(())
        } else {
            Err(InputError::Batch { failed: self.failures.len(), total: self.total })
        }
    }
}

/// Analyses every file (as [`crate::inputs::expand_inputs`] lists them) in parallel (rayon),
/// calling `progress` once per file done; results keep the input order whatever the thread
/// count. One file: its error is the batch's error. Several: the bad ones are set aside in
/// [`Batch::failures`].
pub fn analyze_batch(
    files: Vec<PathBuf>,
    settings: &AnalyzeSettings,
    progress: &(dyn Fn() + Sync),
) -> Result<Batch, InputError> {
    let all: Vec<usize> = (0..files.len()).collect();
    let mut batch = analyze_part(files, &all, settings, progress);
    if batch.files.len() == 1 {
        if let Some((_, e)) = batch.failures.pop() {
            return Err(e);
        }
    }
    Ok(batch)
}

/// The files at `selected` (indices into `files`, the whole run's inputs) analysed as
/// [`analyze_batch`] does, every failure set aside; the batch keeps the whole list in
/// [`Batch::files`], so its outputs are named as the whole run names them (a shard, see
/// [`crate::shard`]).
pub fn analyze_part(
    files: Vec<PathBuf>,
    selected: &[usize],
    settings: &AnalyzeSettings,
    progress: &(dyn Fn() + Sync),
) -> Batch {
    use rayon::prelude::*;
    // One budget of threads: the files analysed at once share the cores, so a long trial's
    // own threads (decoding, filtering, angles) do not multiply with the batch's.
    let at_once = rayon::current_num_threads().min(selected.len()).max(1);
    let share = (kinanim_core::threads::available() / at_once).max(1);
    let results: Vec<(PathBuf, Result<Analysis, InputError>)> = selected
        .par_iter()
        .filter_map(|&k| files.get(k))
        .map(|f| {
            let r = kinanim_core::threads::with_budget(share, || analyze_file(f, settings));
            progress();
            (f.clone(), r)
        })
        .collect();
    let total = results.len();
    let mut analyses = Vec::with_capacity(total);
    let mut failures = Vec::new();
    for (path, r) in results {
        match r {
            Ok(a) => analyses.push(a),
            Err(e) => failures.push((path, e)),
        }
    }
    let names = crate::inputs::output_names(&files);
    Batch { analyses, failures, total, files, names }
}

/// The first two lines of `session_summary.csv`.
pub const SUMMARY_HEADER: &str = "# kinanim summary\nfile,status,frames,sample_rate_hz,markers,worst_reconstruction_rms_m,release_frame,speed_m_per_s,angle_deg,height_m,miss_m,error\n";

/// One row per input file, in input order: what was found, or why it failed.
pub fn summary_csv(batch: &Batch) -> String {
    summary_text(&summary_rows(batch))
}

/// The summary from its rows ([`summary_rows`]): the header, then the rows in order.
pub fn summary_text(rows: &[(usize, String)]) -> String {
    let mut s = String::from(SUMMARY_HEADER);
    for (_, r) in rows {
        s.push_str(r);
    }
    s
}

/// The summary's rows, each with its file's index in [`Batch::files`], in that order.
pub fn summary_rows(batch: &Batch) -> Vec<(usize, String)> {
    let f = kinanim_io::fmt_f64;
    let quote = |t: &str| format!("\"{}\"", t.replace('"', "\"\""));
    let mut rows: Vec<(PathBuf, String)> = Vec::with_capacity(batch.total);
    for a in &batch.analyses {
        let worst = a.summary.reconstruction_rms_m.iter().copied().filter(|e| e.is_finite()).fold(f64::NAN, f64::max);
        let (frame, speed, angle, height, miss) = match &a.release {
            Some(r) => (
                a.trial.frame_numbers[r.index].to_string(),
                f(r.state.speed_m_per_s()),
                f(r.state.angle_rad().to_degrees()),
                f(r.state.position_m[1]),
                r.outcome.map_or(String::new(), |o| f(o.miss_m)),
            ),
            None => Default::default(),
        };
        rows.push((
            a.path.clone(),
            format!(
                "{},ok,{},{},{},{},{frame},{speed},{angle},{height},{miss},\n",
                quote(&a.path.display().to_string()),
                a.trial.n_frames(),
                f(a.trial.sample_rate_hz),
                a.file_markers.len(),
                f(worst)
            ),
        ));
    }
    for (p, e) in &batch.failures {
        rows.push((
            p.clone(),
            format!("{},error,,,,,,,,,,{}\n", quote(&p.display().to_string()), quote(&e.to_string())),
        ));
    }
    // In input order (`expand_inputs` lists a file once; a path given twice by hand is
    // still matched row by row).
    let mut by_path: std::collections::HashMap<PathBuf, std::collections::VecDeque<String>> = Default::default();
    for (p, r) in rows {
        by_path.entry(p).or_default().push_back(r);
    }
    let mut out = Vec::new();
    for (k, p) in batch.files.iter().enumerate() {
        if let Some(r) = by_path.get_mut(p).and_then(|q| q.pop_front()) {
            out.push((k, r));
        }
    }
    out
}
