//! What a file holds (`kinanim info`): markers, frames, rate, units, the plane, analog
//! channels, a target the file names, and what each built-in model would match.

use std::path::Path;

use kinanim_io::ReadOptions;
use kinanim_kinematics::{Model, Options};
use serde::Serialize;

use crate::analysis::InputError;

#[derive(Clone, Debug, Serialize)]
pub struct InfoMarker {
    pub name: String,
    pub label: String,
    pub present: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct InfoPlane {
    pub axes: Option<String>,
    pub rule: String,
    pub up: Option<String>,
}

#[derive(Clone, Debug, Serialize)]
/// `kinanim info --json`, per file.
pub struct InfoJson {
    pub file: String,
    pub frames: usize,
    pub first_frame: Option<i64>,
    pub sample_rate_hz: f64,
    pub dims: usize,
    pub units: &'static str,
    pub markers: Vec<InfoMarker>,
    pub plane: InfoPlane,
    pub analog_channels: Vec<String>,
    pub analog_rate_hz: Option<f64>,
    pub target_m: Option<[f64; 2]>,
    /// Per built-in model: the file labels it would use, root first, or null.
    pub models: std::collections::BTreeMap<String, Option<Vec<String>>>,
    /// Why a model does not match, per model that does not.
    pub model_errors: std::collections::BTreeMap<String, String>,
    pub warnings: Vec<String>,
}

/// What a file holds, and what each built-in model (and `extra`) would match in it.
pub fn info_of(path: &Path, read: &ReadOptions, extra: Option<&Model>) -> Result<InfoJson, InputError> {
    let trial = kinanim_io::read_trial(path, read)?;
    let mut models = std::collections::BTreeMap::new();
    let mut model_errors = std::collections::BTreeMap::new();
    let mut plane_chain: Option<Vec<usize>> = None;
    for m in [Model::arm5(), Model::ball()].into_iter().chain(extra.cloned()) {
        match m.resolve_side(&trial, None) {
            Ok(r) => {
                let labels = r.indices.iter().map(|&k| trial.markers[k].label.clone()).collect();
                if m.name == "arm5" || (extra.is_some_and(|e| e.name == m.name) && m.chain.len() >= 2) {
                    plane_chain = Some(r.indices.clone());
                }
                models.insert(m.name.clone(), Some(labels));
            }
            Err(e) => {
                models.insert(m.name.clone(), None);
                model_errors.insert(m.name.clone(), e.to_string());
            }
        }
    }
    // Without a model's chain: the marker with the most samples, alone.
    let most = (0..trial.markers.len()).max_by_key(|&k| trial.markers[k].present_count());
    let chain = plane_chain.unwrap_or_else(|| most.into_iter().collect());
    let (axes, rule) = if chain.is_empty() {
        (None, "no markers".to_string())
    } else {
        match kinanim_kinematics::project_with_rule(&trial, &chain, &Options::default()) {
            Ok((o, rule)) => (kinanim_kinematics::plane::axes_name(&o), rule),
            Err(e) => (None, e.to_string()),
        }
    };
    Ok(InfoJson {
        file: path.display().to_string(),
        frames: trial.n_frames(),
        first_frame: trial.frame_numbers.first().copied(),
        sample_rate_hz: trial.sample_rate_hz,
        dims: trial.dims,
        units: trial.source_unit.symbol(),
        markers: trial
            .markers
            .iter()
            .map(|m| InfoMarker { name: m.name.clone(), label: m.label.clone(), present: m.present_count() })
            .collect(),
        plane: InfoPlane { axes, rule, up: trial.up_axis.as_ref().map(|(a, said)| format!("{a} ({said})")) },
        analog_channels: trial.analog.as_ref().map(|a| a.labels.clone()).unwrap_or_default(),
        analog_rate_hz: trial.analog.as_ref().map(|a| a.sample_rate_hz),
        target_m: trial.target_m,
        models,
        model_errors,
        warnings: trial.warnings.clone(),
    })
}

/// What `kinanim info` prints for a file.
pub fn text(i: &InfoJson) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    _ = writeln!(
        out,
        "{}: {} frames at {} Hz ({}-D, {}), {} markers",
        i.file,
        i.frames,
        i.sample_rate_hz,
        i.dims,
        i.units,
        i.markers.len()
    );
    _ = writeln!(out, "  plane {}: {}", i.plane.axes.as_deref().unwrap_or("oblique"), i.plane.rule);
    for (k, m) in i.markers.iter().enumerate() {
        let label = if m.label == m.name { String::new() } else { format!("  (label {:?})", m.label) };
        _ = writeln!(
            out,
            "  {:>4}  {:<24} {:>7} of {} frames{label}",
            k + 1,
            format!("{:?}", m.name),
            m.present,
            i.frames
        );
    }
    if !i.analog_channels.is_empty() {
        _ = writeln!(
            out,
            "  analog: {} channels at {} Hz: {}",
            i.analog_channels.len(),
            i.analog_rate_hz.unwrap_or(f64::NAN),
            i.analog_channels.iter().map(|l| format!("{l:?}")).collect::<Vec<_>>().join(", ")
        );
    }
    if let Some([x, y]) = i.target_m {
        _ = writeln!(out, "  target: x {x} m, y {y} m (named by the file)");
    }
    for (name, labels) in &i.models {
        match labels {
            Some(l) => _ = writeln!(out, "  model {name}: {}", l.join(" → ")),
            None => {
                _ = writeln!(
                    out,
                    "  model {name}: no match ({})",
                    i.model_errors.get(name).map(String::as_str).unwrap_or("")
                )
            }
        }
    }
    for w in &i.warnings {
        _ = writeln!(out, "  note: {w}");
    }
    out
}
