//! kinanim's readers and writers.
//!
//! Every reader returns a [`Trial`] in metres; every error says which file, where in it (line
//! and column for text, byte offset for binary) and what was expected. Readers never panic on
//! input. Writers write to a temporary file beside the target and rename it into place, so a
//! failed write leaves nothing half-written, and the same trial always gives the same bytes.

use std::path::{Path, PathBuf};

use kinanim_core::{LengthUnit, Trial};

pub mod c3d;
pub mod c3d_write;
pub mod csv;
pub mod kinovea;
mod lines;
pub mod text;
pub mod trc;

/// What a reader may be told from outside the file.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Sample rate, Hz: wins over the file's time column or stated rate.
    pub rate_hz: Option<f64>,
    /// The file's length unit when the file does not say (or says wrongly).
    pub units: Option<LengthUnit>,
}

/// Everything that can go wrong reading a trial.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{}: cannot read: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: is {what}, not a regular file", path.display())]
    NotAFile { path: PathBuf, what: &'static str },
    #[error("{}: unknown format {extension:?}; expected .csv, .txt, .tsv, .trc, .c3d or .kva", path.display())]
    UnknownFormat { path: PathBuf, extension: String },
    #[error("{}: the file is empty", path.display())]
    Empty { path: PathBuf },
    #[error("{}: line {line}: no data rows after the header", path.display())]
    NoData { path: PathBuf, line: usize },
    /// A text file does not say what it must at a place.
    #[error("{}:{line}:{column}: expected {expected}, found {found:?}", path.display())]
    Syntax { path: PathBuf, line: usize, column: usize, expected: String, found: String },
    #[error("{}:{line}:{column}: marker name {name:?} appears twice in the header", path.display())]
    DuplicateName { path: PathBuf, line: usize, column: usize, name: String },
    #[error("{}:{line}: time goes backwards ({time_s} s after {previous_s} s)", path.display())]
    TimeBackwards { path: PathBuf, line: usize, time_s: f64, previous_s: f64 },
    #[error("{}: no sample rate: give --rate-hz or a time column", path.display())]
    NoRate { path: PathBuf },
    /// A binary file holds something other than what the format allows at an offset.
    #[error("{}: byte {offset}: expected {expected}", path.display())]
    Binary { path: PathBuf, offset: u64, expected: String },
}

/// Everything that can go wrong writing a trial.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("{}: cannot write: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: unknown output format {extension:?}; expected .csv, .trc or .c3d", path.display())]
    UnknownFormat { path: PathBuf, extension: String },
    #[error("{}: {format} cannot hold {what}", path.display())]
    Unsupported { path: PathBuf, format: &'static str, what: String },
    #[error("{}: is the input {}; kinanim never writes over an input (choose another output path)", path.display(), input.display())]
    WouldOverwriteInput { path: PathBuf, input: PathBuf },
    #[error("{}: is {what}; kinanim writes only regular files or new names", path.display())]
    NotRegular { path: PathBuf, what: &'static str },
    #[error("{}: two outputs of this run would be written here ({first} and {second})", path.display())]
    TwoWriters { path: PathBuf, first: String, second: String },
}

/// The identity of an existing file, links followed: (device, inode) on Unix.
fn file_id(meta: &std::fs::Metadata) -> (u64, u64) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        (meta.dev(), meta.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        (0, 0)
    }
}

/// Checks a run's outputs before anything is written: none may be an input (the same file by
/// device and inode, links followed, whatever path names it), an existing non-regular file (a
/// device, a FIFO, a folder), or the target of two outputs. `outputs` pairs each path with what
/// writes it (for the message).
pub fn check_outputs(inputs: &[PathBuf], outputs: &[(PathBuf, String)]) -> Result<(), WriteError> {
    let ids: Vec<((u64, u64), &PathBuf)> = inputs
        .iter()
        .filter_map(|p| std::fs::metadata(p).ok().filter(|m| m.is_file()).map(|m| (file_id(&m), p)))
        .collect();
    let mut seen: std::collections::HashMap<PathBuf, &str> = std::collections::HashMap::new();
    for (path, what) in outputs {
        // Two outputs to one path: compare the absolute paths as written (no file exists yet).
        let key = std::path::absolute(path).unwrap_or_else(|_| path.clone());
        if let Some(first) = seen.insert(key, what.as_str()) {
            return Err(WriteError::TwoWriters { path: path.clone(), first: first.to_string(), second: what.clone() });
        }
        if let Ok(meta) = std::fs::metadata(path) {
            if !meta.is_file() {
                return Err(WriteError::NotRegular { path: path.clone(), what: file_kind(&meta) });
            }
            let id = file_id(&meta);
            if let Some((_, input)) = ids.iter().find(|(i, _)| *i == id) {
                return Err(WriteError::WouldOverwriteInput { path: path.clone(), input: (*input).clone() });
            }
        }
    }
    Ok(())
}

/// The formats kinanim reads, chosen from a file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Wide CSV, `frame,time_s,NAME_x,NAME_y[,NAME_z],…`.
    Csv,
    /// Tab/space separated text as Tracker and Winter's table write it.
    Text,
    /// OpenSim TRC.
    Trc,
    /// C3D.
    C3d,
    /// Kinovea's `.kva` annotation file (calibrated tracks).
    Kva,
}

impl Format {
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "csv" => Some(Format::Csv),
            "txt" | "tsv" | "dat" => Some(Format::Text),
            "trc" => Some(Format::Trc),
            "c3d" => Some(Format::C3d),
            "kva" => Some(Format::Kva),
            _ => None,
        }
    }
}

fn extension_of(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_string()
}

/// Which of a file's markers to read: given the names the trial would give them (unique) and
/// the file's labels, in the file's order, `true` for each to keep (a missing entry keeps).
pub type Selection<'a> = &'a (dyn Fn(&[String], &[String]) -> Vec<bool> + Sync);

/// Reads a trial, the format chosen by extension.
pub fn read_trial(path: &Path, options: &ReadOptions) -> Result<Trial, ReadError> {
    read_trial_with(path, options, None).map(|(trial, _)| trial)
}

/// [`read_trial`] keeping only the markers `select` picks; a C3D file decodes only those
/// (a 40-marker file analysed with a 5-marker chain decodes 5), reading its data section a part
/// at a time and leaving its analog channels out ([`c3d::read_selecting`]; a file whose
/// parameter section does not give its size is read whole, analog included). Also returns the
/// names of every marker in the file, kept or not.
pub fn read_trial_selecting(
    path: &Path,
    options: &ReadOptions,
    select: Selection,
) -> Result<(Trial, Vec<String>), ReadError> {
    read_trial_with(path, options, Some(select))
}

fn read_trial_with(
    path: &Path,
    options: &ReadOptions,
    select: Option<Selection>,
) -> Result<(Trial, Vec<String>), ReadError> {
    // What the path is first (a folder or a device has no format to speak of), then its format.
    let meta = std::fs::metadata(path).map_err(|source| ReadError::Io { path: path.to_path_buf(), source })?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile { path: path.to_path_buf(), what: file_kind(&meta) });
    }
    let format = Format::from_path(path)
        .ok_or_else(|| ReadError::UnknownFormat { path: path.to_path_buf(), extension: extension_of(path) })?;
    // A C3D file read in part is read as it is decoded, never whole.
    if let (Format::C3d, Some(select)) = (format, select) {
        let file = std::fs::File::open(path).map_err(|source| ReadError::Io { path: path.to_path_buf(), source })?;
        if let Some(read) = c3d::read_selecting(path, &file, options, select)? {
            return Ok(read);
        }
    }
    let bytes = read_regular_file(path)?;
    if bytes.is_empty() {
        return Err(ReadError::Empty { path: path.to_path_buf() });
    }
    let mut trial = match format {
        Format::Csv => csv::parse(path, &bytes, options),
        Format::Text => text::parse(path, &bytes, options),
        Format::Trc => trc::parse(path, &bytes, options),
        Format::C3d => {
            let (trial, names) = c3d::parse_selecting(path, &bytes, options, select)?;
            return Ok((trial, names));
        }
        Format::Kva => kinovea::parse_kva(path, &bytes, options),
    }?;
    let names: Vec<String> = trial.markers.iter().map(|m| m.name.clone()).collect();
    if let Some(select) = select {
        let labels: Vec<String> = trial.markers.iter().map(|m| m.label.clone()).collect();
        trial.keep_markers(&select(&names, &labels));
    }
    Ok((trial, names))
}

/// What a path that is not a regular file is, in words.
fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if meta.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// The bytes of a regular file (links followed), read no further than the size it had when
/// opened. A FIFO, a device, a socket or a folder is refused before it is opened: reading one
/// could block forever or never end.
pub fn read_regular_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    use std::io::Read;
    let io = |source| ReadError::Io { path: path.to_path_buf(), source };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile { path: path.to_path_buf(), what: file_kind(&meta) });
    }
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    let mut bytes = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
    kinanim_core::memory::advise_huge(&bytes);
    file.take(len).read_to_end(&mut bytes).map_err(io)?;
    Ok(bytes)
}

/// Writes a trial, the format chosen by extension (`.csv`, `.trc` or `.c3d`). A trial C3D cannot
/// hold ([`c3d_write::check`]) is [`WriteError::Unsupported`].
pub fn write_trial(path: &Path, trial: &Trial) -> Result<(), WriteError> {
    write_atomic(path, &trial_bytes(path, trial)?)
}

/// The bytes [`write_trial`] writes to `path`, for writing many files together
/// ([`write_atomic_all`]).
pub fn trial_bytes(path: &Path, trial: &Trial) -> Result<Vec<u8>, WriteError> {
    Ok(match Format::from_path(path) {
        Some(Format::Csv) => csv::to_bytes(trial),
        Some(Format::C3d) => {
            c3d_write::check(trial).map_err(|what| WriteError::Unsupported {
                path: path.to_path_buf(),
                format: "C3D",
                what,
            })?;
            c3d_write::to_bytes(trial)
        }
        Some(Format::Trc) => {
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or(trc::DEFAULT_FILE_NAME);
            trc::to_bytes_named(trial, LengthUnit::Metre, name)
        }
        _ => return Err(WriteError::UnknownFormat { path: path.to_path_buf(), extension: extension_of(path) }),
    })
}

/// Writes `bytes` to a temporary file beside `path`, flushes it, renames it over `path`, then
/// flushes the folder (so the rename survives a crash too).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    use std::io::Write;
    refuse_not_regular(path)?;
    let tmp = temporary_beside(path);
    let flushed = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    rename_into_place(&tmp, path, flushed)
}

/// Makes the finished temporary file `tmp` (written by another program, say) the file `path`
/// as [`write_atomic`] does: `tmp` flushed, renamed over `path`, the folder flushed. `tmp` is
/// removed when that fails.
pub fn commit_temporary(tmp: &Path, path: &Path) -> Result<(), WriteError> {
    if let Err(e) = refuse_not_regular(path) {
        let _ = std::fs::remove_file(tmp);
        return Err(e);
    }
    let flushed = std::fs::File::open(tmp).and_then(|f| f.sync_all());
    rename_into_place(tmp, path, flushed)
}

/// `tmp`, written and flushed (`flushed` says whether that went well), renamed over `path`,
/// then the folder flushed; `tmp` removed when anything failed.
fn rename_into_place(tmp: &Path, path: &Path, flushed: std::io::Result<()>) -> Result<(), WriteError> {
    let result = flushed.and_then(|()| std::fs::rename(tmp, path));
    if let Err(source) = result {
        let _ = std::fs::remove_file(tmp);
        return Err(WriteError::Io { path: path.to_path_buf(), source });
    }
    flush_folder(&folder_of(path));
    Ok(())
}

/// The folder a file is written in (`.` for a bare name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The hidden temporary file `.NAME.tmpPID` beside `path`, where its bytes are written before
/// the rename.
/// (The name as the file system has it, not as text: two names that are not UTF-8 never share
/// a temporary file.)
fn temporary_beside(path: &Path) -> PathBuf {
    let mut name = std::ffi::OsString::from(".");
    name.push(path.file_name().unwrap_or(std::ffi::OsStr::new("out")));
    name.push(format!(".tmp{}", std::process::id()));
    folder_of(path).join(name)
}

/// Never replace what is not a regular file (renaming over /dev/null would replace it).
fn refuse_not_regular(path: &Path) -> Result<(), WriteError> {
    match std::fs::metadata(path) {
        Ok(meta) if !meta.is_file() => Err(WriteError::NotRegular { path: path.to_path_buf(), what: file_kind(&meta) }),
        _ => Ok(()),
    }
}

/// A folder's own flush makes the renames into it durable; some file systems refuse it, which
/// is not an error.
fn flush_folder(folder: &Path) {
    if let Ok(f) = std::fs::File::open(folder) {
        let _ = f.sync_all();
    }
}

/// Writes many files as [`write_atomic`] writes one, at far fewer flushes: every temporary
/// file written first, then flushed together (on Linux one `syncfs` per file system the
/// files are on, elsewhere each file's `sync_all`), then each renamed over its name, then each
/// folder that received one flushed once. Nothing half-written is ever seen under a final
/// name (a crash before a rename leaves only the hidden `.NAME.tmpPID` file), and once this
/// returns every file has been flushed (write errors in the flush are reported by Linux 5.8
/// and later; a folder that refuses its own flush is not an error).
pub fn write_atomic_all(files: &[(PathBuf, Vec<u8>)]) -> Result<(), WriteError> {
    let writers: Vec<(PathBuf, FileWriter)> = files
        .iter()
        .map(|(path, bytes)| {
            (path.clone(), Box::new(move |w: &mut dyn std::io::Write| w.write_all(bytes)) as FileWriter)
        })
        .collect();
    write_atomic_all_with(&writers)
}

/// What writes one file's bytes for [`write_atomic_all_with`] (through a buffer).
pub type FileWriter<'a> = Box<dyn Fn(&mut dyn std::io::Write) -> std::io::Result<()> + 'a>;

/// [`write_atomic_all`] with each file's bytes made as they are written (a long trial's JSON
/// is never held whole): each function writes its file's temporary copy.
pub fn write_atomic_all_with(files: &[(PathBuf, FileWriter)]) -> Result<(), WriteError> {
    use std::io::Write;
    let mut temps: Vec<PathBuf> = Vec::with_capacity(files.len());
    let cleanup = |temps: &[PathBuf]| {
        for t in temps {
            let _ = std::fs::remove_file(t);
        }
    };
    for (path, write) in files {
        if let Err(e) = refuse_not_regular(path) {
            cleanup(&temps);
            return Err(e);
        }
        let tmp = temporary_beside(path);
        let written = std::fs::File::create(&tmp).and_then(|f| {
            let mut w = std::io::BufWriter::with_capacity(1 << 16, f);
            write(&mut w)?;
            w.flush()
        });
        temps.push(tmp);
        if let Err(source) = written {
            cleanup(&temps);
            return Err(WriteError::Io { path: path.clone(), source });
        }
    }
    // Each folder once, in order.
    let mut folders: Vec<PathBuf> = Vec::new();
    for (path, _) in files {
        let d = folder_of(path);
        if !folders.contains(&d) {
            folders.push(d);
        }
    }
    let flushed = flush_all(&temps, &folders);
    if let Err((path, source)) = flushed {
        cleanup(&temps);
        return Err(WriteError::Io { path, source });
    }
    for (k, ((path, _), tmp)) in files.iter().zip(&temps).enumerate() {
        if let Err(source) = std::fs::rename(tmp, path) {
            cleanup(&temps[k..]);
            return Err(WriteError::Io { path: path.clone(), source });
        }
    }
    for d in &folders {
        flush_folder(d);
    }
    Ok(())
}

/// Flushes the temporary files `temps` (in `folders`) to the disk.
#[cfg(target_os = "linux")]
fn flush_all(_temps: &[PathBuf], folders: &[PathBuf]) -> Result<(), (PathBuf, std::io::Error)> {
    use std::os::fd::AsRawFd;
    use std::os::unix::fs::MetadataExt;
    // One syncfs per file system: it flushes every dirty page of the file system, these files'
    // among them.
    let mut devices = Vec::new();
    for d in folders {
        let f = std::fs::File::open(d).map_err(|e| (d.clone(), e))?;
        let dev = f.metadata().map_err(|e| (d.clone(), e))?.dev();
        if devices.contains(&dev) {
            continue;
        }
        devices.push(dev);
        // SAFETY: syncfs takes an open descriptor and only flushes; `f` is open for the call.
        if unsafe { libc::syncfs(f.as_raw_fd()) } != 0 {
            return Err((d.clone(), std::io::Error::last_os_error()));
        }
    }
    Ok(())
}

#[cfg(not(target_os = "linux"))]
fn flush_all(temps: &[PathBuf], _folders: &[PathBuf]) -> Result<(), (PathBuf, std::io::Error)> {
    for t in temps {
        std::fs::OpenOptions::new().write(true).open(t).and_then(|f| f.sync_all()).map_err(|e| (t.clone(), e))?;
    }
    Ok(())
}

/// Formats a coordinate converted from another unit: rounded to 1e-9 of the output unit (the
/// conversion's last-bit noise, as in `0.44939999999999997` for 44.94 cm, goes), then the
/// shortest form that reads back to that rounded value. NaN becomes the empty string.
pub fn fmt_converted(x: f64) -> String {
    if !x.is_finite() || x.abs() >= 1e9 {
        return fmt_f64(x);
    }
    let r = (x * 1e9).round() / 1e9;
    // `round` then divide can itself land one ulp off the nearest double of the decimal; going
    // through the decimal string gives that nearest double.
    let s = format!("{r:.9}");
    let v: f64 = s.parse().unwrap_or(r);
    fmt_f64(if v == 0.0 { 0.0 * x.signum() } else { v })
}

/// A rate found from a time column, rounded to 9 significant digits: a column written at
/// microsecond precision gives `30`, not `30.000000029999985`.
pub fn round_rate_hz(rate_hz: f64) -> f64 {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return rate_hz;
    }
    format!("{rate_hz:.8e}").parse().unwrap_or(rate_hz)
}

/// The sample rate of increasing times, as readers find it from a time column: (n − 1) over the
/// span for regular steps, else one over the median step (with a warning); 9 significant digits.
pub fn rate_from_times(times: &[f64], warnings: &mut Vec<String>) -> Option<f64> {
    lines::rate_from_times(times, warnings)
}

/// Formats a float with the shortest representation that reads back to the same value; NaN
/// (a missing sample) becomes the empty string.
pub fn fmt_f64(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        // Rust's Display for f64 is the shortest string that round-trips.
        format!("{x}")
    }
}
