//! C3D reader.
//!
//! A C3D file is 512-byte blocks: a header block, a parameter section (groups and parameters)
//! and a data section of frames, each frame the used points (x, y, z and a residual/camera word)
//! followed by the analog samples of that frame. Numbers are stored as the processor that wrote
//! the file stores them: Intel (little-endian IEEE), DEC (VAX F-float, little-endian words with
//! the high word first) or SGI/MIPS (big-endian IEEE). Samples are 16-bit integers scaled by
//! POINT:SCALE when it is positive, 32-bit floats when it is negative.
//!
//! Parameters win over the header where both say something: POINT:USED, SCALE, RATE, FRAMES
//! (TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD past 65535 frames), DATA_START, UNITS and
//! LABELS (continued in LABELS2 …); ANALOG:USED, RATE (samples per frame = ANALOG:RATE /
//! POINT:RATE), SCALE, OFFSET, GEN_SCALE, FORMAT, LABELS and UNITS. A sample whose residual word
//! is negative is missing. Analog values are `(raw − OFFSET) × SCALE × GEN_SCALE`.
//!
//! Every read is bounds-checked and the data section's size is checked against the file before
//! anything is allocated for it, so a corrupt or hostile file is a [`ReadError::Binary`] naming
//! the byte where it went wrong, never a panic or a huge allocation. [`read_info`] gives the
//! header and every parameter.

use std::collections::HashMap;
use std::path::Path;

use kinanim_core::{unique_names, Analog, LengthUnit, Marker, Provenance, SignedAxis, Trial};

use crate::{ReadError, ReadOptions};

const BLOCK: u64 = 512;
/// Byte 1 of every C3D file.
const KEY: u8 = 0x50;

/// The processor (number format) a C3D file was written for, from parameter-block byte 4.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Processor {
    /// 84: little-endian integers, IEEE floats.
    Intel,
    /// 85: little-endian integers, DEC (VAX) F-floats.
    Dec,
    /// 86: big-endian integers and IEEE floats.
    Mips,
}

impl Processor {
    fn from_byte(b: u8) -> Option<Processor> {
        match b {
            84 => Some(Processor::Intel),
            85 => Some(Processor::Dec),
            86 => Some(Processor::Mips),
            _ => None,
        }
    }

    /// A short name: `Intel`, `DEC` or `SGI/MIPS`.
    pub fn name(self) -> &'static str {
        match self {
            Processor::Intel => "Intel",
            Processor::Dec => "DEC",
            Processor::Mips => "SGI/MIPS",
        }
    }

    fn i16(self, b: [u8; 2]) -> i16 {
        match self {
            Processor::Mips => i16::from_be_bytes(b),
            Processor::Intel | Processor::Dec => i16::from_le_bytes(b),
        }
    }

    fn u16(self, b: [u8; 2]) -> u16 {
        self.i16(b) as u16
    }

    fn f32(self, b: [u8; 4]) -> f64 {
        match self {
            Processor::Intel => f32::from_le_bytes(b) as f64,
            Processor::Mips => f32::from_be_bytes(b) as f64,
            Processor::Dec => dec_f32(b),
        }
    }
}

/// Converts a DEC (VAX) F-float, as stored in a file (two little-endian 16-bit words, the
/// high-order word first), to a number.
///
/// The bit layout after swapping the words is IEEE's (sign, 8-bit exponent, 23-bit fraction) but
/// the exponent bias is 128 and the hidden bit sits before the binary point (0.1f), so the value
/// is the IEEE reading divided by 4. Computed directly here so that the DEC exponents that IEEE
/// reads as infinity/NaN (255) or as subnormals (1, 2) convert exactly. Exponent 0 is zero. With
/// the sign set it is DEC's "reserved operand", but programs that write DEC files from IEEE
/// numbers by the reverse trick write −0.0 that way, and the usual readers (the /4 trick) read
/// it as −0.0: so it is −0.0 here too, not NaN.
pub fn dec_f32(b: [u8; 4]) -> f64 {
    let hi = u16::from_le_bytes([b[0], b[1]]) as u32;
    let lo = u16::from_le_bytes([b[2], b[3]]) as u32;
    let bits = (hi << 16) | lo;
    let negative = bits >> 31 == 1;
    let exp = ((bits >> 23) & 0xff) as i32;
    let frac = bits & 0x7f_ffff;
    if exp == 0 {
        return if negative { -0.0 } else { 0.0 };
    }
    let v = (1.0 + frac as f64 / 8_388_608.0) * 2f64.powi(exp - 129);
    if negative {
        -v
    } else {
        v
    }
}

/// The fixed fields of the 512-byte header block.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// 1-based block number of the parameter section.
    pub parameter_block: u8,
    pub point_count: u16,
    /// Analog values per frame (channels × samples per frame).
    pub analog_values_per_frame: u16,
    pub first_frame: u16,
    pub last_frame: u16,
    pub max_interpolation_gap: u16,
    /// POINT:SCALE as the header has it (negative: float storage).
    pub scale: f64,
    /// 1-based block number of the data section.
    pub data_start_block: u16,
    /// Analog samples per channel per frame.
    pub analog_samples_per_frame: u16,
    pub frame_rate_hz: f64,
}

/// A parameter's values as stored.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// Type −1: characters (an array of strings when there are two or more dimensions).
    Char(Vec<u8>),
    /// Type 1: bytes.
    Byte(Vec<u8>),
    /// Type 2: 16-bit integers.
    Int(Vec<i16>),
    /// Type 4: 32-bit floats (DEC floats already converted).
    Float(Vec<f64>),
}

/// One parameter of the parameter section.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// The group's name (empty when the file has no group record for `group_id`).
    pub group: String,
    pub group_id: u8,
    pub name: String,
    /// A negative name length marks a locked parameter.
    pub locked: bool,
    pub dims: Vec<usize>,
    pub value: ParamValue,
    pub description: String,
    /// Byte offset of the parameter's first value in the file.
    pub data_offset: u64,
}

impl Parameter {
    /// The values as numbers (empty for characters).
    pub fn numbers(&self) -> Vec<f64> {
        match &self.value {
            ParamValue::Char(_) => Vec::new(),
            ParamValue::Byte(v) => v.iter().map(|&x| x as f64).collect(),
            ParamValue::Int(v) => v.iter().map(|&x| x as f64).collect(),
            ParamValue::Float(v) => v.clone(),
        }
    }

    /// The first value as a number.
    pub fn first_number(&self) -> Option<f64> {
        match &self.value {
            ParamValue::Char(_) => None,
            ParamValue::Byte(v) => v.first().map(|&x| x as f64),
            ParamValue::Int(v) => v.first().map(|&x| x as f64),
            ParamValue::Float(v) => v.first().copied(),
        }
    }

    /// The first value as a count: a 16-bit integer is read unsigned (C3D counts go to 65535),
    /// a float must be a non-negative finite number.
    pub fn count(&self) -> Option<u64> {
        match &self.value {
            ParamValue::Char(_) => None,
            ParamValue::Byte(v) => v.first().map(|&x| x as u64),
            ParamValue::Int(v) => v.first().map(|&x| x as u16 as u64),
            ParamValue::Float(v) => v.first().filter(|x| x.is_finite() && **x >= 0.0 && **x < 1e18).map(|&x| x as u64),
        }
    }

    /// Character values as strings, trailing spaces and NULs trimmed: one string per column of
    /// a 2-D (or more) array, the whole text for 0 or 1 dimensions. Empty for numbers.
    pub fn strings(&self) -> Vec<String> {
        let ParamValue::Char(bytes) = &self.value else {
            return Vec::new();
        };
        if self.dims.len() <= 1 {
            return vec![decode_text(bytes)];
        }
        let width = self.dims[0];
        // Up to 254 dimensions of up to 255 each: the product can overflow (saturate: only a
        // zero width, below, can make it matter).
        let n = self.dims[1..].iter().try_fold(1usize, |acc, &d| acc.checked_mul(d)).unwrap_or(usize::MAX);
        if width == 0 {
            // No bytes back these: cap what a hostile file can make us allocate.
            return vec![String::new(); n.min(65_536)];
        }
        bytes.chunks(width).take(n).map(decode_text).collect()
    }
}

/// Text as UTF-8 when it is, else as Latin-1, trailing spaces and NULs trimmed.
/// A point's four float words (x, y, z, residual), each read by `f`.
#[inline(always)]
fn four_floats(w: [u8; 16], f: impl Fn([u8; 4]) -> f64) -> [f64; 4] {
    std::array::from_fn(|k| f([w[4 * k], w[4 * k + 1], w[4 * k + 2], w[4 * k + 3]]))
}

/// The positions of the points at `kept` (their indices in the frame) over the frames of `data`
/// (`frame_bytes` a frame, the points in its first `point_bytes`), `W` bytes a point read by
/// `words` into x, y, z and the residual word:
/// a negative residual (invalid) is missing, the rest divided by `per_m`. Long files are
/// decoded by every core, each a run of frames, straight into the tracks (allocated zeroed:
/// the system's fresh pages, nothing written twice).
fn decode_points<const W: usize>(
    source: Source,
    frame_bytes: usize,
    point_bytes: usize,
    kept: &[usize],
    frames: usize,
    words: impl Fn([u8; W]) -> [f64; 4] + Sync,
    per_m: f64,
) -> std::io::Result<Vec<(Vec<[f64; 3]>, Vec<Provenance>)>> {
    let frames = match source {
        Source::Bytes(data) => frames.min(data.len() / frame_bytes.max(1)),
        // The caller checked that the file holds them.
        Source::File { .. } => frames,
    };
    // Zeroed allocations are the system's untouched pages: advised to huge pages before the
    // decoding first writes them.
    let points = kept.len();
    let (mut tracks, mut provenance): (Vec<Vec<[f64; 3]>>, Vec<Vec<Provenance>>) =
        (0..points).map(|_| (kinanim_core::memory::zeroed(frames), vec![Provenance::Raw; frames])).unzip();
    type Run<'a> = (&'a mut [[f64; 3]], &'a mut [Provenance]);
    let decode = |data: &[u8], tracks: &mut [Run]| {
        for (f, frame) in data.chunks_exact(frame_bytes).enumerate() {
            let frame = &frame[..point_bytes];
            for ((track, prov), &k) in tracks.iter_mut().zip(kept) {
                let Some(Ok(w)) = frame.get(k * W..(k + 1) * W).map(<[u8; W]>::try_from) else { continue };
                let [x, y, z, residual] = words(w);
                let p = [x / per_m, y / per_m, z / per_m];
                // The 4th word: high byte camera mask, low byte residual; negative = invalid. A
                // sample that is not a number is missing too (as Marker::from_raw has it).
                // (A NaN residual word is not negative: the sample stands, as it always did.)
                let present = !(residual < 0.0) && p.iter().all(|c| c.is_finite());
                if let (Some(slot), Some(pr)) = (track.get_mut(f), prov.get_mut(f)) {
                    if present {
                        *slot = p;
                    } else {
                        *slot = [f64::NAN; 3];
                        *pr = Provenance::Missing;
                    }
                }
            }
        }
    };
    // Threads for files of 16 MB of points or more (below, spawning costs what it saves).
    let threads = if frames * point_bytes >= 16 << 20 { kinanim_core::threads::budget().min(8) } else { 1 };
    let per = frames.div_ceil(threads).max(1);
    // Each track cut into the threads' runs of frames.
    use kinanim_core::threads::cut_runs;
    let runs: Vec<Vec<Run>> = cut_runs(&mut tracks, per, threads)
        .into_iter()
        .zip(cut_runs(&mut provenance, per, threads))
        .map(|(t, p)| t.into_iter().zip(p).collect())
        .collect();
    // Run k: its frames' bytes, from memory or read from the file a part at a time.
    let decode_run = |k: usize, tracks: &mut [Run]| -> std::io::Result<()> {
        let (f0, f1) = (k * per, ((k + 1) * per).min(frames));
        match source {
            Source::Bytes(data) => {
                decode(data.get(f0 * frame_bytes..f1 * frame_bytes).unwrap_or(&[]), tracks);
                Ok(())
            }
            Source::File { file, offset } => {
                let part = (RUN_BYTES / frame_bytes.max(1)).max(1);
                let mut buf = vec![0u8; part.min(f1.saturating_sub(f0)) * frame_bytes];
                let mut f = f0;
                while f < f1 {
                    let m = part.min(f1 - f);
                    let b = &mut buf[..m * frame_bytes];
                    read_at(file, b, offset + (f * frame_bytes) as u64)?;
                    let (a, z) = (f - f0, f - f0 + m);
                    let mut sub: Vec<Run> = tracks.iter_mut().map(|(t, p)| (&mut t[a..z], &mut p[a..z])).collect();
                    decode(b, &mut sub);
                    f += m;
                }
                Ok(())
            }
        }
    };
    let results: Vec<std::io::Result<()>> = std::thread::scope(|s| {
        let decode_run = &decode_run;
        let mut runs = runs.into_iter().enumerate();
        // The last run on this thread.
        let last = runs.next_back();
        let handles: Vec<_> = runs.map(|(k, mut tracks)| s.spawn(move || decode_run(k, &mut tracks))).collect();
        let mine = last.map(|(k, mut tracks)| decode_run(k, &mut tracks));
        handles.into_iter().map(kinanim_core::threads::join).chain(mine).collect()
    });
    results.into_iter().collect::<std::io::Result<()>>()?;
    Ok(tracks.into_iter().zip(provenance).collect())
}

fn decode_text(b: &[u8]) -> String {
    let s = match std::str::from_utf8(b) {
        Ok(s) => s.to_string(),
        Err(_) => b.iter().map(|&c| c as char).collect(),
    };
    s.trim_end_matches([' ', '\0']).to_string()
}

/// What a C3D file says about itself: processor, header and parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct C3dInfo {
    pub processor: Processor,
    pub header: Header,
    pub parameters: Vec<Parameter>,
    /// Byte offset of the parameter section.
    pub parameter_offset: u64,
    /// The parameter section's length in 512-byte blocks, as its header says (0: unknown).
    pub parameter_blocks: u64,
    /// Things noticed while reading the parameter section.
    pub warnings: Vec<String>,
}

impl C3dInfo {
    /// The parameter `GROUP:NAME` (case-insensitive; the first when repeated).
    pub fn parameter(&self, group: &str, name: &str) -> Option<&Parameter> {
        self.parameters.iter().find(|p| p.group.eq_ignore_ascii_case(group) && p.name.eq_ignore_ascii_case(name))
    }

    /// `GROUP:NAME` continued by `NAME2`, `NAME3` … (how C3D holds more than 255 labels):
    /// the strings of each in turn.
    pub fn strings_continued(&self, group: &str, name: &str) -> Vec<String> {
        self.continued(group, name).flat_map(|p| p.strings()).collect()
    }

    /// As [`C3dInfo::strings_continued`], for numbers.
    pub fn numbers_continued(&self, group: &str, name: &str) -> Vec<f64> {
        self.continued(group, name).flat_map(|p| p.numbers()).collect()
    }

    fn continued<'a>(&'a self, group: &'a str, name: &'a str) -> impl Iterator<Item = &'a Parameter> + 'a {
        // One pass over the parameters, not a search per continuation: a file can hold tens of
        // thousands of NAME2, NAME3 … records, and searching for each would be quadratic.
        let mut by_name: HashMap<String, &'a Parameter> = HashMap::new();
        for p in self.parameters.iter().filter(|p| p.group.eq_ignore_ascii_case(group)) {
            by_name.entry(p.name.to_ascii_uppercase()).or_insert(p);
        }
        let name = name.to_ascii_uppercase();
        let first = by_name.get(&name).copied();
        let rest = (2..).map_while(move |k| by_name.get(&format!("{name}{k}")).copied());
        first.into_iter().chain(rest)
    }
}

/// Bounds-checked reads from the file's bytes.
struct Reader<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    processor: Processor,
}

impl<'a> Reader<'a> {
    fn len(&self) -> u64 {
        self.bytes.len() as u64
    }

    fn err(&self, offset: u64, expected: impl Into<String>) -> ReadError {
        binary(self.path, offset, expected)
    }

    /// `len` bytes at `offset`, or an error at the first byte past the end of `limit`.
    fn slice_within(&self, offset: u64, len: u64, limit: u64, what: &str) -> Result<&'a [u8], ReadError> {
        let limit = limit.min(self.len());
        match offset.checked_add(len) {
            Some(end) if end <= limit => Ok(&self.bytes[offset as usize..end as usize]),
            _ => {
                let at = offset.min(limit);
                let region = if limit < self.len() {
                    format!("before byte {limit}")
                } else {
                    format!("before the end of the file ({} bytes)", self.len())
                };
                Err(self.err(at, format!("{what} ({len} bytes from byte {offset}) {region}")))
            }
        }
    }

    fn array<const N: usize>(&self, offset: u64, limit: u64, what: &str) -> Result<[u8; N], ReadError> {
        let s = self.slice_within(offset, N as u64, limit, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    fn u8(&self, offset: u64, limit: u64, what: &str) -> Result<u8, ReadError> {
        Ok(self.array::<1>(offset, limit, what)?[0])
    }

    fn i16(&self, offset: u64, limit: u64, what: &str) -> Result<i16, ReadError> {
        Ok(self.processor.i16(self.array(offset, limit, what)?))
    }

    fn u16(&self, offset: u64, limit: u64, what: &str) -> Result<u16, ReadError> {
        Ok(self.processor.u16(self.array(offset, limit, what)?))
    }

    fn f32(&self, offset: u64, limit: u64, what: &str) -> Result<f64, ReadError> {
        Ok(self.processor.f32(self.array(offset, limit, what)?))
    }
}

fn binary(path: &Path, offset: u64, expected: impl Into<String>) -> ReadError {
    ReadError::Binary { path: path.to_path_buf(), offset, expected: expected.into() }
}

/// Reads the header and the parameter section.
pub fn read_info(path: &Path, bytes: &[u8]) -> Result<C3dInfo, ReadError> {
    if bytes.is_empty() {
        return Err(ReadError::Empty { path: path.to_path_buf() });
    }
    let len = bytes.len() as u64;
    if len < BLOCK {
        return Err(binary(path, len, format!("a 512-byte C3D header block; the file has {len} bytes")));
    }
    if bytes[1] != KEY {
        return Err(binary(path, 1, format!("0x50, the C3D key byte; found 0x{:02x}", bytes[1])));
    }
    let parameter_block = bytes[0];
    if parameter_block == 0 {
        return Err(binary(path, 0, "the parameter section's block number (1-based), found 0"));
    }
    let parameter_offset = (parameter_block as u64 - 1) * BLOCK;
    if parameter_offset + 4 > len {
        return Err(binary(
            path,
            0,
            format!(
                "a parameter section inside the file: block {parameter_block} starts at byte \
                 {parameter_offset}, the file has {len} bytes"
            ),
        ));
    }
    let proc_at = parameter_offset + 3;
    let proc_byte = bytes[proc_at as usize];
    let processor = Processor::from_byte(proc_byte).ok_or_else(|| {
        binary(path, proc_at, format!("processor type 84 (Intel), 85 (DEC) or 86 (SGI/MIPS); found {proc_byte}"))
    })?;
    let r = Reader { path, bytes, processor };
    let word = |k: u64| r.u16(2 * k, BLOCK, "a header word");
    let header = Header {
        parameter_block,
        point_count: word(1)?,
        analog_values_per_frame: word(2)?,
        first_frame: word(3)?,
        last_frame: word(4)?,
        max_interpolation_gap: word(5)?,
        scale: r.f32(12, BLOCK, "the header's scale factor")?,
        data_start_block: word(8)?,
        analog_samples_per_frame: word(9)?,
        frame_rate_hz: r.f32(20, BLOCK, "the header's frame rate")?,
    };
    let n_blocks = bytes[(parameter_offset + 2) as usize] as u64;
    let section_end = if n_blocks > 0 { (parameter_offset + n_blocks * BLOCK).min(len) } else { len };
    let mut warnings = Vec::new();
    let parameters = read_parameters(&r, parameter_offset + 4, section_end, &mut warnings)?;
    Ok(C3dInfo { processor, header, parameters, parameter_offset, parameter_blocks: n_blocks, warnings })
}

/// Walks the chain of group and parameter records from `start` to `end`.
fn read_parameters(r: &Reader, start: u64, end: u64, warnings: &mut Vec<String>) -> Result<Vec<Parameter>, ReadError> {
    let mut groups: HashMap<u8, String> = HashMap::new();
    let mut params = Vec::new();
    let mut pos = start;
    // Each step moves `pos` strictly forward (or stops), so the loop ends.
    while pos + 2 <= end {
        let name_len_signed = r.u8(pos, end, "a parameter record")? as i8;
        let id = r.u8(pos + 1, end, "a parameter record")? as i8;
        if name_len_signed == 0 || id == 0 {
            break;
        }
        let name_len = name_len_signed.unsigned_abs() as u64;
        let name = decode_text(r.slice_within(pos + 2, name_len, end, "a parameter name")?);
        let next_at = pos + 2 + name_len;
        let next = r.i16(next_at, end, "the offset to the next parameter record")?;
        let body = next_at + 2;
        let group_id = id.unsigned_abs();
        // Where this record's content ends, from its own lengths.
        let content_end;
        if id < 0 {
            let desc_len = r.u8(body, end, "a group description length")? as u64;
            r.slice_within(body + 1, desc_len, end, "a group description")?;
            content_end = body + 1 + desc_len;
            groups.entry(group_id).or_insert(name);
        } else {
            let kind = r.u8(body, end, "a parameter type")? as i8;
            let n_dims = r.u8(body + 1, end, "a parameter's number of dimensions")? as u64;
            let dims: Vec<usize> = r
                .slice_within(body + 2, n_dims, end, "a parameter's dimensions")?
                .iter()
                .map(|&d| d as usize)
                .collect();
            // Up to 255 dimensions of up to 255 each: the product can overflow; anything
            // that big cannot be in the file anyway.
            let count = dims.iter().try_fold(1u64, |acc, &d| acc.checked_mul(d as u64)).filter(|&c| c <= r.len());
            let data_at = body + 2 + n_dims;
            let elem = match kind {
                -1 | 1 => 1u64,
                2 => 2,
                4 => 4,
                _ => {
                    let skip_to = next_at.checked_add_signed(next as i64).filter(|&n| n >= body);
                    match skip_to {
                        Some(n) if next != 0 && n < end => {
                            warnings.push(format!("parameter {name} (byte {pos}) has unknown type {kind}; skipped"));
                            pos = n;
                            continue;
                        }
                        _ => {
                            return Err(
                                r.err(body, format!("parameter type -1, 1, 2 or 4 for parameter {name}; found {kind}"))
                            )
                        }
                    }
                }
            };
            let size = count.and_then(|c| c.checked_mul(elem)).unwrap_or(u64::MAX);
            let data = r.slice_within(data_at, size, end, "a parameter's values")?;
            let value = match kind {
                -1 => ParamValue::Char(data.to_vec()),
                1 => ParamValue::Byte(data.to_vec()),
                2 => ParamValue::Int(data.chunks_exact(2).map(|c| r.processor.i16([c[0], c[1]])).collect()),
                _ => {
                    ParamValue::Float(data.chunks_exact(4).map(|c| r.processor.f32([c[0], c[1], c[2], c[3]])).collect())
                }
            };
            let desc_at = data_at + size;
            let desc_len = r.u8(desc_at, end, "a parameter description length")? as u64;
            let description = decode_text(r.slice_within(desc_at + 1, desc_len, end, "a parameter description")?);
            content_end = desc_at + 1 + desc_len;
            params.push(Parameter {
                group: String::new(),
                group_id,
                name,
                locked: name_len_signed < 0,
                dims,
                value,
                description,
                data_offset: data_at,
            });
        }
        if next == 0 {
            break;
        }
        match next_at.checked_add_signed(next as i64) {
            // The next record cannot start inside this one.
            Some(n) if n >= content_end && n < end => pos = n,
            _ => {
                // A pointer out of the section, backwards or into this record. Sample 02's
                // SGI file has one
                // (POINT:LABELS's offset written little-endian in a big-endian file): the
                // record's own lengths say where the next one starts.
                let what = match params.last() {
                    Some(p) if id > 0 => match groups.get(&group_id) {
                        Some(g) => format!("parameter {g}:{}", p.name),
                        None => format!("parameter {}", p.name),
                    },
                    _ => format!("record at byte {pos}"),
                };
                warnings.push(format!(
                    "{what}: offset to the next record ({next}) points outside the parameter \
                     section (bytes {start}..{end}); continued after the record's contents"
                ));
                pos = content_end;
            }
        }
    }
    for p in &mut params {
        if let Some(g) = groups.get(&p.group_id) {
            p.group = g.clone();
        }
    }
    Ok(params)
}

/// A number and the byte it was read from.
#[derive(Clone, Copy)]
struct Located {
    value: f64,
    offset: u64,
}

fn number(info: &C3dInfo, group: &str, name: &str) -> Option<Located> {
    let p = info.parameter(group, name)?;
    Some(Located { value: p.first_number()?, offset: p.data_offset })
}

fn count(info: &C3dInfo, group: &str, name: &str) -> Option<(u64, u64)> {
    let p = info.parameter(group, name)?;
    Some((p.count()?, p.data_offset))
}

/// A 32-bit frame number from TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD (two unsigned 16-bit
/// words, low then high).
fn trial_field(info: &C3dInfo, name: &str) -> Option<u64> {
    let p = info.parameter("TRIAL", name)?;
    match &p.value {
        ParamValue::Int(v) if !v.is_empty() => {
            let lo = v[0] as u16 as u64;
            let hi = v.get(1).map_or(0, |&h| h as u16 as u64);
            Some(lo | (hi << 16))
        }
        _ => p.count(),
    }
}

/// The lab axis the file says points up: `POINT:Y_SCREEN` (`+Z`, `-Y` …), else Z (the C3D
/// convention of Vicon, Qualisys and most systems).
fn up_axis(info: &C3dInfo, warnings: &mut Vec<String>) -> Option<(SignedAxis, String)> {
    let said = info.parameter("POINT", "Y_SCREEN").and_then(|p| p.strings().into_iter().next());
    match said {
        Some(s) if !s.trim().is_empty() => match SignedAxis::parse(&s) {
            Some(a) => Some((a, format!("POINT:Y_SCREEN = {}", s.trim()))),
            None => {
                warnings.push(format!("POINT:Y_SCREEN {:?} is not an axis like +Z; took Z as up", s));
                Some((SignedAxis::Z, "C3D convention (Z up; POINT:Y_SCREEN unreadable)".into()))
            }
        },
        _ => Some((SignedAxis::Z, "C3D convention (Z up; no POINT:Y_SCREEN)".into())),
    }
}

/// Parses a trial from the bytes of `path`.
pub fn parse(path: &Path, bytes: &[u8], options: &ReadOptions) -> Result<Trial, ReadError> {
    parse_selecting(path, bytes, options, None).map(|(trial, _)| trial)
}

/// The open file a part of which is read ([`read_selecting`]): its points are read from it
/// run by run, never the whole data section at once.
#[derive(Clone, Copy)]
enum Source<'a> {
    /// The file's bytes, all in memory.
    Bytes(&'a [u8]),
    /// The data section of an open file from `offset`, read as it is decoded.
    File { file: &'a std::fs::File, offset: u64 },
}

/// Room for this much of a data section at a time, a thread, when it is read from the file.
const RUN_BYTES: usize = 4 << 20;

/// Reads `buf.len()` bytes at `offset` of `file`.
fn read_at(file: &std::fs::File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
    }
    #[cfg(windows)]
    {
        let mut done = 0;
        while done < buf.len() {
            match std::os::windows::fs::FileExt::seek_read(file, &mut buf[done..], offset + done as u64)? {
                0 => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                k => done += k,
            }
        }
        Ok(())
    }
    #[cfg(not(any(unix, windows)))]
    {
        let _ = (file, buf, offset);
        Err(std::io::ErrorKind::Unsupported.into())
    }
}

/// [`parse_selecting`] of a file read in parts: its header and parameters first, then only
/// its points, a run of frames at a time (the data section is never held whole: a 640 MB file
/// read for 5 of its 40 markers takes the memory of those 5). Analog channels are not read
/// (the trial has none). `None` where the file's layout does not allow it (no parameter block
/// count): read it whole then.
pub fn read_selecting(
    path: &Path,
    file: &std::fs::File,
    options: &ReadOptions,
    select: crate::Selection,
) -> Result<Option<(Trial, Vec<String>)>, ReadError> {
    let io = |source| ReadError::Io { path: path.to_path_buf(), source };
    let len = file.metadata().map_err(io)?.len();
    let mut head = vec![0u8; len.min(BLOCK) as usize];
    read_at(file, &mut head, 0).map_err(io)?;
    if head.len() < BLOCK as usize || head[1] != KEY || head[0] == 0 {
        return Ok(None);
    }
    let parameter_offset = (head[0] as u64 - 1) * BLOCK;
    let mut count = [0u8; 1];
    if parameter_offset + 4 > len || read_at(file, &mut count, parameter_offset + 2).is_err() || count[0] == 0 {
        return Ok(None);
    }
    // The header and the parameter section: everything the parser reads but the samples.
    let prefix = (parameter_offset + count[0] as u64 * BLOCK).clamp(BLOCK, len);
    let mut bytes = vec![0u8; prefix as usize];
    read_at(file, &mut bytes, 0).map_err(io)?;
    parse_with(path, &bytes, options, Some(select), Some((file, len))).map(Some)
}

/// [`parse`], decoding only the points `select` keeps (all without it); also the names of
/// every point of the file.
pub fn parse_selecting(
    path: &Path,
    bytes: &[u8],
    options: &ReadOptions,
    select: Option<crate::Selection>,
) -> Result<(Trial, Vec<String>), ReadError> {
    parse_with(path, bytes, options, select, None)
}

/// The parser: `bytes` the whole file, or with `file` = (the open file, its length) the header
/// and parameters alone, the points then read from the file.
fn parse_with(
    path: &Path,
    bytes: &[u8],
    options: &ReadOptions,
    select: Option<crate::Selection>,
    file: Option<(&std::fs::File, u64)>,
) -> Result<(Trial, Vec<String>), ReadError> {
    let info = read_info(path, bytes)?;
    let r = Reader { path, bytes, processor: info.processor };
    let h = &info.header;
    let mut warnings = info.warnings.clone();

    // Storage: POINT:SCALE > 0 integers × scale, < 0 floats.
    let scale = number(&info, "POINT", "SCALE").unwrap_or(Located { value: h.scale, offset: 12 });
    let (mut points, points_at) = count(&info, "POINT", "USED").unwrap_or((h.point_count as u64, 2));
    // C3D counts are 16-bit; a larger (float) count is corrupt, and with 0 frames nothing else
    // would bound what it makes us allocate.
    if points > 65535 {
        return Err(r.err(points_at, format!("at most 65535 points (POINT:USED); found {points}")));
    }
    if !scale.value.is_finite() || (scale.value == 0.0 && points > 0) {
        return Err(r.err(scale.offset, format!("a finite nonzero POINT:SCALE; found {}", scale.value)));
    }
    let float = scale.value < 0.0;
    let word: u64 = if float { 4 } else { 2 };

    // Rates.
    let file_rate = number(&info, "POINT", "RATE").unwrap_or(Located { value: h.frame_rate_hz, offset: 20 });
    let rate = match options.rate_hz {
        Some(r) => r,
        None => file_rate.value,
    };
    if !(rate.is_finite() && rate > 0.0) {
        let found = match options.rate_hz {
            Some(given) => format!("the rate given is {given}"),
            None => format!("found {} (give the rate to override it)", file_rate.value),
        };
        return Err(r.err(file_rate.offset, format!("a positive frame rate (POINT:RATE); {found}")));
    }

    // Analog channels and samples per frame.
    let analog_used = match count(&info, "ANALOG", "USED") {
        Some((n, at)) if n > 65535 => {
            return Err(r.err(at, format!("at most 65535 analog channels (ANALOG:USED); found {n}")))
        }
        Some((n, _)) => n,
        None if h.analog_samples_per_frame > 0 => (h.analog_values_per_frame / h.analog_samples_per_frame) as u64,
        None => 0,
    };
    let file_analog_rate = number(&info, "ANALOG", "RATE").map(|l| l.value);
    let spf: u64 = if analog_used == 0 {
        0
    } else {
        let from_rates = match file_analog_rate {
            Some(a) if a.is_finite() && a > 0.0 && file_rate.value > 0.0 => {
                let ratio = a / file_rate.value;
                let k = ratio.round();
                ((ratio - k).abs() <= 1e-6 * ratio && (1.0..=65535.0).contains(&k)).then_some(k as u64)
            }
            _ => None,
        };
        let hv = h.analog_values_per_frame as u64;
        let from_header = if hv > 0 && hv % analog_used == 0 {
            Some(hv / analog_used)
        } else if h.analog_samples_per_frame > 0 {
            Some(h.analog_samples_per_frame as u64)
        } else {
            None
        };
        match (from_rates, from_header) {
            (Some(a), Some(b)) if a != b => {
                warnings.push(format!(
                    "ANALOG:RATE / POINT:RATE gives {a} analog samples per frame, the header \
                     {b}; used {a}"
                ));
                a
            }
            (Some(a), _) => a,
            (None, Some(b)) => {
                if file_analog_rate.is_some() {
                    warnings.push(format!(
                        "ANALOG:RATE is not a whole multiple of POINT:RATE; used the header's \
                         {b} analog samples per frame"
                    ));
                }
                b
            }
            (None, None) => {
                return Err(r.err(
                    18,
                    format!(
                        "the number of analog samples per frame for {analog_used} channels \
                         (ANALOG:RATE / POINT:RATE or the header)"
                    ),
                ))
            }
        }
    };

    // Frames.
    let mut first_frame = h.first_frame as u64;
    let header_frames = if h.last_frame >= h.first_frame { (h.last_frame - h.first_frame) as u64 + 1 } else { 0 };
    let mut frames = count(&info, "POINT", "FRAMES").map_or(header_frames, |c| c.0);
    if let Some((n, _)) = count(&info, "POINT", "LONG_FRAMES") {
        if n > frames {
            frames = n;
        }
    }
    if let (Some(s), Some(e)) = (trial_field(&info, "ACTUAL_START_FIELD"), trial_field(&info, "ACTUAL_END_FIELD")) {
        // Only needed (and only trusted) past what 16 bits can count.
        if e >= s && e - s + 1 > 65535 {
            first_frame = s;
            frames = e - s + 1;
        }
    }

    // Where the data are: after the header and the parameter section. POINT:DATA_START first,
    // the header's word where only it points past the parameters.
    let params_end_block = if info.parameter_blocks > 0 {
        h.parameter_block as u64 + info.parameter_blocks - 1
    } else {
        h.parameter_block as u64
    };
    let param_start = count(&info, "POINT", "DATA_START").map(|c| c.0);
    let header_start = h.data_start_block as u64;
    let valid = |b: u64| b > params_end_block;
    let data_block = match param_start {
        Some(p) if valid(p) => {
            if p != header_start {
                warnings.push(format!("POINT:DATA_START says block {p}, the header {header_start}; used {p}"));
            }
            p
        }
        Some(p) if valid(header_start) => {
            warnings.push(format!(
                "POINT:DATA_START says block {p}, inside the header and parameters (blocks 1 to {params_end_block}); \
                 used the header's block {header_start}"
            ));
            header_start
        }
        None if valid(header_start) => header_start,
        other => {
            let said = other.unwrap_or(header_start);
            return Err(r.err(
                16,
                format!(
                    "a data section after the header and the parameters (block {} or later); the file says block \
                     {said}, which would read header or parameter bytes as samples",
                    params_end_block + 1
                ),
            ));
        }
    };
    // A float POINT:DATA_START can be anything: saturate, and the size check below catches it.
    let data_offset = (data_block - 1).saturating_mul(BLOCK);
    // POINT:USED and the header's point count disagree: the count whose frames fill the data
    // section (to within its last block) is the one the samples were written with.
    let header_points = h.point_count as u64;
    if points != header_points && frames > 0 && count(&info, "POINT", "USED").is_some() {
        let available = file.map_or(r.len(), |f| f.1).saturating_sub(data_offset);
        let analog_words = analog_used * spf;
        let tight = |p: u64| {
            let fb = p * 4 * word + analog_words * word;
            frames.checked_mul(fb).is_some_and(|need| need <= available && available - need < BLOCK)
        };
        match (tight(points), tight(header_points)) {
            (true, false) => warnings.push(format!(
                "POINT:USED says {points} points, the header {header_points}; the data hold {points}: used {points}"
            )),
            (false, true) => {
                warnings.push(format!(
                    "POINT:USED says {points} points, the header {header_points}; the data hold {header_points}: used \
                     {header_points}"
                ));
                points = header_points;
            }
            _ => {
                return Err(r.err(
                    points_at,
                    format!(
                        "one point count: POINT:USED says {points}, the header {header_points}, and the data section \
                         does not tell which"
                    ),
                ))
            }
        }
    }
    // ≤ 65535 × 16 + 65535 × 65535 × 4: no overflow.
    let point_bytes = points * 4 * word;
    let analog_values = analog_used * spf;
    let frame_bytes = point_bytes + analog_values * word;
    let storage = if float { "float" } else { "integer" };
    if frames > 0 && frame_bytes == 0 {
        return Err(r.err(info.parameter_offset, format!("at least one point or analog channel for {frames} frames")));
    }
    let len = file.map_or(r.len(), |f| f.1);
    let available = len.saturating_sub(data_offset);
    let fits = frames.checked_mul(frame_bytes).is_some_and(|need| need <= available);
    if !fits {
        let whole = if frame_bytes == 0 { 0 } else { available / frame_bytes };
        return Err(r.err(
            data_offset.min(len) + whole * frame_bytes,
            format!(
                "frame {} of {frames}: {frame_bytes} bytes ({points} points and {analog_values} \
                 analog values, {storage} storage) from the data section at byte {data_offset}; \
                 the file ends at byte {len}",
                whole + 1
            ),
        ));
    }
    let n = frames as usize; // ≤ the file length: checked above
    let data: &[u8] = if frames == 0 || file.is_some() {
        &[]
    } else {
        let (start, end) = (data_offset as usize, (data_offset + frames * frame_bytes) as usize);
        bytes.get(start..end).ok_or_else(|| r.err(data_offset, "the data section inside the file"))?
    };
    let source = match file {
        Some((file, _)) => Source::File { file, offset: data_offset },
        None => Source::Bytes(data),
    };

    // Units.
    let unit = match options.units {
        Some(u) => u,
        None => {
            let text =
                info.parameter("POINT", "UNITS").and_then(|p| p.strings().into_iter().find(|s| !s.trim().is_empty()));
            match text {
                None => LengthUnit::Millimetre,
                Some(s) => LengthUnit::parse(&s).unwrap_or_else(|| {
                    warnings.push(format!("POINT:UNITS {s:?} is not mm, cm or m; assumed mm"));
                    LengthUnit::Millimetre
                }),
            }
        }
    };
    // Divided by a whole number of units per metre: the correctly rounded metre value.
    let per_m = crate::lines::units_per_metre(unit);

    // Labels.
    let points_n = points as usize;
    // Only as many labels as points: the continuations' zero-width arrays could otherwise give
    // 65536 strings each.
    let mut labels: Vec<String> = info.continued("POINT", "LABELS").flat_map(|p| p.strings()).take(points_n).collect();
    if labels.len() < points_n {
        warnings.push(format!("POINT:LABELS has {} labels for {points_n} points; the rest are unnamed", labels.len()));
    }
    labels.resize(points_n, String::new());
    let (names, name_warnings) = unique_names(&labels);
    warnings.extend(name_warnings);
    let all_names = names.clone();
    let keep: Vec<bool> = match select {
        Some(select) => {
            let mut keep = select(&names, &labels);
            keep.resize(points_n, true);
            keep
        }
        None => vec![true; points_n],
    };
    let kept: Vec<usize> = (0..points_n).filter(|&k| keep[k]).collect();

    // Points.
    let fb = frame_bytes as usize;
    let pb = point_bytes as usize;
    let p = info.processor;
    let scale_abs = scale.value.abs();
    // Decoded by a loop made for the file's storage and processor (the word's reading inlined,
    // nothing decided per sample).
    let positions: Vec<(Vec<[f64; 3]>, Vec<Provenance>)> = if fb == 0 {
        vec![(Vec::new(), Vec::new()); kept.len()]
    } else {
        match (float, p) {
            (true, Processor::Intel) => decode_points(
                source,
                fb,
                pb,
                &kept,
                n,
                |w: [u8; 16]| four_floats(w, |b| f32::from_le_bytes(b) as f64),
                per_m,
            ),
            (true, p) => decode_points(source, fb, pb, &kept, n, |w: [u8; 16]| four_floats(w, |b| p.f32(b)), per_m),
            (false, p) => decode_points(
                source,
                fb,
                pb,
                &kept,
                n,
                |w: [u8; 8]| {
                    let i = |k: usize| p.i16([w[2 * k], w[2 * k + 1]]) as f64;
                    [i(0) * scale_abs, i(1) * scale_abs, i(2) * scale_abs, i(3)]
                },
                per_m,
            ),
        }
        .map_err(|source| ReadError::Io { path: path.to_path_buf(), source })?
    };
    let markers = names
        .into_iter()
        .zip(labels)
        .zip(keep)
        .filter_map(|(named, keep)| keep.then_some(named))
        .zip(positions)
        .map(|((name, label), (positions_m, provenance))| Marker {
            name,
            label,
            positions_m,
            provenance,
            quality: None,
        })
        .collect();

    // Analog (not read from a file read in parts).
    let analog = if analog_used == 0 || file.is_some() {
        None
    } else {
        let channels = analog_used as usize;
        let unsigned = info
            .parameter("ANALOG", "FORMAT")
            .and_then(|p| p.strings().into_iter().next())
            .is_some_and(|s| s.trim().eq_ignore_ascii_case("UNSIGNED"));
        let scales = info.numbers_continued("ANALOG", "SCALE");
        let offsets: Vec<f64> = info
            .continued("ANALOG", "OFFSET")
            .flat_map(|p| match &p.value {
                ParamValue::Int(v) if unsigned => v.iter().map(|&x| x as u16 as f64).collect(),
                _ => p.numbers(),
            })
            .collect();
        let gen_scale = number(&info, "ANALOG", "GEN_SCALE").map_or(1.0, |l| l.value);
        let factor: Vec<(f64, f64)> = (0..channels)
            .map(|c| (offsets.get(c).copied().unwrap_or(0.0), scales.get(c).copied().unwrap_or(1.0) * gen_scale))
            .collect();
        let spf_n = spf as usize;
        let mut values: Vec<Vec<f64>> = vec![Vec::with_capacity(n * spf_n); channels];
        let w = word as usize;
        // fb > 0 here (a channel and at least one sample per frame), but say so.
        for frame in data.chunks_exact(fb.max(1)) {
            for (k, v) in frame[pb..].chunks_exact(w).enumerate() {
                let raw = if float {
                    p.f32([v[0], v[1], v[2], v[3]])
                } else if unsigned {
                    p.u16([v[0], v[1]]) as f64
                } else {
                    p.i16([v[0], v[1]]) as f64
                };
                let c = k % channels;
                let (offset, s) = factor[c];
                values[c].push((raw - offset) * s);
            }
        }
        let mut labels: Vec<String> =
            info.continued("ANALOG", "LABELS").flat_map(|p| p.strings()).take(channels).collect();
        labels.resize(channels, String::new());
        let mut units: Vec<String> =
            info.continued("ANALOG", "UNITS").flat_map(|p| p.strings()).take(channels).collect();
        units.resize(channels, String::new());
        let sample_rate_hz = match (options.rate_hz, file_analog_rate) {
            (None, Some(a)) if a.is_finite() && a > 0.0 => a,
            _ => rate * spf as f64,
        };
        Some(Analog { sample_rate_hz, labels, units, channels: values })
    };

    let up_axis = up_axis(&info, &mut warnings);
    let first = first_frame as i64;
    Ok((
        Trial {
            dims: 3,
            sample_rate_hz: rate,
            frame_numbers: (first..first + n as i64).collect(),
            start_time_s: 0.0,
            markers,
            source_unit: unit,
            analog,
            warnings,
            up_axis,
            target_m: None,
        },
        all_names,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    // ---- A minimal C3D writer, for building files by hand ----

    /// A parameter value to write.
    enum V {
        I(Vec<i16>),
        F(Vec<f32>),
        /// A 1-D character parameter.
        S(&'static str),
        /// A 2-D character array, columns padded to the longest.
        L(Vec<String>),
        /// Anything, as raw type, dimensions and bytes.
        Raw(i8, Vec<u8>, Vec<u8>),
    }

    struct P {
        group: u8,
        name: &'static str,
        value: V,
    }

    fn p(group: &str, name: &'static str, value: V) -> P {
        let group = match group {
            "POINT" => 1,
            "ANALOG" => 2,
            "TRIAL" => 3,
            _ => panic!("group {group}"),
        };
        P { group, name, value }
    }

    fn proc_byte(proc: Processor) -> u8 {
        match proc {
            Processor::Intel => 84,
            Processor::Dec => 85,
            Processor::Mips => 86,
        }
    }

    fn put_i16(out: &mut Vec<u8>, proc: Processor, v: i16) {
        match proc {
            Processor::Mips => out.extend(v.to_be_bytes()),
            _ => out.extend(v.to_le_bytes()),
        }
    }

    fn put_f32(out: &mut Vec<u8>, proc: Processor, v: f32) {
        match proc {
            Processor::Intel => out.extend(v.to_le_bytes()),
            Processor::Mips => out.extend(v.to_be_bytes()),
            Processor::Dec => {
                // IEEE × 4 has the DEC bit pattern; DEC stores the high word first.
                let b = (v * 4.0).to_bits();
                out.extend(((b >> 16) as u16).to_le_bytes());
                out.extend((b as u16).to_le_bytes());
            }
        }
    }

    /// Header fields the tests set; the parameter and data blocks are laid out by `build`.
    struct H {
        points: u16,
        analog_values: u16,
        first: u16,
        last: u16,
        scale: f32,
        spf: u16,
        rate: f32,
    }

    fn build(proc: Processor, h: &H, params: &[P], data: &[u8]) -> Vec<u8> {
        let mut recs = Vec::new();
        for (id, name) in [(1i8, "POINT"), (2, "ANALOG"), (3, "TRIAL")] {
            recs.push(name.len() as u8);
            recs.push((-id) as u8);
            recs.extend(name.as_bytes());
            put_i16(&mut recs, proc, 3);
            recs.push(0);
        }
        for (k, prm) in params.iter().enumerate() {
            let (kind, dims, bytes): (i8, Vec<u8>, Vec<u8>) = match &prm.value {
                V::I(v) => {
                    let mut b = Vec::new();
                    v.iter().for_each(|&x| put_i16(&mut b, proc, x));
                    let dims = if v.len() == 1 { vec![] } else { vec![v.len() as u8] };
                    (2, dims, b)
                }
                V::F(v) => {
                    let mut b = Vec::new();
                    v.iter().for_each(|&x| put_f32(&mut b, proc, x));
                    let dims = if v.len() == 1 { vec![] } else { vec![v.len() as u8] };
                    (4, dims, b)
                }
                V::S(s) => (-1, vec![s.len() as u8], s.as_bytes().to_vec()),
                V::L(v) => {
                    let w = v.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
                    let mut b = Vec::new();
                    for s in v {
                        b.extend(format!("{s:<w$}").as_bytes());
                    }
                    (-1, vec![w as u8, v.len() as u8], b)
                }
                V::Raw(kind, dims, bytes) => (*kind, dims.clone(), bytes.clone()),
            };
            recs.push(prm.name.len() as u8);
            recs.push(prm.group);
            recs.extend(prm.name.as_bytes());
            let next = 2 + 1 + 1 + dims.len() + bytes.len() + 1;
            let last = k + 1 == params.len();
            put_i16(&mut recs, proc, if last { 0 } else { next as i16 });
            recs.push(kind as u8);
            recs.push(dims.len() as u8);
            recs.extend(&dims);
            recs.extend(&bytes);
            recs.push(0);
        }
        let n_blocks = (4 + recs.len()).div_ceil(512);
        let data_block = 2 + n_blocks;
        let mut out = vec![2u8, KEY];
        for w in [h.points, h.analog_values, h.first, h.last, 0] {
            put_i16(&mut out, proc, w as i16);
        }
        put_f32(&mut out, proc, h.scale);
        put_i16(&mut out, proc, data_block as i16);
        put_i16(&mut out, proc, h.spf as i16);
        put_f32(&mut out, proc, h.rate);
        out.resize(512, 0);
        out.extend([1, KEY, n_blocks as u8, proc_byte(proc)]);
        out.extend(&recs);
        out.resize((data_block - 1) * 512, 0);
        out.extend(data);
        out.resize(out.len().div_ceil(512) * 512, 0);
        out
    }

    /// Point samples: `frames × points` of (x, y, z, residual) in file units.
    fn point_data(proc: Processor, scale: f32, samples: &[[f32; 4]]) -> Vec<u8> {
        let mut out = Vec::new();
        for s in samples {
            if scale < 0.0 {
                s.iter().for_each(|&v| put_f32(&mut out, proc, v));
            } else {
                for &v in &s[..3] {
                    put_i16(&mut out, proc, (v / scale).round() as i16);
                }
                put_i16(&mut out, proc, s[3] as i16);
            }
        }
        out
    }

    /// A file of `points` points and `frames` frames, standard parameters, sample
    /// (f, i) = (f + 10 i, 2 f, -3 i) with residual 1 (except where `invalid(f, i)`).
    fn simple(
        proc: Processor,
        scale: f32,
        points: usize,
        frames: usize,
        invalid: impl Fn(usize, usize) -> bool,
        extra: Vec<P>,
    ) -> Vec<u8> {
        let mut samples = Vec::new();
        for f in 0..frames {
            for i in 0..points {
                let r = if invalid(f, i) { -1.0 } else { 1.0 };
                samples.push([(f + 10 * i) as f32, 2.0 * f as f32, -3.0 * i as f32, r]);
            }
        }
        let labels = (0..points).map(|i| format!("M{i}")).collect();
        let mut params = vec![
            p("POINT", "USED", V::I(vec![points as i16])),
            p("POINT", "FRAMES", V::I(vec![frames as i16])),
            p("POINT", "SCALE", V::F(vec![scale])),
            p("POINT", "RATE", V::F(vec![100.0])),
            p("POINT", "UNITS", V::S("mm")),
            p("POINT", "LABELS", V::L(labels)),
            p("ANALOG", "USED", V::I(vec![0])),
        ];
        // Later parameters win: replace same-named defaults.
        for e in extra {
            params.retain(|q| !(q.group == e.group && q.name == e.name));
            params.push(e);
        }
        let h =
            H { points: points as u16, analog_values: 0, first: 1, last: frames as u16, scale, spf: 0, rate: 100.0 };
        build(proc, &h, &params, &point_data(proc, scale, &samples))
    }

    /// Equal within rounding of the unit conversion.
    #[track_caller]
    fn close(a: [f64; 3], b: [f64; 3]) {
        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-15), "{a:?} vs {b:?}");
    }

    fn path() -> PathBuf {
        PathBuf::from("synthetic.c3d")
    }

    fn read(bytes: &[u8]) -> Result<Trial, ReadError> {
        parse(&path(), bytes, &ReadOptions::default())
    }

    /// The offset and message of a `Binary` error (panics on success or another error).
    fn binary_err(r: Result<Trial, ReadError>) -> (u64, String) {
        match r {
            Err(ReadError::Binary { offset, expected, .. }) => (offset, expected),
            Err(e) => panic!("expected a Binary error, got {e}"),
            Ok(t) => panic!("expected an error, got a trial of {} frames", t.n_frames()),
        }
    }

    /// Where the data section of a `simple` file starts.
    fn data_offset(bytes: &[u8]) -> u64 {
        (u16::from_le_bytes([bytes[16], bytes[17]]) as u64 - 1) * 512
    }

    // ---- What is read ----

    #[test]
    fn c3d_integer_storage_scales_samples_and_negative_residual_is_missing() {
        let b = simple(Processor::Intel, 0.5, 2, 4, |f, i| f == 2 && i == 1, vec![]);
        let t = read(&b).expect("parse");
        t.check().expect("invariants");
        assert_eq!(t.dims, 3);
        assert_eq!(t.n_frames(), 4);
        assert_eq!(t.frame_numbers, [1, 2, 3, 4]);
        assert_eq!(t.sample_rate_hz, 100.0);
        assert_eq!(t.start_time_s, 0.0);
        assert_eq!(t.source_unit, LengthUnit::Millimetre);
        assert_eq!(t.marker_names(), ["M0", "M1"]);
        // Sample (3, 1) = (13, 6, -3) mm.
        close(t.markers[1].positions_m[3], [0.013, 0.006, -0.003]);
        assert!(!t.markers[1].is_present(2));
        assert_eq!(t.markers[1].present_count(), 3);
        assert!(t.analog.is_none());
        assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    }

    #[test]
    fn c3d_float_storage_reads_floats_in_every_processor_format() {
        let mut first: Option<Trial> = None;
        for proc in [Processor::Intel, Processor::Dec, Processor::Mips] {
            for scale in [-0.25f32, 0.25] {
                let b = simple(proc, scale, 3, 5, |f, i| f == i, vec![]);
                let t = read(&b).unwrap_or_else(|e| panic!("{proc:?} {scale}: {e}"));
                assert_eq!(t.markers[2].positions_m[4], [0.024, 0.008, -0.006], "{proc:?}");
                assert_eq!(t.markers[0].present_count(), 4, "{proc:?}");
                match &first {
                    None => first = Some(t),
                    // Every encoding of the same numbers reads alike (NaN where missing).
                    Some(f) => {
                        for (a, b) in f.markers.iter().zip(&t.markers) {
                            assert_eq!(a.provenance, b.provenance, "{proc:?} {scale}");
                            for (p, q) in a.positions_m.iter().zip(&b.positions_m) {
                                for k in 0..3 {
                                    assert!(
                                        p[k] == q[k] || (p[k].is_nan() && q[k].is_nan()),
                                        "{proc:?} {scale}: {p:?} vs {q:?}"
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn c3d_dec_float_conversion_matches_known_values() {
        // DEC 1.0: exponent 129, fraction 0 → 0x4080_0000, high word first.
        assert_eq!(dec_f32([0x80, 0x40, 0x00, 0x00]), 1.0);
        assert_eq!(dec_f32([0x80, 0xc0, 0x00, 0x00]), -1.0);
        // 0.5 → 0x4000_0000; 3.0 → 0x4140_0000.
        assert_eq!(dec_f32([0x00, 0x40, 0x00, 0x00]), 0.5);
        assert_eq!(dec_f32([0x40, 0x41, 0x00, 0x00]), 3.0);
        // Exponent 0 is zero, whatever the fraction; with the sign set (the reserved operand,
        // or −0.0 written by the reverse of the /4 trick) −0.0, not missing.
        assert_eq!(dec_f32([0x12, 0x00, 0x34, 0x56]), 0.0);
        let z = dec_f32([0x00, 0x80, 0x00, 0x00]);
        assert!(z == 0.0 && z.is_sign_negative());
        // Exponent 255 (infinity to IEEE) is a large finite number to DEC.
        assert!(dec_f32([0x80, 0x7f, 0x00, 0x00]).is_finite());
        // The swap-words-and-divide-by-4 reading agrees on ordinary numbers.
        for v in [1e-3f32, -123.456, 2047.9, 0.083_333_336] {
            let mut b = Vec::new();
            put_f32(&mut b, Processor::Dec, v);
            assert_eq!(dec_f32([b[0], b[1], b[2], b[3]]), v as f64);
        }
    }

    #[test]
    fn c3d_units_cm_and_m_convert_and_unknown_units_warn_and_assume_mm() {
        let b = simple(Processor::Intel, 1.0, 2, 2, |_, _| false, vec![p("POINT", "UNITS", V::S("cm"))]);
        let t = read(&b).expect("parse");
        assert_eq!(t.source_unit, LengthUnit::Centimetre);
        close(t.markers[1].positions_m[1], [0.11, 0.02, -0.03]);
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "UNITS", V::S("m "))]);
        assert_eq!(read(&b).expect("parse").source_unit, LengthUnit::Metre);
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "UNITS", V::S("in"))]);
        let t = read(&b).expect("parse");
        assert_eq!(t.source_unit, LengthUnit::Millimetre);
        assert!(t.warnings.iter().any(|w| w.contains("\"in\"")), "{:?}", t.warnings);
        // The option wins, without a warning.
        let options = ReadOptions { rate_hz: None, units: Some(LengthUnit::Metre) };
        let t = parse(&path(), &b, &options).expect("parse");
        assert_eq!(t.source_unit, LengthUnit::Metre);
        assert_eq!(t.markers[0].positions_m[1], [1.0, 2.0, 0.0]);
        assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    }

    #[test]
    fn c3d_repeated_and_empty_labels_are_made_unique_with_warnings() {
        let labels = vec!["RKNE".to_string(), String::new(), "RKNE".to_string()];
        let b = simple(Processor::Intel, 1.0, 3, 1, |_, _| false, vec![p("POINT", "LABELS", V::L(labels))]);
        let t = read(&b).expect("parse");
        t.check().expect("invariants");
        let labels: Vec<&str> = t.markers.iter().map(|m| m.label.as_str()).collect();
        assert_eq!(labels, ["RKNE", "", "RKNE"]);
        assert_eq!(t.marker_names(), ["RKNE", "unnamed_2", "RKNE_2"]);
        assert_eq!(t.warnings.len(), 2, "{:?}", t.warnings);
    }

    #[test]
    fn c3d_labels_past_255_continue_into_labels2_and_only_used_points_are_kept() {
        let n = 300;
        let all: Vec<String> = (0..n + 5).map(|i| format!("P{i}")).collect();
        let b = simple(
            Processor::Intel,
            1.0,
            n,
            1,
            |_, _| false,
            vec![p("POINT", "LABELS", V::L(all[..255].to_vec())), p("POINT", "LABELS2", V::L(all[255..].to_vec()))],
        );
        let t = read(&b).expect("parse");
        assert_eq!(t.markers.len(), n);
        assert_eq!(t.markers[255].label, "P255");
        assert_eq!(t.markers[n - 1].label, format!("P{}", n - 1));
        // Fewer labels than points: the rest are unnamed, with a warning.
        let b = simple(Processor::Intel, 1.0, 3, 1, |_, _| false, vec![p("POINT", "LABELS", V::L(vec!["A".into()]))]);
        let t = read(&b).expect("parse");
        assert_eq!(t.marker_names(), ["A", "unnamed_2", "unnamed_3"]);
        assert!(t.warnings.iter().any(|w| w.contains("1 labels for 3 points")));
    }

    #[test]
    fn c3d_analog_channels_are_offset_and_scaled_per_channel_and_by_gen_scale() {
        let (points, frames, channels, spf) = (1usize, 3usize, 2usize, 4usize);
        let mut data = Vec::new();
        for f in 0..frames {
            for v in [f as f32, 0.0, 0.0, 1.0] {
                put_i16(&mut data, Processor::Intel, v as i16);
            }
            for s in 0..spf {
                for c in 0..channels {
                    put_i16(&mut data, Processor::Intel, (100 * c + 10 * f + s) as i16);
                }
            }
        }
        let params = vec![
            p("POINT", "USED", V::I(vec![points as i16])),
            p("POINT", "FRAMES", V::I(vec![frames as i16])),
            p("POINT", "SCALE", V::F(vec![1.0])),
            p("POINT", "RATE", V::F(vec![50.0])),
            p("ANALOG", "USED", V::I(vec![channels as i16])),
            p("ANALOG", "RATE", V::F(vec![200.0])),
            p("ANALOG", "SCALE", V::F(vec![2.0, -0.5])),
            p("ANALOG", "OFFSET", V::I(vec![1, 100])),
            p("ANALOG", "GEN_SCALE", V::F(vec![0.5])),
            p("ANALOG", "LABELS", V::L(vec!["FX".into(), "EMG".into()])),
            p("ANALOG", "UNITS", V::L(vec!["N".into(), "V".into()])),
        ];
        let h = H {
            points: 1,
            analog_values: (channels * spf) as u16,
            first: 5,
            last: 7,
            scale: 1.0,
            spf: spf as u16,
            rate: 50.0,
        };
        let t = read(&build(Processor::Intel, &h, &params, &data)).expect("parse");
        assert_eq!(t.frame_numbers, [5, 6, 7]);
        let a = t.analog.expect("analog");
        assert_eq!(a.sample_rate_hz, 200.0);
        assert_eq!(a.labels, ["FX", "EMG"]);
        assert_eq!(a.units, ["N", "V"]);
        assert_eq!(a.channels[0].len(), frames * spf);
        // Frame 1, sample 2: raw 12 and 112.
        assert_eq!(a.channels[0][6], (12.0 - 1.0) * 2.0 * 0.5);
        assert_eq!(a.channels[1][6], (112.0 - 100.0) * -0.5 * 0.5);
        close(t.markers[0].positions_m[2], [0.002, 0.0, 0.0]);
    }

    #[test]
    fn c3d_more_than_65535_frames_come_from_trial_fields() {
        let frames = 70_000usize;
        let b = simple(
            Processor::Intel,
            1.0,
            1,
            frames,
            |_, _| false,
            vec![
                p("POINT", "FRAMES", V::I(vec![-1])), // 65535, saturated
                p("TRIAL", "ACTUAL_START_FIELD", V::I(vec![3, 0])),
                p("TRIAL", "ACTUAL_END_FIELD", V::I(vec![(70_002u32 & 0xffff) as u16 as i16, 1])),
            ],
        );
        let t = read(&b).expect("parse");
        assert_eq!(t.n_frames(), frames);
        assert_eq!(t.frame_numbers[0], 3);
        assert_eq!(t.frame_numbers[frames - 1], 70_002);
        // x = frame index, which wraps in int16 past 32767: check an early one.
        assert_eq!(t.markers[0].positions_m[1000][0], 1.0);
    }

    #[test]
    fn c3d_rate_option_wins_over_the_file() {
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![]);
        let options = ReadOptions { rate_hz: Some(60.0), units: None };
        assert_eq!(parse(&path(), &b, &options).expect("parse").sample_rate_hz, 60.0);
    }

    #[test]
    fn c3d_read_info_exposes_header_and_parameters() {
        let b = simple(Processor::Mips, 0.5, 2, 3, |_, _| false, vec![]);
        let info = read_info(&path(), &b).expect("info");
        assert_eq!(info.processor, Processor::Mips);
        assert_eq!(info.header.point_count, 2);
        assert_eq!(info.header.last_frame, 3);
        assert_eq!(info.header.scale, 0.5);
        let used = info.parameter("point", "used").expect("POINT:USED");
        assert_eq!(used.group, "POINT");
        assert_eq!(used.count(), Some(2));
        assert_eq!(info.strings_continued("POINT", "LABELS"), ["M0", "M1"]);
    }

    // ---- Hostile input: an error, never a panic, a hang or a huge allocation ----

    #[test]
    fn c3d_empty_file_is_an_error() {
        assert!(matches!(read(&[]), Err(ReadError::Empty { .. })));
    }

    #[test]
    fn c3d_short_file_is_an_error_at_its_end() {
        for n in [1usize, 2, 100, 511] {
            let mut b = vec![0u8; n];
            if n > 1 {
                b[0] = 2;
                b[1] = KEY;
            }
            let (offset, expected) = binary_err(read(&b));
            assert_eq!(offset, n as u64, "{expected}");
        }
        // A header and no parameter section.
        let b = simple(Processor::Intel, 1.0, 1, 1, |_, _| false, vec![]);
        let (offset, _) = binary_err(read(&b[..600]));
        assert!(offset <= 600);
    }

    #[test]
    fn c3d_garbage_bytes_are_an_error() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..200 {
            let n = 512 + (next() % 4096) as usize;
            let mut b: Vec<u8> = (0..n).map(|_| next() as u8).collect();
            if b[1] == KEY {
                b[1] = 0;
            }
            let (offset, expected) = binary_err(read(&b));
            assert_eq!(offset, 1, "{expected}");
        }
        // With a valid key and processor, garbage parameters and data: any outcome but a panic.
        for _ in 0..500 {
            let n = 1024 + (next() % 8192) as usize;
            let mut b: Vec<u8> = (0..n).map(|_| next() as u8).collect();
            b[0] = 2;
            b[1] = KEY;
            b[515] = 84 + (next() % 3) as u8;
            let _ = read(&b);
        }
    }

    #[test]
    fn c3d_parameter_section_pointer_past_the_end_is_an_error_at_byte_0() {
        let mut b = simple(Processor::Intel, 1.0, 1, 1, |_, _| false, vec![]);
        b[0] = 200;
        let (offset, expected) = binary_err(read(&b));
        assert_eq!(offset, 0);
        assert!(expected.contains("block 200"), "{expected}");
        b[0] = 0;
        assert_eq!(binary_err(read(&b)).0, 0);
    }

    #[test]
    fn c3d_unknown_processor_is_an_error_at_parameter_byte_4() {
        let mut b = simple(Processor::Intel, 1.0, 1, 1, |_, _| false, vec![]);
        b[515] = 83;
        let (offset, expected) = binary_err(read(&b));
        assert_eq!(offset, 515);
        assert!(expected.contains("processor"), "{expected}");
    }

    #[test]
    fn c3d_frames_claimed_as_a_billion_is_an_error_before_allocating() {
        // 1 point, 2 frames of data, but POINT:FRAMES (a float here) says 10^9.
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "FRAMES", V::F(vec![1e9]))]);
        let (offset, expected) = binary_err(read(&b));
        // The file is padded to a whole block: 512 bytes of data section, 64 whole frames.
        assert_eq!(offset, data_offset(&b) + 64 * 8, "{expected}");
        assert!(expected.contains("of 1000000000"), "{expected}");
        // The same through TRIAL:ACTUAL_END_FIELD (10^9 = 0x3b9a_ca00).
        let b = simple(
            Processor::Intel,
            1.0,
            1,
            2,
            |_, _| false,
            vec![
                p("TRIAL", "ACTUAL_START_FIELD", V::I(vec![1, 0])),
                p("TRIAL", "ACTUAL_END_FIELD", V::I(vec![0xca00u16 as i16, 0x3b9a])),
            ],
        );
        let (_, expected) = binary_err(read(&b));
        assert!(expected.contains("of 1000000000"), "{expected}");
        // And many points: POINT:USED = 65535 (written -1).
        // The header says 1 and the data hold 1 point a frame: the disagreement is resolved by
        // the data, with a warning, and nothing is allocated for 65535.
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "USED", V::I(vec![-1]))]);
        let t = read(&b).expect("read by the data's point count");
        assert_eq!(t.markers.len(), 1);
        assert!(t.warnings.iter().any(|w| w.contains("POINT:USED says 65535")), "{:?}", t.warnings);
        // A float POINT:USED of 10^9 with no frames: bounded before any marker is made.
        let b = simple(Processor::Intel, 1.0, 1, 0, |_, _| false, vec![p("POINT", "USED", V::F(vec![1e9]))]);
        let info = read_info(&path(), &b).expect("info");
        let at = info.parameter("POINT", "USED").expect("USED").data_offset;
        let (offset, expected) = binary_err(read(&b));
        assert_eq!(offset, at, "{expected}");
    }

    #[test]
    fn c3d_data_start_past_the_end_is_an_error() {
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "DATA_START", V::I(vec![30000]))]);
        let (offset, expected) = binary_err(read(&b));
        assert_eq!(offset, b.len() as u64, "{expected}");
        // POINT:DATA_START 0 (inside the header) with a sound header word: the header's, warned.
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "DATA_START", V::I(vec![0]))]);
        let t = read(&b).expect("read from the header's data block");
        assert!(t.warnings.iter().any(|w| w.contains("inside the header and parameters")), "{:?}", t.warnings);
    }

    #[test]
    fn c3d_zero_or_negative_rate_is_an_error_at_the_rate() {
        for rate in [0.0f32, -50.0, f32::NAN] {
            let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "RATE", V::F(vec![rate]))]);
            let info = read_info(&path(), &b).expect("info");
            let at = info.parameter("POINT", "RATE").expect("rate").data_offset;
            let (offset, expected) = binary_err(read(&b));
            assert_eq!(offset, at, "{expected}");
            assert!(expected.contains("positive frame rate"), "{expected}");
            // Given from outside, the rate rescues the file.
            let options = ReadOptions { rate_hz: Some(120.0), units: None };
            assert_eq!(parse(&path(), &b, &options).expect("parse").sample_rate_hz, 120.0);
        }
        // No POINT:RATE and a zero header rate: an error at the header's rate, byte 20.
        let mut b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "RATE", V::S("x"))]);
        b[20..24].copy_from_slice(&0f32.to_le_bytes());
        assert_eq!(binary_err(read(&b)).0, 20);
    }

    #[test]
    fn c3d_zero_scale_with_points_is_an_error() {
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "SCALE", V::F(vec![0.0]))]);
        let (_, expected) = binary_err(read(&b));
        assert!(expected.contains("POINT:SCALE"), "{expected}");
    }

    #[test]
    fn c3d_parameter_with_huge_dimensions_is_an_error_not_an_allocation() {
        // 7 dimensions of 255: 255^7 ≈ 7e16 values claimed.
        let raw = V::Raw(4, vec![255; 7], vec![0; 8]);
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "HUGE", raw)]);
        let (_, expected) = binary_err(read(&b));
        assert!(expected.contains("parameter's values"), "{expected}");
        // 255 dimensions of 255: the product overflows u64.
        let raw = V::Raw(2, vec![255; 255], vec![]);
        let b = simple(Processor::Intel, 1.0, 1, 2, |_, _| false, vec![p("POINT", "HUGE", raw)]);
        binary_err(read(&b));
    }

    #[test]
    fn c3d_backward_or_outside_parameter_offsets_do_not_loop() {
        // Patch every record's offset-to-next to point backwards (-2: at itself), then past the
        // section: the reader must step over each record by its own lengths and finish.
        for bad in [-2i16, -100, 0x3f01] {
            let mut b = simple(Processor::Intel, 1.0, 2, 3, |_, _| false, vec![]);
            let mut pos = 516usize;
            let mut patched = 0;
            while b[pos] != 0 && b[pos + 1] != 0 {
                let name_len = (b[pos] as i8).unsigned_abs() as usize;
                let at = pos + 2 + name_len;
                let next = i16::from_le_bytes([b[at], b[at + 1]]);
                if next == 0 {
                    break;
                }
                b[at..at + 2].copy_from_slice(&bad.to_le_bytes());
                patched += 1;
                pos = at + next as usize;
            }
            assert!(patched >= 8);
            let t = read(&b).unwrap_or_else(|e| panic!("offset {bad}: {e}"));
            assert_eq!(t.marker_names(), ["M0", "M1"]);
            assert_eq!(t.n_frames(), 3);
            assert!(t.warnings.len() >= patched, "{:?}", t.warnings);
        }
    }

    #[test]
    fn c3d_unknown_parameter_type_is_skipped_with_a_warning() {
        let raw = V::Raw(3, vec![2], vec![0; 6]);
        let b = simple(
            Processor::Intel,
            1.0,
            1,
            2,
            |_, _| false,
            vec![p("POINT", "ODD", raw), p("POINT", "UNITS", V::S("cm"))],
        );
        let t = read(&b).expect("parse");
        assert_eq!(t.source_unit, LengthUnit::Centimetre);
        assert!(t.warnings.iter().any(|w| w.contains("ODD")), "{:?}", t.warnings);
    }

    #[test]
    fn c3d_neither_points_nor_analog_with_frames_is_an_error() {
        let b = simple(Processor::Intel, 1.0, 0, 0, |_, _| false, vec![p("POINT", "FRAMES", V::I(vec![30000]))]);
        let (_, expected) = binary_err(read(&b));
        assert!(expected.contains("at least one point"), "{expected}");
    }
}
