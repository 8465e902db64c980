//! One trial's analysis and its JSON form (degrees at this edge, radians inside).

use std::path::{Path, PathBuf};

use kinanim_core::Trial;
use kinanim_io::ReadOptions;
use kinanim_kinematics::{Kinematics, Model, Options, Reconstruction};
use serde::Serialize;

/// What `analyze` needs to know besides the file.
#[derive(Clone, Debug)]
pub struct AnalyzeSettings {
    pub read: ReadOptions,
    pub model: Model,
    pub kinematics: Options,
}

/// A trial with its kinematics.
pub struct Analysis {
    pub path: PathBuf,
    pub trial: Trial,
    pub kinematics: Kinematics,
    pub reconstruction: Reconstruction,
}

/// An input problem (exit code 2) with the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error(transparent)]
    Read(#[from] kinanim_io::ReadError),
    #[error("{}: {source}", path.display())]
    Kinematics {
        path: PathBuf,
        source: kinanim_kinematics::KinematicsError,
    },
    #[error(transparent)]
    Model(#[from] kinanim_kinematics::ModelError),
    #[error("{}: {message}", path.display())]
    Usage { path: PathBuf, message: String },
}

pub fn analyze_file(path: &Path, settings: &AnalyzeSettings) -> Result<Analysis, InputError> {
    let trial = kinanim_io::read_trial(path, &settings.read)?;
    analyze_trial(path, trial, settings)
}

pub fn analyze_trial(
    path: &Path,
    trial: Trial,
    settings: &AnalyzeSettings,
) -> Result<Analysis, InputError> {
    let kinematics = kinanim_kinematics::analyze(&trial, &settings.model, &settings.kinematics)
        .map_err(|source| InputError::Kinematics {
            path: path.to_path_buf(),
            source,
        })?;
    let reconstruction = kinanim_kinematics::reconstruct(&kinematics);
    Ok(Analysis {
        path: path.to_path_buf(),
        trial,
        kinematics,
        reconstruction,
    })
}

fn opt(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn deg(x: f64) -> Option<f64> {
    opt(x.to_degrees())
}

#[derive(Serialize)]
pub struct Report {
    pub file: String,
    pub frames: usize,
    pub sample_rate_hz: f64,
    pub source_unit: String,
    pub markers: Vec<String>,
    pub model: String,
    pub plane: PlaneJson,
    pub segments: Vec<SegmentJson>,
    pub joints: Vec<JointJson>,
    pub root: RootJson,
    pub reconstruction_rms_m: serde_json::Map<String, serde_json::Value>,
    pub warnings: Vec<String>,
}

#[derive(Serialize)]
pub struct PlaneJson {
    /// The picture's right, in lab coordinates.
    pub h: [f64; 3],
    /// The picture's up.
    pub v: [f64; 3],
    pub normal: [f64; 3],
    pub flip_x: bool,
}

#[derive(Serialize)]
pub struct SegmentJson {
    pub name: String,
    pub from: String,
    pub to: String,
    pub length_mean_m: Option<f64>,
    pub length_sd_m: Option<f64>,
}

#[derive(Serialize)]
pub struct JointJson {
    pub name: String,
    pub alpha_deg: Vec<Option<f64>>,
    pub theta_deg: Vec<Option<f64>>,
}

#[derive(Serialize)]
pub struct RootJson {
    pub marker: String,
    pub translation_m: Vec<Option<[f64; 2]>>,
    pub rotation_deg: Vec<Option<f64>>,
}

impl Analysis {
    pub fn warnings(&self) -> Vec<String> {
        self.trial
            .warnings
            .iter()
            .chain(&self.kinematics.warnings)
            .cloned()
            .collect()
    }

    pub fn report(&self) -> Report {
        let k = &self.kinematics;
        let o = &k.orientation;
        let mut rms = serde_json::Map::new();
        for (i, e) in self.reconstruction.rms_m.iter().enumerate() {
            let name = k
                .segments
                .get(i)
                .map(|s| s.from.clone())
                .unwrap_or_else(|| k.segments[i - 1].to.clone());
            rms.insert(
                name,
                opt(*e).map_or(serde_json::Value::Null, serde_json::Value::from),
            );
        }
        Report {
            file: self.path.display().to_string(),
            frames: self.trial.n_frames(),
            sample_rate_hz: self.trial.sample_rate_hz,
            source_unit: self.trial.source_unit.symbol().to_string(),
            markers: self.trial.markers.iter().map(|m| m.name.clone()).collect(),
            model: k.model.clone(),
            plane: PlaneJson {
                h: o.h,
                v: o.v,
                normal: o.normal,
                flip_x: o.flip_x,
            },
            segments: k
                .segments
                .iter()
                .map(|s| {
                    let (mean, sd) = s.length_stats_m();
                    SegmentJson {
                        name: s.name.clone(),
                        from: s.from.clone(),
                        to: s.to.clone(),
                        length_mean_m: opt(mean),
                        length_sd_m: opt(sd),
                    }
                })
                .collect(),
            joints: k
                .joints
                .iter()
                .map(|j| JointJson {
                    name: j.name.clone(),
                    alpha_deg: j.alpha_rad.iter().map(|a| deg(*a)).collect(),
                    theta_deg: j.theta_rad.iter().map(|a| deg(*a)).collect(),
                })
                .collect(),
            root: RootJson {
                marker: k.root.marker.clone(),
                translation_m: k
                    .root
                    .translation_m
                    .iter()
                    .map(|t| (t[0].is_finite() && t[1].is_finite()).then_some(*t))
                    .collect(),
                rotation_deg: k.root.rotation_rad.iter().map(|a| deg(*a)).collect(),
            },
            reconstruction_rms_m: rms,
            warnings: self.warnings(),
        }
    }

    /// Per-frame angles as CSV: `frame,time_s,<joint>_alpha_deg,<joint>_theta_deg,…,root_rotation_deg`.
    pub fn angles_csv(&self) -> String {
        let k = &self.kinematics;
        let mut s = String::from("frame,time_s");
        for j in &k.joints {
            s.push_str(&format!(",{0}_alpha_deg,{0}_theta_deg", j.name));
        }
        s.push_str(",root_dx_m,root_dy_m,root_rotation_deg\n");
        for i in 0..self.trial.n_frames() {
            s.push_str(&format!(
                "{},{}",
                self.trial.frame_numbers[i],
                kinanim_io::fmt_f64(self.trial.time_s(i))
            ));
            for j in &k.joints {
                s.push_str(&format!(
                    ",{},{}",
                    kinanim_io::fmt_f64(j.alpha_rad[i].to_degrees()),
                    kinanim_io::fmt_f64(j.theta_rad[i].to_degrees())
                ));
            }
            let t = k.root.translation_m[i];
            s.push_str(&format!(
                ",{},{},{}\n",
                kinanim_io::fmt_f64(t[0]),
                kinanim_io::fmt_f64(t[1]),
                kinanim_io::fmt_f64(k.root.rotation_rad[i].to_degrees())
            ));
        }
        s
    }
}
