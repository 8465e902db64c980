//! `kinanim._kinanim`: the extension module under the `kinanim` Python package. It reads trials
//! into numpy arrays and runs kinanim's own pipeline (`kinanim-pipeline`, the library the
//! program uses), returning the program's JSON, which the package's Python turns into numpy
//! arrays and plain values (`kinanim/__init__.py`).

use std::path::PathBuf;

use kinanim_core::{LengthUnit, Trial as CoreTrial};
use kinanim_pipeline::{AnalyzeSettings, InputError as PipelineError};
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(_kinanim, InputError, PyValueError, "Bad input: the message names the file and the place.");

fn input_error(e: impl std::fmt::Display) -> PyErr {
    InputError::new_err(kinanim_pipeline::printable(&e.to_string()))
}

/// A trial: named markers × frames × 3 coordinates in metres at a fixed rate, as kinanim reads
/// it (missing samples NaN).
#[pyclass(module = "kinanim._kinanim", frozen)]
pub struct Trial {
    inner: CoreTrial,
    path: PathBuf,
}

#[pymethods]
impl Trial {
    /// The file the trial was read from.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }
    /// Marker names, unique (a repeated label gets `_2`, `_3` …), in the file's order.
    #[getter]
    fn markers(&self) -> Vec<String> {
        self.inner.markers.iter().map(|m| m.name.clone()).collect()
    }
    /// The file's labels, in the same order.
    #[getter]
    fn labels(&self) -> Vec<String> {
        self.inner.markers.iter().map(|m| m.label.clone()).collect()
    }
    #[getter]
    fn sample_rate_hz(&self) -> f64 {
        self.inner.sample_rate_hz
    }
    #[getter]
    fn n_frames(&self) -> usize {
        self.inner.n_frames()
    }
    /// 2 for planar data (z = 0), 3 otherwise.
    #[getter]
    fn dims(&self) -> usize {
        self.inner.dims
    }
    /// The file's length unit (the arrays are metres whatever it was).
    #[getter]
    fn units(&self) -> &'static str {
        self.inner.source_unit.symbol()
    }
    /// The file's frame numbers.
    #[getter]
    fn frame_numbers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_slice(py, &self.inner.frame_numbers)
    }
    /// Each frame's time, seconds (the file's start time plus i / rate).
    #[getter]
    fn time_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let t: Vec<f64> = (0..self.inner.n_frames()).map(|i| self.inner.time_s(i)).collect();
        PyArray1::from_vec(py, t)
    }
    /// Warnings the reader gave (a repaired header, a guessed unit …).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }
    /// A marker's positions, a `(frames, 3)` float64 array in metres (NaN where missing).
    fn positions<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self.marker(name)?;
        let flat: Vec<f64> = m.positions_m.iter().flat_map(|p| p.iter().copied()).collect();
        let a =
            Array2::from_shape_vec((m.positions_m.len(), 3), flat).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(PyArray2::from_owned_array(py, a))
    }
    /// Where each of a marker's samples came from: `raw`, `filtered`, `interpolated`,
    /// `tracked`, `manual` or `missing`.
    fn provenance(&self, name: &str) -> PyResult<Vec<&'static str>> {
        Ok(self.marker(name)?.provenance.iter().map(|p| p.name()).collect())
    }
    fn __repr__(&self) -> String {
        format!(
            "<kinanim.Trial {:?}: {} markers, {} frames at {} Hz>",
            self.path.display().to_string(),
            self.inner.markers.len(),
            self.inner.n_frames(),
            self.inner.sample_rate_hz
        )
    }
}

impl Trial {
    fn marker(&self, name: &str) -> PyResult<&kinanim_core::Marker> {
        self.inner.marker(name).ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "no marker {name:?} in {}; it has {:?}",
                self.path.display(),
                self.inner.marker_names()
            ))
        })
    }
}

fn read_options(rate_hz: Option<f64>, units: Option<&str>) -> PyResult<kinanim_io::ReadOptions> {
    let units = units
        .map(|u| LengthUnit::parse(u).ok_or_else(|| input_error(format!("unknown unit {u:?}; expected mm, cm or m"))))
        .transpose()?;
    if let Some(r) = rate_hz.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(input_error(format!("rate_hz {r} is not a positive rate")));
    }
    Ok(kinanim_io::ReadOptions { rate_hz, units })
}

/// Reads a trial file (.csv .txt .trc .c3d .kva, or a .bvh's joints as markers) into a Trial.
#[pyfunction]
#[pyo3(signature = (path, *, rate_hz=None, units=None))]
fn read(path: PathBuf, rate_hz: Option<f64>, units: Option<&str>) -> PyResult<Trial> {
    let options = read_options(rate_hz, units)?;
    let inner = kinanim_pipeline::inputs::read_any(&path, &options).map_err(input_error)?;
    Ok(Trial { inner, path })
}

/// Writes a trial as CSV, TRC or C3D (by the extension), never over an existing input. A
/// UserWarning says what the file cannot keep (a TRC is read back as Y up).
#[pyfunction]
fn write(py: Python<'_>, trial: &Trial, path: PathBuf) -> PyResult<()> {
    kinanim_io::check_outputs(std::slice::from_ref(&trial.path), &[(path.clone(), "the trial".into())])
        .map_err(input_error)?;
    for w in kinanim_pipeline::inputs::conversion_warnings(&trial.inner, &path) {
        let text = std::ffi::CString::new(format!("{}: {w}", path.display())).unwrap_or_default();
        PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyUserWarning>(), &text, 1)?;
    }
    kinanim_io::write_trial(&path, &trial.inner).map_err(input_error)
}

/// The analysis settings from `analyze`'s keyword arguments (the command's option names).
#[allow(clippy::too_many_arguments)]
fn settings(
    model: &str,
    filter: &str,
    max_gap: usize,
    plane: &str,
    release_method: Option<&str>,
    side: Option<&str>,
    rate_hz: Option<f64>,
    units: Option<&str>,
    target: Option<(f64, f64)>,
) -> PyResult<AnalyzeSettings> {
    let mut s = AnalyzeSettings { read: read_options(rate_hz, units)?, ..AnalyzeSettings::default() };
    if !model.eq_ignore_ascii_case("auto") {
        s.auto_model = false;
        s.model = kinanim_kinematics::Model::load(model).map_err(input_error)?;
    }
    s.cleaning.cutoff = filter.parse().map_err(input_error)?;
    s.cleaning.max_gap_frames = max_gap;
    s.kinematics.plane = plane.parse::<kinanim_kinematics::PlaneSpec>().map_err(input_error)?;
    s.kinematics.side = side.map(str::parse).transpose().map_err(input_error)?;
    s.release.options.method = release_method.map(|m| m.parse()).transpose().map_err(input_error)?;
    if let Some((x, y)) = target.filter(|(x, y)| !(x.is_finite() && y.is_finite())) {
        return Err(input_error(format!("target ({x}, {y}): expected two numbers x, y in metres")));
    }
    s.release.options.target =
        target.map(|(x, y)| kinanim_ball::Target { x_m: x, y_m: y, plane: s.release.target_plane });
    Ok(s)
}

/// The analysis of a trial (a Trial or a path) as `kinanim analyze --json` prints it.
#[pyfunction]
#[pyo3(signature = (trial_or_path, *, model="auto", filter="none", max_gap=0, plane="auto", release_method=None, side=None, rate_hz=None, units=None, target=None))]
#[allow(clippy::too_many_arguments)]
fn analyze_json(
    py: Python<'_>,
    trial_or_path: &Bound<'_, PyAny>,
    model: &str,
    filter: &str,
    max_gap: usize,
    plane: &str,
    release_method: Option<&str>,
    side: Option<&str>,
    rate_hz: Option<f64>,
    units: Option<&str>,
    target: Option<(f64, f64)>,
) -> PyResult<String> {
    // As the command: the model's markers read and cleaned, the others named.
    let settings = AnalyzeSettings {
        model_markers_only: true,
        ..settings(model, filter, max_gap, plane, release_method, side, rate_hz, units, target)?
    };
    let analysis = if let Ok(t) = trial_or_path.downcast::<Trial>() {
        if rate_hz.is_some() || units.is_some() {
            return Err(input_error("rate_hz and units apply when reading a file: give them to kinanim.read"));
        }
        let t = t.get();
        let (path, trial) = (t.path.clone(), t.inner.clone());
        py.allow_threads(|| kinanim_pipeline::analyze_trial(&path, trial, &settings))
    } else {
        let path: PathBuf = trial_or_path.extract()?;
        py.allow_threads(|| kinanim_pipeline::analyze_file(&path, &settings))
    }
    .map_err(input_error)?;
    serde_json::to_string(&analysis.report()).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The coordination of a session's trials, as `kinanim coord --json` prints it.
#[pyfunction]
#[pyo3(signature = (paths, *, block=30, permutations=1000, seed=1, bootstrap=1000, hold_x="own", variables="speed,angle,height", model="auto", filter="none", max_gap=0, target=None))]
#[allow(clippy::too_many_arguments)]
fn coord_json(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    block: usize,
    permutations: usize,
    seed: u64,
    bootstrap: usize,
    hold_x: &str,
    variables: &str,
    model: &str,
    filter: &str,
    max_gap: usize,
    target: Option<(f64, f64)>,
) -> PyResult<String> {
    let settings = settings(model, filter, max_gap, "auto", None, None, None, None, target)?;
    let hold_x = match hold_x {
        "own" => kinanim_coord::HoldX::Own,
        "mean" => kinanim_coord::HoldX::Mean,
        other => return Err(input_error(format!("hold_x {other:?}: expected own or mean"))),
    };
    let variables = match variables.replace(' ', "").as_str() {
        "speed,angle,height" => kinanim_coord::Variables::SpeedAngleHeight,
        "speed,angle,height,x" => kinanim_coord::Variables::WithX,
        other => return Err(input_error(format!("variables {other:?}: expected speed,angle,height[,x]"))),
    };
    if block < 3 {
        return Err(input_error(format!("block {block}: a block needs at least 3 trials")));
    }
    if permutations == 0 {
        return Err(input_error("permutations must be at least 1"));
    }
    if !(bootstrap == 0 || (100..=100_000).contains(&bootstrap)) {
        return Err(input_error(format!("bootstrap {bootstrap}: expected 0 (no intervals) or 100 to 100000")));
    }
    if variables == kinanim_coord::Variables::WithX && hold_x == kinanim_coord::HoldX::Mean {
        return Err(input_error(
            "x is one of the variables, so it is permuted, not held: hold_x='mean' does not apply",
        ));
    }
    let json = py.allow_threads(|| -> Result<String, PipelineError> {
        let files = kinanim_pipeline::inputs::expand_inputs(&paths)?;
        let batch = kinanim_pipeline::batch::analyze_batch(files, &settings, &|| {})?;
        if let Some((_, e)) = batch.failures.into_iter().next() {
            return Err(e);
        }
        let options = kinanim_coord::CoordOptions {
            per_block: block,
            permutations,
            seed,
            bootstrap,
            hold_x,
            variables,
            ..kinanim_coord::CoordOptions::default()
        };
        let kinanim_pipeline::session::Coordination { rows, blocks, skipped, options } =
            kinanim_pipeline::session::coordination(&batch.analyses, options)?;
        let json = kinanim_pipeline::session::coord_json(&rows, &blocks, &skipped, &options);
        serde_json::to_string(&json)
            .map_err(|e| PipelineError::Usage { path: "coordination".into(), message: e.to_string() })
    });
    json.map_err(input_error)
}

#[pymodule]
fn _kinanim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add_class::<Trial>()?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(write, m)?)?;
    m.add_function(wrap_pyfunction!(analyze_json, m)?)?;
    m.add_function(wrap_pyfunction!(coord_json, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
