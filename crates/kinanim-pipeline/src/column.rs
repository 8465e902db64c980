//! One column of a numeric table smoothed and differentiated (`kinanim filter`): Pezzack's bar,
//! a goniometer, an angle exported by another program.

use std::path::{Path, PathBuf};

use kinanim_signal::trial::Cutoff;
use kinanim_signal::Convention;
use serde::Serialize;

use crate::analysis::InputError;

/// What to filter and how.
#[derive(Clone, Debug)]
pub struct ColumnOptions {
    /// The column (its header name, case-insensitive).
    pub column: String,
    /// The time column giving the rate (default: one named time, t or time_s).
    pub time_column: Option<String>,
    /// The rate, Hz, where the table has no time column (wins over it).
    pub rate_hz: Option<f64>,
    pub cutoff: Cutoff,
    pub convention: Convention,
    /// A column holding the true (or measured) second derivative to compare with.
    pub compare_acceleration: Option<String>,
}

/// The GCV spline's choice, as reported.
#[derive(Clone, Debug, Serialize)]
pub struct SplineJson {
    pub half_order: usize,
    pub lambda_per_sample: f64,
    pub effective_dof: f64,
    pub gcv: f64,
    pub at_search_edge: bool,
}

/// What `kinanim filter --json` prints.
#[derive(Clone, Debug, Serialize)]
pub struct FilterJson {
    pub file: String,
    pub column: String,
    pub samples: usize,
    pub sample_rate_hz: f64,
    /// `auto`, `gcv`, `none` or `fixed`.
    pub method: &'static str,
    /// The Butterworth cutoff; for `gcv` the spline's equivalent cutoff (gain ½).
    pub cutoff_hz: Option<f64>,
    /// The Butterworth convention (null for `gcv` and `none`).
    pub convention: Option<&'static str>,
    /// The GCV spline's choice (`gcv` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spline: Option<SplineJson>,
    /// Where the derivatives come from: `spline` or `central differences`.
    pub derivatives: &'static str,
    pub acceleration_rms_error: Option<f64>,
    pub unfiltered_acceleration_rms_error: Option<f64>,
}

/// A filtered column: the summary, the samples, and what the reading warned about.
#[derive(Clone, Debug)]
pub struct FilteredColumn {
    pub json: FilterJson,
    pub times_s: Vec<f64>,
    pub raw: Vec<f64>,
    pub filtered: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    pub warnings: Vec<String>,
}

impl FilteredColumn {
    /// `time_s,raw,filtered,velocity,acceleration`, headed `# kinanim filter`.
    pub fn csv(&self) -> String {
        let f = kinanim_io::fmt_f64;
        let mut csv = String::from("# kinanim filter\ntime_s,raw,filtered,velocity,acceleration\n");
        for i in 0..self.raw.len() {
            csv.push_str(&format!(
                "{},{},{},{},{}\n",
                f(self.times_s[i]),
                f(self.raw[i]),
                f(self.filtered[i]),
                f(self.velocity[i]),
                f(self.acceleration[i])
            ));
        }
        csv
    }

    /// What `kinanim filter` prints (without `--json`).
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let r = &self.json;
        let mut out = String::new();
        _ = writeln!(out, "{}: column {:?}, {} samples at {} Hz", r.file, r.column, r.samples, r.sample_rate_hz);
        _ = match (&r.spline, r.cutoff_hz, r.convention) {
            (Some(s), Some(c), _) => writeln!(
                out,
                "  GCV quintic spline: λ {:.6} per sample, {:.2} degrees of freedom, gain ½ at {c:.3} Hz; \
                 derivatives from the spline{}",
                s.lambda_per_sample,
                s.effective_dof,
                if s.at_search_edge { " (GCV's minimum is at the end of the range searched)" } else { "" }
            ),
            (_, Some(c), Some(conv)) => writeln!(out, "  low-pass: {c:.3} Hz ({conv} convention)"),
            _ => writeln!(out, "  not filtered"),
        };
        out
    }
}

/// RMS of a − b over the samples where both are numbers.
pub fn rms_difference(a: &[f64], b: &[f64]) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for (p, q) in a.iter().zip(b) {
        if (p - q).is_finite() {
            s += (p - q) * (p - q);
            n += 1;
        }
    }
    (n > 0).then(|| (s / n as f64).sqrt())
}

/// Reads the table (a blank- or tab-separated text table, or Kinovea's kinematics CSV) and
/// smooths and differentiates the column.
pub fn filter_column(path: &Path, options: &ColumnOptions) -> Result<FilteredColumn, InputError> {
    let usage = |message: String| InputError::Usage { path: path.to_path_buf(), message };
    let bytes = kinanim_io::read_regular_file(path)?;
    let format = kinanim_io::Format::from_path(path);
    if matches!(format, Some(kinanim_io::Format::C3d) | Some(kinanim_io::Format::Trc) | Some(kinanim_io::Format::Kva)) {
        return Err(usage(
            "kinanim filter reads a text table or Kinovea's kinematics CSV; for markers use analyze --filter".into(),
        ));
    }
    let is_csv = format == Some(kinanim_io::Format::Csv);
    let table = if is_csv {
        kinanim_io::kinovea::read_kinematics_table(path, &bytes)?
    } else {
        kinanim_io::text::read_table(path, &bytes)?
    };
    let find = |name: &str| table.columns.iter().position(|c| c.trim().eq_ignore_ascii_case(name.trim()));
    let column = |name: &str| -> Result<Vec<f64>, InputError> {
        let k = find(name).ok_or_else(|| usage(format!("no column {name:?}; the table has {:?}", table.columns)))?;
        Ok(table.rows.iter().map(|r| r.get(k).copied().unwrap_or(f64::NAN)).collect())
    };
    let x = column(&options.column)?;
    let mut warnings = Vec::new();
    let rate = match (options.rate_hz, &options.time_column) {
        (Some(r), _) if r.is_finite() && r > 0.0 => r,
        (Some(r), _) => {
            return Err(InputError::Usage {
                path: PathBuf::from("--rate-hz"),
                message: format!("{r} is not a positive rate"),
            })
        }
        (None, Some(t)) => kinanim_io::rate_from_times(&column(t)?, &mut warnings)
            .ok_or_else(|| usage(format!("column {t:?} gives no rate (fewer than two increasing times)")))?,
        (None, None) => {
            let t = ["time", "t", "time_s"].iter().find_map(|n| find(n)).ok_or_else(|| {
                usage(format!(
                    "no time column (time, t): give --time-column or --rate-hz; the table has {:?}",
                    table.columns
                ))
            })?;
            let times: Vec<f64> = table.rows.iter().map(|r| r[t]).collect();
            kinanim_io::rate_from_times(&times, &mut warnings)
                .ok_or_else(|| usage("the time column gives no rate".into()))?
        }
    };
    let signal_err = |source| InputError::Signal { path: path.to_path_buf(), source };
    let derivatives = |y: &[f64]| {
        let v = kinanim_signal::derivative(y, rate);
        let a = kinanim_signal::derivative(&v, rate);
        (v, a)
    };
    let (cutoff_hz, spline, filtered, velocity, acceleration) = match options.cutoff {
        Cutoff::Gcv => {
            let fit = kinanim_signal::spline::smoothing_spline(
                &[x.as_slice()],
                rate,
                kinanim_signal::spline::HalfOrder::QUINTIC,
                kinanim_signal::spline::Smoothness::Gcv,
            )
            .map_err(signal_err)?
            .ok_or_else(|| usage("too few samples for the GCV spline (6 in a row at least)".into()))?;
            let choice = fit.choice;
            let Some(s) = fit.series.into_iter().next() else {
                return Err(usage("the GCV spline gave no series".into()));
            };
            let spline = SplineJson {
                half_order: choice.half_order.get(),
                lambda_per_sample: choice.lambda_per_sample,
                effective_dof: choice.effective_dof,
                gcv: choice.gcv,
                at_search_edge: choice.at_search_edge,
            };
            (Some(choice.equivalent_cutoff_hz), Some(spline), s.values, s.velocity, s.acceleration)
        }
        Cutoff::None => {
            let (v, a) = derivatives(&x);
            (None, None, x.clone(), v, a)
        }
        butterworth => {
            let c = match butterworth {
                Cutoff::Hz(hz) => hz,
                _ => {
                    let settings = kinanim_signal::ResidualAnalysis::new(rate, options.convention);
                    let choice = kinanim_signal::auto_cutoff(&[x.as_slice()], &settings).map_err(signal_err)?;
                    choice
                        .ok_or_else(|| {
                            usage(
                                "residual analysis found no cutoff for this column (too few samples, or a residual \
                                 that never falls to its noise level: a smooth ramp has no noise to find)"
                                    .into(),
                            )
                        })?
                        .cutoff_hz
                }
            };
            let y = kinanim_signal::lowpass(
                &x,
                &kinanim_signal::Lowpass { cutoff_hz: c, sample_rate_hz: rate, convention: options.convention },
            )
            .map_err(signal_err)?;
            let (v, a) = derivatives(&y);
            (Some(c), None, y, v, a)
        }
    };
    // The times written out: the table's own where it has a time column, else i / rate.
    let time_col =
        options.time_column.as_deref().and_then(find).or_else(|| ["time", "t", "time_s"].iter().find_map(|n| find(n)));
    let times_s: Vec<f64> = match time_col {
        Some(k) => table.rows.iter().map(|r| r.get(k).copied().unwrap_or(f64::NAN)).collect(),
        None => (0..x.len()).map(|i| i as f64 / rate).collect(),
    };
    let (acc_err, raw_err) = match &options.compare_acceleration {
        Some(name) => {
            let truth = column(name)?;
            let raw = kinanim_signal::derivative(&kinanim_signal::derivative(&x, rate), rate);
            (rms_difference(&acceleration, &truth), rms_difference(&raw, &truth))
        }
        None => (None, None),
    };
    let json = FilterJson {
        file: path.display().to_string(),
        column: options.column.clone(),
        samples: x.len(),
        sample_rate_hz: rate,
        method: match options.cutoff {
            Cutoff::None => "none",
            Cutoff::Auto => "auto",
            Cutoff::Hz(_) => "fixed",
            Cutoff::Gcv => "gcv",
        },
        cutoff_hz,
        convention: matches!(options.cutoff, Cutoff::Auto | Cutoff::Hz(_)).then(|| options.convention.name()),
        derivatives: if spline.is_some() { "spline" } else { "central differences" },
        spline,
        acceleration_rms_error: acc_err,
        unfiltered_acceleration_rms_error: raw_err,
    };
    Ok(FilteredColumn { json, times_s, raw: x, filtered, velocity, acceleration, warnings })
}
