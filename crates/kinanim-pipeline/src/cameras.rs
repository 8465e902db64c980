//! `kinanim calibrate` and `kinanim triangulate`: cameras calibrated from a calibration
//! object's known points, and markers seen by two or more of them triangulated into a 3-D trial.
//!
//! The lab frame is the calibration object's: its points' coordinates define the axes and the
//! origin (metres). Camera k's frame f is the trial's frame f + offset_k (`--offset`, 0 for each
//! by default), so a camera started 3 frames late has offset 3; the trial spans every camera's
//! frames so placed.

use std::path::{Path, PathBuf};

use kinanim_camera::{CalibrationFile, CameraCalibration, Lens, NamedCamera, Observation, View};
use kinanim_core::{LengthUnit, Marker, Trial};

use crate::analysis::InputError;
use crate::track::read_pixel_csv;

fn usage(path: &Path, message: String) -> InputError {
    InputError::Usage { path: path.to_path_buf(), message }
}

/// A camera error as an input error, naming `path` where the error names no file.
pub fn camera_error(e: kinanim_camera::CameraError, path: &Path) -> InputError {
    match e {
        kinanim_camera::CameraError::Io { path, message }
        | kinanim_camera::CameraError::Parse { path, message, line: 0 } => InputError::Usage { path, message },
        kinanim_camera::CameraError::Parse { path, line, message } => {
            InputError::Usage { path, message: format!("line {line}: {message}") }
        }
        kinanim_camera::CameraError::Calibration { message } => usage(path, message),
    }
}

fn read_text(path: &Path) -> Result<String, InputError> {
    let bytes = kinanim_io::read_regular_file(path).map_err(InputError::Read)?;
    String::from_utf8(bytes).map_err(|_| usage(path, "not UTF-8 text".into()))
}

/// Each camera calibrated from the points it sees (and refined with a wand, if one was given).
pub struct Calibrated {
    pub file: CalibrationFile,
    pub cameras: Vec<CameraCalibration>,
    pub wand: Option<kinanim_camera::wand::WandReport>,
}

/// A wand for the calibration: one file of its views per camera and its length.
pub struct Wand<'a> {
    pub files: &'a [PathBuf],
    pub length_m: f64,
}

/// Calibrates one camera per pixel file, named by the file's stem. `size_px`: the images'
/// width and height (written into the calibration, needed for DLTdv's coefficients).
pub fn calibrate(
    points: &Path,
    cameras: &[PathBuf],
    lens: Lens,
    size_px: (u32, u32),
    wand: Option<Wand>,
) -> Result<Calibrated, InputError> {
    let known = kinanim_camera::file::read_points(points, &read_text(points)?).map_err(|e| camera_error(e, points))?;
    let mut named = Vec::new();
    let mut reports = Vec::new();
    let mut seen_all = Vec::new();
    for path in cameras {
        let seen = kinanim_camera::file::read_pixels(path, &read_text(path)?).map_err(|e| camera_error(e, path))?;
        let mut obs = Vec::new();
        for (id, pixel) in seen {
            let Some((_, x)) = known.iter().find(|(k, _)| *k == id) else {
                return Err(usage(path, format!("point {id:?} is not in {}", points.display())));
            };
            obs.push(Observation { id, world_m: *x, pixel });
        }
        seen_all.push(obs.clone());
        let c = kinanim_camera::calibrate(&obs, lens, size_px.0, size_px.1).map_err(|e| camera_error(e, path))?;
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        named.push(NamedCamera { name, camera: c.camera.clone(), centre_m: Some(c.centre_m), rms_px: Some(c.rms_px) });
        reports.push(c);
    }
    let mut wand_report = None;
    if let Some(w) = wand {
        let Some(first) = w.files.first() else { return Err(usage(points, "--wand: one file per camera".into())) };
        if w.files.len() != cameras.len() {
            return Err(usage(
                first,
                format!(
                    "{} wand files for {} cameras: give one per camera, in their order",
                    w.files.len(),
                    cameras.len()
                ),
            ));
        }
        let views = w
            .files
            .iter()
            .map(|p| kinanim_camera::file::read_wand(p, &read_text(p)?).map_err(|e| camera_error(e, p)))
            .collect::<Result<Vec<_>, _>>()?;
        // The pixels' σ: the object calibration's worst RMS per axis.
        let sigma = reports.iter().map(|c| c.rms_px[0].hypot(c.rms_px[1]) / 2f64.sqrt()).fold(0.0, f64::max).max(0.05);
        let o = wand_options(lens, w.length_m, sigma, 100);
        let start: Vec<kinanim_camera::Camera> = named.iter().map(|n| n.camera.clone()).collect();
        let (refined, report) =
            kinanim_camera::wand::refine(&start, &seen_all, &views, o).map_err(|e| camera_error(e, first))?;
        for (n, c) in named.iter_mut().zip(refined) {
            n.centre_m = Some(c.centre_m());
            n.camera = c;
            // The pixel σ triangulation assumes: the adjustment's RMS.
            n.rms_px = Some([report.rms_after_px; 2]);
        }
        wand_report = Some(report);
    }
    Ok(Calibrated { file: CalibrationFile::new(named), cameras: reports, wand: wand_report })
}

/// Cameras from a wand alone (no calibration object): each placed by the essential matrix of
/// the wand it shares with the first camera, from `focal_px` (a guess, one for all or one per
/// camera: the lens's focal length over the pixel pitch) and the image's centre, then all
/// adjusted together. The lab frame is the first camera's, y up its image and z toward it, its
/// centre the origin.
pub fn calibrate_from_wand(
    wand: Wand,
    lens: Lens,
    size_px: (u32, u32),
    focal_px: &[f64],
) -> Result<Calibrated, InputError> {
    let Some(first) = wand.files.first() else { return Err(usage(Path::new("--wand"), "one file per camera".into())) };
    if wand.files.len() < 2 {
        return Err(usage(first, "a wand calibration needs two cameras or more: one --wand file per camera".into()));
    }
    if size_px.0 == 0 || size_px.1 == 0 {
        return Err(usage(first, "without a calibration object give the images' size (--size WxH)".into()));
    }
    let views = wand
        .files
        .iter()
        .map(|p| kinanim_camera::file::read_wand(p, &read_text(p)?).map_err(|e| camera_error(e, p)))
        .collect::<Result<Vec<_>, _>>()?;
    // One σ for every residual: it weighs them against the length's alone.
    let o = wand_options(lens, wand.length_m, WAND_ONLY_SIGMA_PX, 200);
    if focal_px.len() != 1 && focal_px.len() != views.len() {
        return Err(usage(
            first,
            format!("{} focal lengths for {} cameras: give one for all or one per camera", focal_px.len(), views.len()),
        ));
    }
    let guesses: Vec<kinanim_camera::essential::Guess> = (0..views.len())
        .map(|k| kinanim_camera::essential::Guess {
            focal_px: focal_px[k.min(focal_px.len() - 1)],
            width_px: size_px.0,
            height_px: size_px.1,
        })
        .collect();
    let (cameras, report) =
        kinanim_camera::essential::from_wand(&views, &guesses, o).map_err(|e| camera_error(e, first))?;
    let named = wand
        .files
        .iter()
        .zip(cameras)
        .map(|(path, camera)| NamedCamera {
            name: path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
            centre_m: Some(camera.centre_m()),
            camera,
            rms_px: Some([report.rms_after_px; 2]),
        })
        .collect();
    Ok(Calibrated { file: CalibrationFile::new(named), cameras: Vec::new(), wand: Some(report) })
}

/// The adjustment's options: the lens model's free parameters, the wand's length known to 1e-4
/// of itself (at least 10 µm), the pixels' σ.
fn wand_options(lens: Lens, length_m: f64, sigma_px: f64, iterations: usize) -> kinanim_camera::wand::WandOptions {
    let free = match lens {
        Lens::None => 10,
        Lens::Radial => 12,
        Lens::Tangential => 14,
    };
    kinanim_camera::wand::WandOptions { length_m, sigma_px, length_sigma_m: 1e-4 * length_m.max(0.1), free, iterations }
}

/// The pixels' σ a wand-only adjustment assumes (the reported RMS is measured, not this).
pub const WAND_ONLY_SIGMA_PX: f64 = 0.5;

impl Calibrated {
    /// What `calibrate` prints: per camera its reprojection error, position and orientation,
    /// and the points flagged.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        for (n, c) in self.file.cameras.iter().zip(&self.cameras) {
            let [cx, cy, cz] = c.centre_m;
            let [ax, ay, az] = c.looking_along;
            let _ = writeln!(
                out,
                "{}: reprojection RMS u {:.3} px, v {:.3} px, worst {:.3} px (point {}); {} lens; DLT {:.3} px, modified DLT {:.3} px",
                n.name,
                c.rms_px[0],
                c.rms_px[1],
                c.worst_px,
                c.worst_id,
                match c.lens {
                    Lens::None => "no",
                    Lens::Radial => "radial",
                    Lens::Tangential => "radial and tangential",
                },
                c.dlt_rms_px,
                c.mdlt_rms_px
            );
            let _ = writeln!(
                out,
                "  at ({cx:.3}, {cy:.3}, {cz:.3}) m looking along ({ax:.3}, {ay:.3}, {az:.3}); f {:.1} × {:.1} px, principal point ({:.1}, {:.1}) px; k1 {:.4}, k2 {:.4}",
                c.camera.fx_px, c.camera.fy_px, c.camera.cx_px, c.camera.cy_px, c.camera.distortion.k1, c.camera.distortion.k2
            );
            for r in c.residuals.iter().filter(|r| r.outlier) {
                let _ = writeln!(out, "  point {} is an outlier: {:.2} px off", r.id, r.px);
            }
        }
        if self.cameras.is_empty() {
            let _ = writeln!(
                out,
                "no calibration object: the cameras placed from the wand by the essential matrix; lab frame: the first \
                 camera's, y up its image, z toward it, origin at its centre"
            );
        }
        if let Some(w) = &self.wand {
            let _ = writeln!(
                out,
                "wand: {} positions; length {:.5} m, CV {:.3} %; reprojection RMS {:.3} px before the adjustment, {:.3} px after ({} iterations)",
                w.positions,
                w.length_mean_m,
                100.0 * w.length_cv,
                w.rms_before_px,
                w.rms_after_px,
                w.iterations
            );
            for n in &self.file.cameras {
                let [x, y, z] = n.camera.centre_m();
                let _ =
                    writeln!(out, "  {} adjusted: at ({x:.3}, {y:.3}, {z:.3}) m, f {:.1} px", n.name, n.camera.fx_px);
            }
        }
        out
    }
}

/// How markers are triangulated.
#[derive(Clone, Debug)]
pub struct TriangulateSettings {
    /// Per camera, its frame offset (camera frame f is trial frame f + offset); empty: all 0.
    pub offsets: Vec<i64>,
    /// A camera whose ray misses the others' point by more than this is dropped for the sample.
    pub max_residual_px: f64,
    /// The rate, where the pixel files do not state one.
    pub rate_hz: Option<f64>,
}

impl Default for TriangulateSettings {
    fn default() -> Self {
        TriangulateSettings { offsets: Vec::new(), max_residual_px: 10.0, rate_hz: None }
    }
}

/// A triangulated trial and what came with it.
pub struct Triangulated {
    pub trial: Trial,
    /// Per frame and marker: the residual, the uncertainty and the cameras used
    /// (`frame,NAME_res_px,NAME_sd_mm,NAME_cams`), the provenance of each sample.
    pub samples_csv: Vec<u8>,
    pub warnings: Vec<String>,
    /// Samples triangulated, and those with a camera dropped.
    pub triangulated: usize,
    pub with_dropped: usize,
}

struct CameraFrames {
    path: PathBuf,
    rate_hz: Option<f64>,
    trial: crate::track::PixelTrial,
    /// Its own frame number → sample index, and marker name → marker index.
    frame_index: std::collections::HashMap<i64, usize>,
    marker_index: std::collections::HashMap<String, usize>,
}

fn stated_rate(bytes: &[u8]) -> Option<f64> {
    let first = std::str::from_utf8(bytes).ok()?.lines().next()?;
    first.split_whitespace().find_map(|w| w.strip_prefix("sample_rate_hz=")?.parse().ok())
}

/// A sample's reprojection residual (RMS per axis over its cameras) above which it is counted
/// as missing the others: many times any calibration's RMS.
const TRIANGULATION_WARN_PX: f64 = 2.0;

/// A sample's uncertainty above which it is counted as loose, millimetres.
const TRIANGULATION_WARN_SD_MM: f64 = 5.0;

/// The largest span of frames a triangulated trial may cover (an hour at 1000 frames/s).
const MAX_FRAMES: i64 = 3_600_000;

/// Where the pixel of `marker` in camera `cf` at trial frame `f` is.
fn pixel_at(cf: &CameraFrames, marker: &str, f: i64, offset: i64) -> Option<[f64; 2]> {
    let m = &cf.trial.markers[*cf.marker_index.get(marker)?];
    let k = *cf.frame_index.get(&(f - offset))?;
    m.samples.get(k).copied().flatten().map(|s| [s.u_px, s.v_px])
}

/// The two-camera reprojection residual's median over every marker and frame for camera `j`
/// shifted by `shift` against camera 0 (pixels), and the number of samples it rests on.
fn pair_residual(
    cal: &CalibrationFile,
    cams: &[CameraFrames],
    names: &[String],
    j: usize,
    shift: i64,
    offsets: &[i64],
) -> (f64, usize) {
    let mut res = Vec::new();
    for name in names {
        for &f in &cams[0].trial.frames {
            let f = f + offsets[0];
            let (Some(a), Some(b)) = (pixel_at(&cams[0], name, f, offsets[0]), pixel_at(&cams[j], name, f, shift))
            else {
                continue;
            };
            let views = [
                View { index: 0, camera: &cal.cameras[0].camera, pixel: a },
                View { index: j, camera: &cal.cameras[j].camera, pixel: b },
            ];
            if let Some(x) = kinanim_camera::triangulate::linear(&views) {
                let r: f64 = views
                    .iter()
                    .filter_map(|v| v.camera.project(x).map(|p| (p[0] - v.pixel[0]).hypot(p[1] - v.pixel[1])))
                    .fold(0.0, f64::max);
                res.push(r);
            }
        }
    }
    if res.is_empty() {
        return (f64::INFINITY, 0);
    }
    res.sort_by(f64::total_cmp);
    (res[res.len() / 2], res.len())
}

/// Triangulates the markers of one pixel file per camera of `cal` (in its order).
pub fn triangulate(
    cal: &CalibrationFile,
    inputs: &[PathBuf],
    s: &TriangulateSettings,
) -> Result<Triangulated, InputError> {
    let Some(first) = inputs.first() else {
        return Err(usage(Path::new("triangulate"), "give one pixel file per camera".into()));
    };
    if inputs.len() != cal.cameras.len() {
        return Err(usage(
            first,
            format!(
                "{} pixel files for {} calibrated cameras: give one per camera, in the calibration's order",
                inputs.len(),
                cal.cameras.len()
            ),
        ));
    }
    if inputs.len() < 2 {
        return Err(usage(first, "triangulation needs two cameras or more".into()));
    }
    let offsets: Vec<i64> = if s.offsets.is_empty() { vec![0; inputs.len()] } else { s.offsets.clone() };
    if offsets.len() != inputs.len() {
        return Err(usage(
            first,
            format!("{} offsets for {} cameras: give one per camera", offsets.len(), inputs.len()),
        ));
    }
    let mut cams = Vec::new();
    for p in inputs {
        let bytes = kinanim_io::read_regular_file(p).map_err(InputError::Read)?;
        let trial = read_pixel_csv(p, &bytes)?;
        let mut frame_index = std::collections::HashMap::new();
        for (k, &f) in trial.frames.iter().enumerate() {
            if frame_index.insert(f, k).is_some() {
                return Err(usage(p, format!("frame {f} twice")));
            }
        }
        let marker_index = trial.markers.iter().enumerate().map(|(k, m)| (m.name.clone(), k)).collect();
        cams.push(CameraFrames { path: p.clone(), rate_hz: stated_rate(&bytes), trial, frame_index, marker_index });
    }
    let rate_hz = match (s.rate_hz, cams[0].rate_hz) {
        (Some(r), _) | (None, Some(r)) => r,
        (None, None) => return Err(usage(first, "no sample_rate_hz= in its first line: give --rate-hz".into())),
    };
    let mut warnings = Vec::new();
    for c in &cams[1..] {
        if let Some(r) = c.rate_hz.filter(|r| (r - rate_hz).abs() > 1e-6 * rate_hz) {
            return Err(usage(
                &c.path,
                format!("{r} frames/s, the first camera {rate_hz}: the cameras must run at one rate"),
            ));
        }
    }
    // Markers seen by two cameras or more, in the first camera's order.
    let mut names: Vec<String> = Vec::new();
    for c in &cams {
        for m in &c.trial.markers {
            let seen_by = cams.iter().filter(|d| d.trial.markers.iter().any(|n| n.name == m.name)).count();
            if seen_by >= 2 && !names.contains(&m.name) {
                names.push(m.name.clone());
            }
        }
    }
    if names.is_empty() {
        return Err(usage(first, "no marker name is in two of the pixel files".into()));
    }
    // The offset check: each camera against the first, shifts within ±15 frames; a shift is
    // a candidate only where at least half as many samples pair up as at the offset given.
    for j in 1..cams.len() {
        let name = |j: usize| format!("camera {} ({})", j + 1, cams[j].path.display());
        let (given, n) = pair_residual(cal, &cams, &names, j, offsets[j], &offsets);
        if n == 0 {
            warnings.push(format!(
                "{}: no marker and frame it shares with the first camera: its offset is unchecked",
                name(j)
            ));
            continue;
        }
        let (best_shift, best) = (-15..=15)
            .filter(|&d| d != 0)
            .map(|d| (offsets[j] + d, pair_residual(cal, &cams, &names, j, offsets[j] + d, &offsets)))
            .filter(|(_, (_, m))| 2 * m >= n)
            .fold((offsets[j], given), |b, (d, (r, _))| if r < b.1 { (d, r) } else { b });
        if best_shift != offsets[j] && best < 0.5 * given {
            warnings.push(format!(
                "{}: its frames agree with the first camera's at offset {best_shift} (median residual {best:.2} px), not at the offset given, {} ({given:.2} px): give --offset with {best_shift} for it",
                name(j),
                offsets[j]
            ));
        } else if given > 5.0 {
            warnings.push(format!(
                "{}: its rays miss the first camera's by {given:.1} px (median) at every offset within ±15 frames of {}: is it calibrated, and this trial's?",
                name(j),
                offsets[j]
            ));
        }
    }
    let placed = |c: &CameraFrames, o: i64| {
        (c.trial.frames.iter().min().map(|f| f + o), c.trial.frames.iter().max().map(|f| f + o))
    };
    let lo = cams.iter().zip(&offsets).filter_map(|(c, &o)| placed(c, o).0).min().unwrap_or(0);
    let hi = cams.iter().zip(&offsets).filter_map(|(c, &o)| placed(c, o).1).max().unwrap_or(0);
    if hi.saturating_sub(lo) >= MAX_FRAMES {
        return Err(usage(first, format!("frames {lo} to {hi}: more than {MAX_FRAMES} frames between the cameras' first and last (check --offset)")));
    }
    let frames: Vec<i64> = (lo..=hi).collect();
    let sigma = |k: usize| cal.cameras[k].rms_px.map_or(0.5, |r| (r[0].powi(2) + r[1].powi(2)).sqrt() / 2f64.sqrt());
    let mut markers = Vec::new();
    let mut rows = vec![String::new(); frames.len()];
    let (mut triangulated, mut with_dropped) = (0, 0);
    for name in &names {
        let mut positions = Vec::with_capacity(frames.len());
        for (fi, &f) in frames.iter().enumerate() {
            let views: Vec<View> = (0..cams.len())
                .filter_map(|k| {
                    pixel_at(&cams[k], name, f, offsets[k]).map(|pixel| View {
                        index: k,
                        camera: &cal.cameras[k].camera,
                        pixel,
                    })
                })
                .collect();
            let s_px = views.iter().map(|v| sigma(v.index)).fold(0.0, f64::max);
            let point = kinanim_camera::triangulate(&views, s_px, s.max_residual_px);
            use std::fmt::Write;
            match &point {
                Some(p) => {
                    triangulated += 1;
                    with_dropped += usize::from(!p.dropped.is_empty());
                    let used: Vec<String> = p.used.iter().map(|k| (k + 1).to_string()).collect();
                    let _ = write!(
                        rows[fi],
                        ",{},{},{}",
                        kinanim_io::fmt_f64(p.residual_px),
                        kinanim_io::fmt_f64(1e3 * p.sd_m),
                        used.join("+")
                    );
                    positions.push(p.x_m);
                }
                None => {
                    rows[fi].push_str(",,,");
                    positions.push([f64::NAN; 3]);
                }
            }
        }
        markers.push(Marker::from_raw(name.clone(), name.clone(), positions));
    }
    // Markers whose rays often miss each other: outside the calibrated volume (where the lens
    // models extrapolate), a wrong calibration, or a marker mislabelled in one camera.
    let report_rows: Vec<Vec<&str>> = rows.iter().map(|r| r.split(',').skip(1).collect()).collect();
    for (m, name) in names.iter().enumerate() {
        let residuals: Vec<f64> =
            report_rows.iter().filter_map(|r| r.get(3 * m).and_then(|c| c.parse::<f64>().ok())).collect();
        let bad = residuals.iter().filter(|&&r| r > TRIANGULATION_WARN_PX).count();
        if bad > 0 && bad * 100 >= residuals.len() {
            warnings.push(format!(
                "{name}: {bad} of {} samples' rays miss each other by more than {TRIANGULATION_WARN_PX} px (is it outside the calibrated volume, or labelled differently in one camera?): see the samples file",
                residuals.len()
            ));
        }
        // Rays that agree but cross at a glancing angle (two cameras facing each other): the
        // point slides along them.
        let sds: Vec<f64> =
            report_rows.iter().filter_map(|r| r.get(3 * m + 1).and_then(|c| c.parse::<f64>().ok())).collect();
        let loose = sds.iter().filter(|&&sd| sd > TRIANGULATION_WARN_SD_MM).count();
        if loose > 0 && loose * 100 >= sds.len() {
            let worst = sds.iter().copied().fold(0.0, f64::max);
            warnings.push(format!(
                "{name}: {loose} of {} samples are uncertain by more than {TRIANGULATION_WARN_SD_MM} mm (up to {worst:.0} mm): the cameras that see them look at it from nearly opposite or the same direction; see the samples file",
                sds.len()
            ));
        }
    }
    let mut csv = String::from("frame");
    for name in &names {
        csv.push_str(&format!(",{name}_res_px,{name}_sd_mm,{name}_cams"));
    }
    csv.push('\n');
    for (f, row) in frames.iter().zip(rows) {
        csv.push_str(&f.to_string());
        csv.push_str(&row);
        csv.push('\n');
    }
    let start = frames.first().copied().unwrap_or(0) as f64 / rate_hz;
    let trial = Trial::new(3, rate_hz, frames, start, markers, LengthUnit::Metre)
        .map_err(|e| usage(first, format!("the triangulated trial: {e}")))?;
    Ok(Triangulated { trial, samples_csv: csv.into_bytes(), warnings, triangulated, with_dropped })
}
