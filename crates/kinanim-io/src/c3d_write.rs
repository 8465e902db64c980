//! C3D writer.
//!
//! [`to_bytes`] writes a trial in millimetres (the usual C3D unit), [`to_bytes_in`] in another
//! unit. The layout is what the reader in [`crate::c3d`] and ezc3d read:
//!
//! - **Intel** (processor byte 84): little-endian integers, IEEE floats.
//! - **Float storage**: POINT:SCALE is −1.0 (as ezc3d writes it; the magnitude only scales the
//!   residual, which is 0 or −1 here). Every point word is an `f32` in the file's unit; the 4th
//!   word of a sample (residual and camera mask) is `0.0` for a valid sample and `−1.0` for a
//!   missing one, whose coordinates are written as `0.0`. Interpolated and filtered samples are
//!   valid samples (provenance other than present/missing is not stored). 2-D trials get z = 0.
//! - Block 1 the header, block 2 onward the parameter section (byte 3 of it: the number of
//!   parameter blocks, byte 4: the processor), then the data section at POINT:DATA_START, each
//!   frame the points and then the analog samples of that frame (sample by sample, channel by
//!   channel), padded with zeros to a whole 512-byte block (except past 65534 frames, below).
//! - Groups POINT (USED, SCALE, RATE, DATA_START, FRAMES, LABELS, DESCRIPTIONS, UNITS, and
//!   LONG_FRAMES past 65535 frames), ANALOG (USED, LABELS, DESCRIPTIONS, SCALE, OFFSET, UNITS,
//!   GEN_SCALE, RATE, FORMAT), TRIAL (ACTUAL_START_FIELD, ACTUAL_END_FIELD: 32-bit frame
//!   numbers as two unsigned 16-bit words, low word first) and MANUFACTURER (COMPANY, SOFTWARE,
//!   VERSION_LABEL). POINT:DESCRIPTIONS and ANALOG:DESCRIPTIONS are blank.
//! - Labels are [`kinanim_core::Marker::name`] (unique), padded with spaces to the longest.
//!   One parameter holds at most 255 labels (fewer when they are long, so that a record stays
//!   under the 32767 bytes its 16-bit offset can skip): the rest go to LABELS2, LABELS3 …, as
//!   do DESCRIPTIONS and the analog SCALE, OFFSET and UNITS.
//! - Analog channels are written as floats with SCALE 1, OFFSET 0 and GEN_SCALE 1, so they read
//!   back as written (to `f32` precision). ANALOG:RATE / POINT:RATE must be a whole number of
//!   samples per frame and every channel must hold that many samples per frame; a trial
//!   without analog channels has ANALOG:USED 0 and ANALOG:RATE 0 (as ezc3d writes it).
//!
//! **Frames.** The header's first and last frame are 16-bit: the first frame is
//! `frame_numbers[0]` when the numbers are consecutive and start in 0..=65535, else the trial is
//! renumbered from 1 (C3D frames are consecutive; the start time is not stored either). The
//! header's last frame saturates at 65535. POINT:FRAMES is a 16-bit integer, read unsigned (as
//! ezc3d and the reader here do): the count up to 65534 frames, 65535 from 65535 frames on.
//! Past 65535 frames the count is in TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD (always
//! written, 32-bit) and POINT:LONG_FRAMES (a float, exact up to 2^24 frames). Not a float
//! POINT:FRAMES, which c3d.org recommends: ezc3d 1.7.2 refuses it ("FRAMES parameter is not an
//! INT"). ezc3d, seeing POINT:FRAMES 65535, reads frames to the end of the file, so a file of
//! 65535 frames or more ends right after its last frame instead of being padded to a whole
//! block (padding would read as extra frames).
//!
//! **Limits.** [`check`] says what a trial has that C3D cannot hold: more than 32767 markers or
//! analog channels (signed 16-bit counts), more than 2^24 frames, names longer than 255 bytes,
//! a parameter section over 255 blocks, analog data that do not fit the frames, frames without
//! any marker or channel, a coordinate too large for an `f32` in the unit, or a broken [`Trial`]
//! invariant. [`crate::write_trial`] refuses such a trial with [`crate::WriteError::Unsupported`].
//! [`to_bytes`] never panics: given such a trial anyway it writes what fits (names truncated,
//! markers past the limit and unfit analog data left out, counts saturated), which may not read
//! back as the trial.
//!
//! The bytes depend only on the trial, the unit and this crate's version (VERSION_LABEL).

use kinanim_core::{Analog, LengthUnit, Provenance, Trial};

use crate::c3d::ParamValue;

/// Bytes in a C3D block.
const BLOCK: usize = 512;
/// The second byte of every C3D file.
const KEY: u8 = 0x50;
/// The Intel processor type (parameter-section byte 4).
const INTEL: u8 = 84;
/// 1-based block number of the parameter section.
const PARAMETER_BLOCK: u8 = 2;

/// POINT:SCALE (and the header's scale): negative, so samples are floats.
pub const POINT_SCALE: f32 = -1.0;
/// The residual word of a valid sample.
pub const RESIDUAL_VALID: f32 = 0.0;
/// The residual word of a missing sample (its coordinates are 0).
pub const RESIDUAL_MISSING: f32 = -1.0;
/// MANUFACTURER:COMPANY.
pub const COMPANY: &str = "kinanim";
/// MANUFACTURER:SOFTWARE.
pub const SOFTWARE: &str = "kinanim-io";
/// MANUFACTURER:VERSION_LABEL.
pub const VERSION_LABEL: &str = env!("CARGO_PKG_VERSION");

/// Most markers or analog channels (POINT:USED / ANALOG:USED are 16-bit integers, which ezc3d
/// reads signed).
pub const MAX_COUNT: usize = 32767;
/// Most frames (POINT:LONG_FRAMES is a float, exact up to 2^24).
pub const MAX_FRAMES: usize = 1 << 24;
/// POINT:FRAMES holds the frame count below this; from it on, POINT:FRAMES is this and the count
/// is in the TRIAL fields and POINT:LONG_FRAMES (and the data section is not padded).
pub const SATURATED_FRAMES: usize = 65535;
/// Longest label, bytes (a character parameter's dimensions are bytes).
pub const MAX_LABEL_BYTES: usize = 255;
/// Most parameter blocks (parameter-section byte 3).
const MAX_PARAMETER_BLOCKS: usize = 255;
/// Most values in one parameter dimension.
const MAX_PER_PARAMETER: usize = 255;
/// Most bytes one parameter record may span (its offset to the next record is 16-bit signed).
const MAX_RECORD: usize = 32767;
/// The largest of the header's (unsigned 16-bit) counts.
const U16_MAX: usize = u16::MAX as usize;

/// Group ids.
const POINT: u8 = 1;
const ANALOG: u8 = 2;
const TRIAL: u8 = 3;
const MANUFACTURER: u8 = 4;

const GROUPS: [(u8, &str, &str); 4] = [
    (POINT, "POINT", "3-D point parameters"),
    (ANALOG, "ANALOG", "Analog data parameters"),
    (TRIAL, "TRIAL", "Trial frame range"),
    (MANUFACTURER, "MANUFACTURER", "Software that wrote the file"),
];

/// The trial in C3D in millimetres. See the module documentation; [`check`] says whether the
/// trial fits.
pub fn to_bytes(trial: &Trial) -> Vec<u8> {
    to_bytes_in(trial, LengthUnit::Millimetre)
}

/// The trial in C3D, lengths in `unit` (POINT:UNITS `mm`, `cm` or `m`).
pub fn to_bytes_in(trial: &Trial, unit: LengthUnit) -> Vec<u8> {
    let mut plan = Plan::new(trial, unit);
    let section = parameter_section(&mut plan);
    let mut out = header(&plan, section.data_start_block);
    out.extend(&section.bytes);
    data_section(&plan, &mut out);
    out
}

/// Whether C3D (as [`to_bytes`] writes it) can hold the trial: `Err` says what it cannot hold.
pub fn check(trial: &Trial) -> Result<(), String> {
    check_in(trial, LengthUnit::Millimetre)
}

/// As [`check`], for [`to_bytes_in`] with `unit`.
pub fn check_in(trial: &Trial, unit: LengthUnit) -> Result<(), String> {
    let mut plan = Plan::new(trial, unit);
    parameter_section(&mut plan);
    if plan.problems.is_empty() {
        Ok(())
    } else {
        Err(plan.problems.join("; "))
    }
}

/// What is written, worked out once; `problems` lists what does not fit.
struct Plan<'a> {
    trial: &'a Trial,
    unit: LengthUnit,
    frames: usize,
    /// Markers written (at most [`MAX_COUNT`]).
    points: usize,
    /// The first frame's number (≤ 65535).
    first_frame: u32,
    /// Labels, truncated to [`MAX_LABEL_BYTES`].
    labels: Vec<&'a str>,
    analog: Option<AnalogPlan<'a>>,
    problems: Vec<String>,
}

struct AnalogPlan<'a> {
    analog: &'a Analog,
    channels: usize,
    /// Samples per channel per frame.
    per_frame: usize,
}

impl<'a> Plan<'a> {
    fn new(trial: &'a Trial, unit: LengthUnit) -> Plan<'a> {
        let mut problems = Vec::new();
        if let Err(e) = trial.check() {
            problems.push(format!("an inconsistent trial ({e})"));
        }
        let frames = trial.n_frames();
        if frames > MAX_FRAMES {
            problems.push(format!("{frames} frames (at most {MAX_FRAMES})"));
        }
        let points = trial.markers.len();
        if points > MAX_COUNT {
            problems.push(format!("{points} markers (at most {MAX_COUNT})"));
        }
        let points = points.min(MAX_COUNT);
        let consecutive = trial.frame_numbers.windows(2).all(|w| w[0].checked_add(1) == Some(w[1]));
        let first_frame = match trial.frame_numbers.first() {
            Some(&f) if consecutive && (0..=U16_MAX as i64).contains(&f) => f as u32,
            _ => 1,
        };
        let labels = trial.markers[..points]
            .iter()
            .map(|m| {
                let cut = truncate(&m.name, MAX_LABEL_BYTES);
                if cut.len() < m.name.len() {
                    problems.push(format!(
                        "marker name {:?}… ({} bytes; at most {MAX_LABEL_BYTES})",
                        cut,
                        m.name.len()
                    ));
                }
                cut
            })
            .collect();
        let per_unit = unit.metres_per_unit();
        let too_big = trial.markers.iter().find_map(|m| {
            let f = (0..frames.min(m.positions_m.len())).find(|&f| {
                m.is_present(f)
                    && m.positions_m[f].iter().any(|&c| c.is_finite() && !((c / per_unit) as f32).is_finite())
            })?;
            Some((m, f))
        });
        if let Some((m, f)) = too_big {
            problems.push(format!(
                "marker {:?} frame {}: {:?} m does not fit a 32-bit float in {unit} (it would be written missing)",
                m.name,
                f + 1,
                m.positions_m[f]
            ));
        }
        let analog = trial.analog.as_ref().and_then(|a| analog_plan(trial, a, &mut problems));
        if frames > 0 && points == 0 && analog.is_none() {
            problems.push(format!("{frames} frames without any marker or analog channel"));
        }
        Plan { trial, unit, frames, points, first_frame, labels, analog, problems }
    }

    fn analog_values_per_frame(&self) -> usize {
        self.analog.as_ref().map_or(0, |a| a.channels * a.per_frame)
    }

    /// The last frame's number (the first's minus one when there are no frames, at least 0).
    fn last_frame(&self) -> u32 {
        (self.first_frame as u64 + self.frames as u64).saturating_sub(1).min(u32::MAX as u64) as u32
    }
}

/// The analog channels as C3D can hold them, or `None` (with a problem when there were some).
fn analog_plan<'a>(trial: &Trial, a: &'a Analog, problems: &mut Vec<String>) -> Option<AnalogPlan<'a>> {
    let channels = a.channels.len();
    if channels == 0 {
        return None;
    }
    let ratio = a.sample_rate_hz / trial.sample_rate_hz;
    let k = ratio.round();
    if !(ratio.is_finite() && k >= 1.0 && (ratio - k).abs() <= 1e-6 * ratio) {
        problems.push(format!(
            "analog data at {} Hz: not a whole number of samples per frame at {} Hz",
            a.sample_rate_hz, trial.sample_rate_hz
        ));
        return None;
    }
    if k > U16_MAX as f64 || channels > MAX_COUNT || channels * k as usize > U16_MAX {
        problems.push(format!(
            "{channels} analog channels × {k} samples per frame (at most {MAX_COUNT} channels and \
             {U16_MAX} values per frame)"
        ));
        return None;
    }
    let per_frame = k as usize;
    let text = a.labels.iter().chain(&a.units).take(2 * channels);
    if let Some(long) = text.into_iter().find(|s| s.len() > MAX_LABEL_BYTES) {
        // Still written, truncated.
        problems.push(format!("analog label or unit {:?}… (at most {MAX_LABEL_BYTES} bytes)", truncate(long, 40)));
    }
    let want = trial.n_frames() * per_frame;
    if let Some((c, v)) = a.channels.iter().enumerate().find(|(_, v)| v.len() != want) {
        problems.push(format!(
            "analog channel {} with {} samples for {} frames × {per_frame} samples per frame",
            c + 1,
            v.len(),
            trial.n_frames()
        ));
        return None;
    }
    Some(AnalogPlan { analog: a, channels, per_frame })
}

/// The longest prefix of `s` of at most `max` bytes that ends on a character boundary.
fn truncate(s: &str, max: usize) -> &str {
    if s.len() <= max {
        return s;
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// One parameter to write.
struct Param {
    group: u8,
    name: String,
    dims: Vec<usize>,
    value: ParamValue,
    description: &'static str,
}

fn int(group: u8, name: &str, v: i16, description: &'static str) -> Param {
    Param { group, name: name.into(), dims: vec![], value: ParamValue::Int(vec![v]), description }
}

fn ints(group: u8, name: &str, v: Vec<i16>, description: &'static str) -> Param {
    Param { group, name: name.into(), dims: vec![v.len()], value: ParamValue::Int(v), description }
}

fn float(group: u8, name: &str, v: f64, description: &'static str) -> Param {
    Param { group, name: name.into(), dims: vec![], value: ParamValue::Float(vec![v]), description }
}

fn text(group: u8, name: &str, s: &str, description: &'static str) -> Param {
    let b = truncate(s, MAX_PER_PARAMETER).as_bytes().to_vec();
    Param { group, name: name.into(), dims: vec![b.len()], value: ParamValue::Char(b), description }
}

/// A 32-bit number as two unsigned 16-bit words, low first (TRIAL:ACTUAL_*_FIELD).
fn words(v: u32) -> Vec<i16> {
    vec![v as u16 as i16, (v >> 16) as u16 as i16]
}

/// Splits `items` into NAME, NAME2, NAME3 … of at most `per` items each (one, empty, when there
/// are none); `make` gives each chunk's dimensions and values.
fn continued<T>(
    group: u8,
    name: &str,
    items: &[T],
    per: usize,
    description: &'static str,
    make: impl Fn(&[T]) -> (Vec<usize>, ParamValue),
) -> Vec<Param> {
    let per = per.max(1);
    let mut chunks: Vec<&[T]> = items.chunks(per).collect();
    if chunks.is_empty() {
        chunks.push(&[]);
    }
    chunks
        .into_iter()
        .enumerate()
        .map(|(k, chunk)| {
            let name = if k == 0 { name.to_string() } else { format!("{name}{}", k + 1) };
            let (dims, value) = make(chunk);
            Param { group, name, dims, value, description }
        })
        .collect()
}

/// Strings padded with spaces to `width`, as NAME, NAME2 … (dimensions `[width, count]`).
fn strings(group: u8, name: &str, items: &[&str], width: usize, description: &'static str) -> Vec<Param> {
    let width = width.clamp(1, MAX_PER_PARAMETER);
    // Keep each record well under MAX_RECORD bytes.
    let per = ((MAX_RECORD - 512) / width).min(MAX_PER_PARAMETER);
    continued(group, name, items, per, description, |chunk| {
        let mut b = Vec::with_capacity(width * chunk.len());
        for s in chunk {
            let s = truncate(s, width).as_bytes();
            b.extend(s);
            b.resize(b.len() + width - s.len(), b' ');
        }
        (vec![width, chunk.len()], ParamValue::Char(b))
    })
}

fn max_len(items: &[&str]) -> usize {
    items.iter().map(|s| s.len()).max().unwrap_or(0)
}

/// Every parameter, in the order written, POINT:DATA_START set to `data_start`.
fn parameters(plan: &Plan, data_start: u16) -> Vec<Param> {
    let t = plan.trial;
    let mut ps = Vec::new();
    let frames = plan.frames;
    ps.push(int(POINT, "USED", plan.points as i16, "Number of points"));
    ps.push(float(POINT, "SCALE", POINT_SCALE as f64, "Negative: samples are floats"));
    ps.push(float(POINT, "RATE", t.sample_rate_hz, "Frames per second"));
    ps.push(int(POINT, "DATA_START", data_start as i16, "First block of the data section"));
    let saturated = frames.min(SATURATED_FRAMES) as u16 as i16;
    ps.push(int(POINT, "FRAMES", saturated, "Number of frames (65535: see LONG_FRAMES)"));
    if frames > SATURATED_FRAMES {
        ps.push(float(POINT, "LONG_FRAMES", frames as f64, "Number of frames"));
    }
    ps.extend(strings(POINT, "LABELS", &plan.labels, max_len(&plan.labels), "Point labels"));
    let blank = vec![""; plan.points];
    ps.extend(strings(POINT, "DESCRIPTIONS", &blank, 1, "Point descriptions"));
    ps.push(text(POINT, "UNITS", plan.unit.symbol(), "Length unit"));
    if let Some((up, _)) = t.up_axis {
        ps.push(text(POINT, "Y_SCREEN", &up.to_string().to_ascii_uppercase(), "The lab axis pointing up"));
    }

    let empty = Analog::default();
    let (a, channels) = match &plan.analog {
        Some(p) => (p.analog, p.channels),
        None => (&empty, 0),
    };
    let labels: Vec<&str> = (0..channels).map(|c| a.labels.get(c).map_or("", |s| s.as_str())).collect();
    let units: Vec<&str> = (0..channels).map(|c| a.units.get(c).map_or("", |s| s.as_str())).collect();
    let blank = vec![""; channels];
    ps.push(int(ANALOG, "USED", channels as i16, "Number of analog channels"));
    ps.extend(strings(ANALOG, "LABELS", &labels, max_len(&labels), "Channel labels"));
    ps.extend(strings(ANALOG, "DESCRIPTIONS", &blank, 1, "Channel descriptions"));
    let ones = vec![1.0f64; channels];
    ps.extend(continued(ANALOG, "SCALE", &ones, MAX_PER_PARAMETER, "Channel scales", |c| {
        (vec![c.len()], ParamValue::Float(c.to_vec()))
    }));
    let zeros = vec![0i16; channels];
    ps.extend(continued(ANALOG, "OFFSET", &zeros, MAX_PER_PARAMETER, "Channel offsets", |c| {
        (vec![c.len()], ParamValue::Int(c.to_vec()))
    }));
    ps.extend(strings(ANALOG, "UNITS", &units, max_len(&units), "Channel units"));
    ps.push(float(ANALOG, "GEN_SCALE", 1.0, "General scale"));
    let rate = if channels == 0 { 0.0 } else { a.sample_rate_hz };
    ps.push(float(ANALOG, "RATE", rate, "Samples per second"));
    ps.push(text(ANALOG, "FORMAT", "SIGNED", "Sample format"));

    ps.push(ints(TRIAL, "ACTUAL_START_FIELD", words(plan.first_frame), "First frame (low, high word)"));
    ps.push(ints(TRIAL, "ACTUAL_END_FIELD", words(plan.last_frame()), "Last frame (low, high word)"));

    ps.push(text(MANUFACTURER, "COMPANY", COMPANY, "Company"));
    ps.push(text(MANUFACTURER, "SOFTWARE", SOFTWARE, "Software"));
    ps.push(text(MANUFACTURER, "VERSION_LABEL", VERSION_LABEL, "Software version"));
    ps
}

fn put_i16(out: &mut Vec<u8>, v: i16) {
    out.extend(v.to_le_bytes());
}

fn put_u16(out: &mut Vec<u8>, v: u16) {
    out.extend(v.to_le_bytes());
}

fn put_f32(out: &mut Vec<u8>, v: f32) {
    out.extend(v.to_le_bytes());
}

/// The group and parameter records, the last one's offset to the next record 0.
fn records(params: &[Param], problems: &mut Vec<String>) -> Vec<u8> {
    let mut recs: Vec<Vec<u8>> = Vec::new();
    for (id, name, description) in GROUPS {
        let mut r = vec![name.len() as u8, (-(id as i8)) as u8];
        r.extend(name.as_bytes());
        put_i16(&mut r, (2 + 1 + description.len()) as i16);
        r.push(description.len() as u8);
        r.extend(description.as_bytes());
        recs.push(r);
        for p in params.iter().filter(|p| p.group == id) {
            let (kind, data): (i8, Vec<u8>) = match &p.value {
                ParamValue::Char(b) => (-1, b.clone()),
                ParamValue::Byte(b) => (1, b.clone()),
                ParamValue::Int(v) => (2, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
                ParamValue::Float(v) => (4, v.iter().flat_map(|&x| (x as f32).to_le_bytes()).collect()),
            };
            let mut r = vec![p.name.len() as u8, id];
            r.extend(p.name.as_bytes());
            let next = 2 + 1 + 1 + p.dims.len() + data.len() + 1 + p.description.len();
            if next > MAX_RECORD {
                problems.push(format!("parameter {name}:{} of {next} bytes (at most {MAX_RECORD})", p.name));
            }
            put_i16(&mut r, next.min(MAX_RECORD) as i16);
            r.push(kind as u8);
            r.push(p.dims.len() as u8);
            r.extend(p.dims.iter().map(|&d| d.min(MAX_PER_PARAMETER) as u8));
            r.extend(&data);
            r.push(p.description.len() as u8);
            r.extend(p.description.as_bytes());
            recs.push(r);
        }
    }
    if let Some(last) = recs.last_mut() {
        // The offset word follows the name: bytes 2 + name length.
        let at = 2 + (last[0] as i8).unsigned_abs() as usize;
        if let Some(w) = last.get_mut(at..at + 2) {
            w.copy_from_slice(&[0, 0]);
        }
    }
    recs.concat()
}

struct Section {
    /// The whole parameter section, padded to whole blocks.
    bytes: Vec<u8>,
    /// 1-based block number of the data section.
    data_start_block: u16,
}

fn parameter_section(plan: &mut Plan) -> Section {
    // POINT:DATA_START has the same size whatever its value: lay out once to count blocks.
    let mut ignored = Vec::new();
    let size = 4 + records(&parameters(plan, 0), &mut ignored).len();
    let n_blocks = size.div_ceil(BLOCK);
    if n_blocks > MAX_PARAMETER_BLOCKS {
        plan.problems.push(format!("a parameter section of {n_blocks} blocks (at most {MAX_PARAMETER_BLOCKS})"));
    }
    let data_start_block = (PARAMETER_BLOCK as usize + n_blocks).min(i16::MAX as usize) as u16;
    let recs = records(&parameters(plan, data_start_block), &mut plan.problems);
    let mut bytes = vec![1, KEY, n_blocks.min(MAX_PARAMETER_BLOCKS) as u8, INTEL];
    bytes.extend(recs);
    bytes.resize(n_blocks * BLOCK, 0);
    Section { bytes, data_start_block }
}

/// The 512-byte header block.
fn header(plan: &Plan, data_start_block: u16) -> Vec<u8> {
    let mut h = vec![PARAMETER_BLOCK, KEY];
    let analog_values = plan.analog_values_per_frame();
    put_u16(&mut h, plan.points.min(U16_MAX) as u16);
    put_u16(&mut h, analog_values.min(U16_MAX) as u16);
    put_u16(&mut h, plan.first_frame.min(U16_MAX as u32) as u16);
    put_u16(&mut h, plan.last_frame().min(U16_MAX as u32) as u16);
    put_u16(&mut h, 0); // maximum interpolation gap
    put_f32(&mut h, POINT_SCALE);
    put_u16(&mut h, data_start_block);
    put_u16(&mut h, plan.analog.as_ref().map_or(0, |a| a.per_frame) as u16);
    put_f32(&mut h, plan.trial.sample_rate_hz as f32);
    h.resize(BLOCK, 0);
    // Word 150: the key for 4-character event labels (what ezc3d and Vicon write); no events.
    h[298..300].copy_from_slice(&12345u16.to_le_bytes());
    h
}

/// The frames, appended to `out` and padded to a whole block (below [`SATURATED_FRAMES`]).
fn data_section(plan: &Plan, out: &mut Vec<u8>) {
    let t = plan.trial;
    let per_unit = plan.unit.metres_per_unit();
    let frame_bytes = 16 * plan.points + 4 * plan.analog_values_per_frame();
    out.reserve(plan.frames * frame_bytes + BLOCK);
    for f in 0..plan.frames {
        for m in &t.markers[..plan.points] {
            let present = m.provenance.get(f).is_some_and(|p| *p != Provenance::Missing);
            let sample = m.positions_m.get(f).filter(|_| present).and_then(|p| {
                let z = if t.dims == 2 { 0.0 } else { p[2] };
                let s = [p[0], p[1], z].map(|c| (c / per_unit) as f32);
                s.iter().all(|c| c.is_finite()).then_some(s)
            });
            match sample {
                Some(s) => {
                    s.iter().for_each(|&c| put_f32(out, c));
                    put_f32(out, RESIDUAL_VALID);
                }
                None => {
                    [0.0, 0.0, 0.0, RESIDUAL_MISSING].iter().for_each(|&c| put_f32(out, c));
                }
            }
        }
        if let Some(a) = &plan.analog {
            for s in 0..a.per_frame {
                for ch in &a.analog.channels {
                    put_f32(out, ch.get(f * a.per_frame + s).copied().unwrap_or(0.0) as f32);
                }
            }
        }
    }
    if plan.frames < SATURATED_FRAMES {
        out.resize(out.len().div_ceil(BLOCK) * BLOCK, 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c3d;
    use crate::ReadOptions;
    use kinanim_core::Marker;
    use std::path::Path;

    fn trial(names: &[&str], frames: usize) -> Trial {
        let markers = names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let pos = (0..frames).map(|f| [f as f64 * 0.001, i as f64, -0.5]).collect();
                Marker::from_raw(*n, *n, pos)
            })
            .collect();
        Trial {
            dims: 3,
            sample_rate_hz: 100.0,
            frame_numbers: (1..=frames as i64).collect(),
            start_time_s: 0.0,
            markers,
            source_unit: LengthUnit::Millimetre,
            analog: None,
            warnings: vec![],
            up_axis: None,
            target_m: None,
        }
    }

    fn info(b: &[u8]) -> c3d::C3dInfo {
        c3d::read_info(Path::new("w.c3d"), b).expect("info")
    }

    #[test]
    fn header_and_parameter_section_agree() {
        let b = to_bytes(&trial(&["A", "LONGER"], 7));
        assert_eq!(b.len() % BLOCK, 0);
        assert_eq!((b[0], b[1]), (2, KEY));
        assert_eq!((b[512], b[513], b[515]), (1, KEY, INTEL));
        let i = info(&b);
        assert_eq!(i.processor, c3d::Processor::Intel);
        let h = &i.header;
        assert_eq!((h.point_count, h.first_frame, h.last_frame, h.scale), (2, 1, 7, -1.0));
        let n_blocks = b[514] as u16;
        assert_eq!(h.data_start_block, 2 + n_blocks);
        let num = |g: &str, n: &str| i.parameter(g, n).and_then(|p| p.first_number());
        assert_eq!(num("POINT", "DATA_START"), Some(h.data_start_block as f64));
        assert_eq!(num("POINT", "FRAMES"), Some(7.0));
        assert_eq!(num("POINT", "SCALE"), Some(-1.0));
        assert_eq!(num("ANALOG", "USED"), Some(0.0));
        assert_eq!(i.strings_continued("POINT", "LABELS"), ["A", "LONGER"]);
        let labels = i.parameter("POINT", "LABELS").expect("labels");
        assert_eq!(labels.dims, [6, 2]);
        assert_eq!(i.parameter("MANUFACTURER", "COMPANY").expect("company").strings(), ["kinanim"]);
        assert_eq!(i.parameter("TRIAL", "ACTUAL_END_FIELD").expect("end").numbers(), [7.0, 0.0]);
        assert!(i.warnings.is_empty(), "{:?}", i.warnings);
        // 2 points × 16 bytes × 7 frames of data, then zeros.
        assert_eq!(b.len(), (h.data_start_block as usize - 1 + 1) * BLOCK);
    }

    #[test]
    fn missing_sample_is_zero_with_residual_minus_one() {
        let mut t = trial(&["A"], 2);
        t.markers[0] = Marker::from_raw("A", "A", vec![[f64::NAN; 3], [0.001, 0.002, 0.003]]);
        let b = to_bytes(&t);
        let at = (info(&b).header.data_start_block as usize - 1) * BLOCK;
        let w = |k: usize| f32::from_le_bytes([b[at + 4 * k], b[at + 4 * k + 1], b[at + 4 * k + 2], b[at + 4 * k + 3]]);
        assert_eq!([w(0), w(1), w(2), w(3)], [0.0, 0.0, 0.0, -1.0]);
        assert_eq!([w(4), w(5), w(6), w(7)], [1.0, 2.0, 3.0, 0.0]);
    }

    #[test]
    fn frames_from_65535_saturate_frames_and_the_header_and_are_not_padded() {
        let b = to_bytes(&trial(&["A"], 70_000));
        let i = info(&b);
        let frames = i.parameter("POINT", "FRAMES").expect("frames");
        assert_eq!(frames.value, ParamValue::Int(vec![-1]));
        let long = i.parameter("POINT", "LONG_FRAMES").expect("long frames");
        assert_eq!(long.value, ParamValue::Float(vec![70_000.0]));
        assert_eq!(b.len(), (i.header.data_start_block as usize - 1) * BLOCK + 70_000 * 16);
        assert_eq!((i.header.first_frame, i.header.last_frame), (1, 65535));
        let end = i.parameter("TRIAL", "ACTUAL_END_FIELD").expect("end").numbers();
        assert_eq!(end[0] as u32 + ((end[1] as u32) << 16), 70_000);
        let t = c3d::parse(Path::new("w.c3d"), &b, &ReadOptions::default()).expect("parse");
        assert_eq!(t.n_frames(), 70_000);
        assert_eq!(t.frame_numbers[69_999], 70_000);
        // 65535 frames: POINT:FRAMES 65535 (written −1), no LONG_FRAMES, no padding.
        let b = to_bytes(&trial(&["A"], 65_535));
        let i = info(&b);
        assert_eq!(i.parameter("POINT", "FRAMES").expect("frames").value, ParamValue::Int(vec![-1]));
        assert!(i.parameter("POINT", "LONG_FRAMES").is_none());
        assert_eq!(i.header.last_frame, 65535);
        assert_eq!(b.len(), (i.header.data_start_block as usize - 1) * BLOCK + 65_535 * 16);
        // Below: a 16-bit integer (40000 read unsigned), padded.
        let b = to_bytes(&trial(&["A"], 40_000));
        let i = info(&b);
        assert_eq!(i.parameter("POINT", "FRAMES").and_then(|p| p.count()), Some(40_000));
        assert_eq!(b.len() % BLOCK, 0);
    }

    #[test]
    fn what_c3d_cannot_hold_is_reported_and_still_written_without_panicking() {
        let mut t = trial(&["A"], 3);
        t.analog = Some(Analog {
            sample_rate_hz: 150.0,
            labels: vec!["X".into()],
            units: vec![],
            channels: vec![vec![0.0; 4]],
        });
        let e = check(&t).expect_err("analog rate");
        assert!(e.contains("whole number of samples"), "{e}");
        assert_eq!(info(&to_bytes(&t)).parameter("ANALOG", "USED").and_then(|p| p.first_number()), Some(0.0));
        t.analog.as_mut().expect("analog").sample_rate_hz = 200.0;
        let e = check(&t).expect_err("analog length");
        assert!(e.contains("4 samples for 3 frames"), "{e}");
        let long = "x".repeat(300);
        let t = trial(&[&long], 1);
        assert!(check(&t).expect_err("long").contains("300 bytes"));
        let _ = to_bytes(&t);
        let mut t = trial(&[], 0);
        t.frame_numbers = vec![1, 2];
        assert!(check(&t).expect_err("no markers").contains("without any marker"));
        let _ = to_bytes(&t);
        let mut t = trial(&["A"], 2);
        t.sample_rate_hz = f64::NAN;
        assert!(check(&t).is_err());
        let _ = to_bytes(&t);
    }

    #[test]
    fn frame_numbers_that_do_not_fit_are_renumbered_from_1() {
        for numbers in [vec![-3, -2], vec![70_000, 70_001], vec![1, 3]] {
            let mut t = trial(&["A"], 2);
            t.frame_numbers = numbers.clone();
            assert_eq!(check(&t), Ok(()));
            let h = info(&to_bytes(&t)).header;
            assert_eq!((h.first_frame, h.last_frame), (1, 2), "{numbers:?}");
        }
        let mut t = trial(&["A"], 2);
        t.frame_numbers = vec![0, 1];
        let h = info(&to_bytes(&t)).header;
        assert_eq!((h.first_frame, h.last_frame), (0, 1));
    }
}
