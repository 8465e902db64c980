//! Gap filling and filtering of a whole [`Trial`], with a report of what was done.

use kinanim_core::{Provenance, Trial};

use crate::spline::{smoothing_spline, HalfOrder, Smoothness, SplineChoice};
use crate::{auto_cutoff, fill_gaps, lowpass_many, Convention, Lowpass, ResidualAnalysis, SignalError};

/// Which cutoff to use.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Cutoff {
    /// No filtering.
    #[default]
    None,
    /// Winter's residual analysis picks the cutoff.
    Auto,
    /// A fixed cutoff, Hz.
    Hz(f64),
    /// No Butterworth: Woltring's quintic smoothing spline with λ chosen by generalized
    /// cross-validation ([`crate::spline`]).
    Gcv,
}

impl std::str::FromStr for Cutoff {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "none" => Ok(Cutoff::None),
            "auto" => Ok(Cutoff::Auto),
            "gcv" => Ok(Cutoff::Gcv),
            other => match other.parse::<f64>() {
                Ok(hz) if hz.is_finite() && hz > 0.0 => Ok(Cutoff::Hz(hz)),
                _ => Err(format!("filter {s:?}: expected auto, gcv, none or a cutoff in Hz")),
            },
        }
    }
}

/// Whether residual analysis picks one cutoff per coordinate or one per marker.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AutoScope {
    #[default]
    Coordinate,
    Marker,
}

impl std::str::FromStr for AutoScope {
    type Err = String;
    /// `coordinate` or `marker`.
    fn from_str(s: &str) -> Result<AutoScope, String> {
        match s.to_ascii_lowercase().as_str() {
            "coordinate" => Ok(AutoScope::Coordinate),
            "marker" => Ok(AutoScope::Marker),
            _ => Err(format!("{s:?}: expected coordinate or marker")),
        }
    }
}

/// How a trial is cleaned before analysis.
#[derive(Clone, Debug, Default)]
pub struct Cleaning {
    pub cutoff: Cutoff,
    pub convention: Convention,
    pub scope: AutoScope,
    /// Fill gaps of at most this many frames (0: fill nothing).
    pub max_gap_frames: usize,
    /// Markers (by unique name) left unfiltered — a ball in flight, whose kink at release a
    /// low-pass would smear. Gaps are still filled.
    pub unfiltered: Vec<String>,
}

/// The cutoffs applied to one marker, per coordinate (None: not filtered).
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerCutoffs {
    pub marker: String,
    /// The Butterworth cutoff, or for the GCV spline its equivalent cutoff (gain ½).
    pub cutoff_hz: Vec<Option<f64>>,
    /// Per coordinate, the GCV spline's choice (empty unless [`Cutoff::Gcv`]).
    pub spline: Vec<Option<SplineChoice>>,
}

/// A gap, by the file's frame numbers (inclusive).
#[derive(Clone, Debug, PartialEq)]
pub struct GapReport {
    pub marker: String,
    pub first_frame: i64,
    pub last_frame: i64,
    pub frames: usize,
}

/// What [`clean`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CleaningReport {
    pub convention: Option<Convention>,
    pub cutoffs: Vec<MarkerCutoffs>,
    pub filled_gaps: Vec<GapReport>,
    pub unfilled_gaps: Vec<GapReport>,
    pub warnings: Vec<String>,
}

/// Marker `m`'s coordinate `d` over the trial, copied out.
fn coordinate(m: &kinanim_core::Marker, d: usize) -> Vec<f64> {
    m.positions_m.iter().map(|p| p[d]).collect()
}

/// Fills short gaps (flagged `Interpolated`), then low-passes every marker not excluded
/// (present raw samples become `Filtered`). Coordinates are filtered independently, each
/// contiguous run separately.
pub fn clean(trial: &mut Trial, cleaning: &Cleaning) -> Result<CleaningReport, SignalError> {
    let mut report = CleaningReport::default();
    let dims = trial.dims;
    let fs = trial.sample_rate_hz;
    for m in trial.markers.iter_mut() {
        // Gaps are the same in every coordinate (a sample is missing as a whole).
        let mut gaps_done = false;
        for d in 0..dims {
            let (y, filled, left) = fill_gaps(&coordinate(m, d), cleaning.max_gap_frames);
            for g in &filled {
                for i in g.start..g.end {
                    m.positions_m[i][d] = y[i];
                }
            }
            if !gaps_done {
                let frame = |i: usize| trial.frame_numbers[i];
                for g in &filled {
                    for i in g.start..g.end {
                        m.provenance[i] = Provenance::Interpolated;
                    }
                    report.filled_gaps.push(GapReport {
                        marker: m.name.clone(),
                        first_frame: frame(g.start),
                        last_frame: frame(g.end - 1),
                        frames: g.len(),
                    });
                }
                for g in &left {
                    report.unfilled_gaps.push(GapReport {
                        marker: m.name.clone(),
                        first_frame: frame(g.start),
                        last_frame: frame(g.end - 1),
                        frames: g.len(),
                    });
                }
                gaps_done = true;
            }
        }
        if dims == 2 {
            // Planar data keep z = 0 on every present sample.
            for (p, prov) in m.positions_m.iter_mut().zip(&m.provenance) {
                if *prov == Provenance::Interpolated {
                    p[2] = 0.0;
                }
            }
        }
    }
    if cleaning.cutoff == Cutoff::None {
        return Ok(report);
    }
    // The Butterworth convention means nothing to the spline.
    report.convention = (cleaning.cutoff != Cutoff::Gcv).then_some(cleaning.convention);
    // The Butterworth channels, filtered together once every marker's cutoffs are known
    // (`lowpass_many`: the same values as one at a time): marker, coordinate, cutoff. A
    // coordinate is copied out only while it is looked at or filtered (a long trial's
    // coordinates are never all copied at once).
    let mut pending: Vec<(usize, usize, f64)> = Vec::new();
    for (k, m) in trial.markers.iter_mut().enumerate() {
        if cleaning.unfiltered.contains(&m.name) {
            report.cutoffs.push(MarkerCutoffs {
                marker: m.name.clone(),
                cutoff_hz: vec![None; dims],
                spline: Vec::new(),
            });
            continue;
        }
        if cleaning.cutoff == Cutoff::Gcv {
            let columns: Vec<Vec<f64>> = (0..dims).map(|d| coordinate(m, d)).collect();
            let choices = smooth_by_gcv(m, &columns, fs, cleaning.scope)?;
            if m.present_count() > 0 && choices.iter().all(Option::is_none) {
                report.warnings.push(format!(
                    "{}: no run of {} samples for the GCV spline; left unsmoothed",
                    m.name,
                    2 * HalfOrder::QUINTIC.get()
                ));
            }
            report.cutoffs.push(MarkerCutoffs {
                marker: m.name.clone(),
                cutoff_hz: choices.iter().map(|c| c.as_ref().map(|c| c.equivalent_cutoff_hz)).collect(),
                spline: choices,
            });
            continue;
        }
        let cutoffs: Vec<Option<f64>> = match cleaning.cutoff {
            Cutoff::None | Cutoff::Gcv => vec![None; dims],
            Cutoff::Hz(hz) => vec![Some(hz); dims],
            Cutoff::Auto => {
                let settings = ResidualAnalysis::new(fs, cleaning.convention);
                match cleaning.scope {
                    AutoScope::Coordinate => (0..dims)
                        .map(|d| auto_cutoff(&[coordinate(m, d).as_slice()], &settings).map(|o| o.map(|c| c.cutoff_hz)))
                        .collect::<Result<_, _>>()?,
                    AutoScope::Marker => {
                        let columns: Vec<Vec<f64>> = (0..dims).map(|d| coordinate(m, d)).collect();
                        let refs: Vec<&[f64]> = columns.iter().map(|c| c.as_slice()).collect();
                        vec![auto_cutoff(&refs, &settings)?.map(|c| c.cutoff_hz); dims]
                    }
                }
            }
        };
        for (d, c) in cutoffs.iter().enumerate() {
            let Some(cutoff_hz) = c else {
                if cleaning.cutoff == Cutoff::Auto && m.present_count() > 0 {
                    report.warnings.push(format!(
                        "{}: residual analysis found no cutoff for coordinate {}; left unfiltered",
                        m.name,
                        ["x", "y", "z"][d]
                    ));
                }
                continue;
            };
            pending.push((k, d, *cutoff_hz));
        }
        if cutoffs.iter().any(Option::is_some) {
            for p in m.provenance.iter_mut().filter(|p| **p == Provenance::Raw) {
                *p = Provenance::Filtered;
            }
        }
        report.cutoffs.push(MarkerCutoffs { marker: m.name.clone(), cutoff_hz: cutoffs, spline: Vec::new() });
    }
    let samples: usize = pending.len() * trial.n_frames();
    // Threads pay for themselves on long trials only (a throw is filtered in microseconds).
    let threads = if samples >= 1 << 18 { kinanim_core::threads::budget() } else { 1 };
    // One call per cutoff and up to a lane group per thread of its channels.
    let mut cutoffs: Vec<f64> = pending.iter().map(|p| p.2).collect();
    cutoffs.sort_by(f64::total_cmp);
    cutoffs.dedup();
    let filters: Vec<Lowpass> = cutoffs
        .into_iter()
        .map(|cutoff_hz| Lowpass { cutoff_hz, sample_rate_hz: fs, convention: cleaning.convention })
        .collect();
    // Every cutoff's filter is checked before any coordinate is filtered: an error leaves the
    // trial unfiltered.
    for filter in &filters {
        filter.biquad()?;
    }
    for filter in &filters {
        let of_it: Vec<(usize, usize)> =
            pending.iter().filter(|p| p.2 == filter.cutoff_hz).map(|p| (p.0, p.1)).collect();
        for chunk in of_it.chunks(crate::LANES * threads) {
            let mut channels: Vec<Vec<f64>> = chunk.iter().map(|&(k, d)| coordinate(&trial.markers[k], d)).collect();
            lowpass_many(&mut channels, filter, threads)?;
            for (&(k, d), y) in chunk.iter().zip(channels) {
                for (p, v) in trial.markers[k].positions_m.iter_mut().zip(&y) {
                    if v.is_finite() {
                        p[d] = *v;
                    }
                }
            }
        }
    }
    Ok(report)
}

/// Replaces a marker's present samples by the quintic GCV spline's values: one λ per coordinate,
/// or one for the marker's coordinates together. Returns the choice per coordinate.
fn smooth_by_gcv(
    m: &mut kinanim_core::Marker,
    columns: &[Vec<f64>],
    fs: f64,
    scope: AutoScope,
) -> Result<Vec<Option<SplineChoice>>, SignalError> {
    let groups: Vec<Vec<usize>> = match scope {
        AutoScope::Coordinate => (0..columns.len()).map(|d| vec![d]).collect(),
        AutoScope::Marker => vec![(0..columns.len()).collect()],
    };
    let mut choices = vec![None; columns.len()];
    // Samples the spline fitted (in runs of at least 2m): those, and only those, are filtered.
    let mut fitted = vec![false; m.positions_m.len()];
    for group in groups {
        let refs: Vec<&[f64]> = group.iter().map(|&d| columns[d].as_slice()).collect();
        let Some(fit) = smoothing_spline(&refs, fs, HalfOrder::QUINTIC, Smoothness::Gcv)? else { continue };
        for (&d, series) in group.iter().zip(&fit.series) {
            for (i, (p, v)) in m.positions_m.iter_mut().zip(&series.values).enumerate() {
                if v.is_finite() {
                    p[d] = *v;
                }
                // A short run keeps its values and gets no derivative.
                if series.velocity[i].is_finite() {
                    fitted[i] = true;
                }
            }
            choices[d] = Some(fit.choice.clone());
        }
    }
    for (p, f) in m.provenance.iter_mut().zip(&fitted) {
        if *f && *p == Provenance::Raw {
            *p = Provenance::Filtered;
        }
    }
    Ok(choices)
}
