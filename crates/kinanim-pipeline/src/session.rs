//! The session on top of the trials: its rows (release variables and misses), coordination of
//! the release variables per practice block, their JSON and text tables, and the estimator and
//! noise studies.

use std::path::Path;

use kinanim_coord::{BlockResult, CoordOptions, Throw};
use serde::Serialize;

use crate::analysis::{Analysis, InputError};

/// One row of the per-session table.
#[derive(Serialize, Clone, Debug)]
pub struct SessionRow {
    pub trial: usize,
    pub file: String,
    pub block: usize,
    pub release_frame: i64,
    pub speed_m_per_s: f64,
    pub angle_deg: f64,
    pub height_m: f64,
    pub x_m: f64,
    pub miss_m: Option<f64>,
    /// A throw in space at a wall: the release's azimuth (degrees from the picture's right
    /// toward the viewer) and the miss across the picture plane, metres. The row's speed is
    /// then the speed in space, its angle the elevation, its x where the release would be in
    /// the flight's own vertical plane for the wall to be as far (see [`session_rows`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub azimuth_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lateral_miss_m: Option<f64>,
}

impl SessionRow {
    /// The row as the coordination crate's throw (a missing miss is NaN).
    pub fn throw(&self) -> Throw {
        Throw {
            speed_m_per_s: self.speed_m_per_s,
            angle_rad: self.angle_deg.to_radians(),
            height_m: self.height_m,
            x_m: self.x_m,
            miss_m: self.miss_m.unwrap_or(f64::NAN),
        }
    }
}

/// The per-session table: release variables, miss and block of every trial.
///
/// A 3-D trial whose ball flies in space to a wall gives its release in space: the speed in
/// space, the elevation, the height, the miss at the wall. The paper's ballistic model (and so
/// the coordination) sees such a throw in the flight's own vertical plane, where the wall is
/// (wall x − release x) / cos(azimuth) away (the horizontal speed times the flight's time):
/// the row's x is the wall's x less that distance, so the model's miss is the miss in space
/// (tested against a generator's flights).
pub fn session_rows(analyses: &[Analysis], per_block: usize) -> Result<Vec<SessionRow>, InputError> {
    // A trial without a release keeps its place (its block then says why it could not be
    // analysed); the other blocks go on.
    Ok(analyses
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let r = a.release.as_ref();
            let mut row = row(
                k + 1,
                file_name(&a.path),
                k / per_block.max(1) + 1,
                r.map_or(0, |r| a.trial.frame_numbers[r.index]),
                r.map(|r| r.state),
                r.and_then(|r| r.outcome).map(|o| o.miss_m),
            );
            let wall = a.release_options.target.filter(|t| t.plane == kinanim_ball::TargetPlane::Vertical);
            if let (Some(wall), Some(f)) = (wall, a.flight_3d()) {
                if let Some(o) = &f.outcome {
                    // The horizontal distance flown to the wall: the horizontal speed × the time.
                    let flown_m = o.flight_time_s * f.speed_m_per_s * f.elevation_deg.to_radians().cos();
                    row.speed_m_per_s = f.speed_m_per_s;
                    row.angle_deg = f.elevation_deg;
                    row.height_m = f.height_m;
                    row.x_m = wall.x_m - flown_m;
                    row.miss_m = Some(o.miss_m);
                    row.azimuth_deg = Some(f.azimuth_deg);
                    row.lateral_miss_m = Some(o.lateral_miss_m);
                }
            }
            row
        })
        .collect())
}

/// A session row from a release state and its miss; no state: the row keeps its place with no
/// values.
fn row(
    trial: usize,
    file: String,
    block: usize,
    release_frame: i64,
    state: Option<kinanim_ball::ReleaseState>,
    miss_m: Option<f64>,
) -> SessionRow {
    let nan = f64::NAN;
    SessionRow {
        trial,
        file,
        block,
        release_frame,
        speed_m_per_s: state.map_or(nan, |s| s.speed_m_per_s()),
        angle_deg: state.map_or(nan, |s| s.angle_rad().to_degrees()),
        height_m: state.map_or(nan, |s| s.position_m[1]),
        x_m: state.map_or(nan, |s| s.position_m[0]),
        miss_m,
        azimuth_deg: None,
        lateral_miss_m: None,
    }
}

fn file_name(p: &Path) -> String {
    p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string()
}

/// The session's CSV; with throws in space, two more columns: `azimuth_deg,lateral_miss_m`.
pub fn session_csv(rows: &[SessionRow]) -> String {
    let f = kinanim_io::fmt_f64;
    let space = rows.iter().any(|r| r.azimuth_deg.is_some());
    let mut s =
        String::from("# kinanim session\ntrial,file,block,release_frame,speed_m_per_s,angle_deg,height_m,x_m,miss_m");
    s.push_str(if space { ",azimuth_deg,lateral_miss_m\n" } else { "\n" });
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}",
            r.trial,
            r.file,
            r.block,
            r.release_frame,
            f(r.speed_m_per_s),
            f(r.angle_deg),
            f(r.height_m),
            f(r.x_m),
            r.miss_m.map_or(String::new(), f)
        ));
        if space {
            let g = |v: Option<f64>| v.map_or(String::new(), f);
            s.push_str(&format!(",{},{}", g(r.azimuth_deg), g(r.lateral_miss_m)));
        }
        s.push('\n');
    }
    s
}

#[derive(Serialize)]
pub struct CoordJson {
    pub target: serde_json::Value,
    pub per_block: usize,
    pub permutations: usize,
    pub seed: u64,
    /// UCM works on standardized variables unless `--raw-units`: UCM depends on units.
    pub ucm_variables: &'static str,
    pub model: &'static str,
    /// The permuted (execution) variables, and how the release x enters the result function
    /// (null when x is one of the variables).
    pub variables: &'static [&'static str],
    pub hold_x: Option<&'static str>,
    pub bootstrap: usize,
    pub blocks: Vec<BlockJson>,
    /// With `--sensitivity`: every block's indices under each release estimator.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<Vec<SensitivityRun>>,
    /// The first block against the last (exact ICRV and ΔV, permutation tests, Holm-adjusted).
    pub comparisons: Vec<ComparisonJson>,
    /// Blocks that could not be analysed (a leftover shorter than a block, a trial without a
    /// release …), with the reason.
    pub skipped_blocks: Vec<SkippedBlock>,
}

#[derive(Serialize)]
pub struct BlockJson {
    pub block: usize,
    pub trials: Vec<String>,
    pub release_x_m: f64,
    pub miss_mean_m: f64,
    pub miss_sd_m: f64,
    pub icrv: IcrvJson,
    pub tnc: TncJson,
    pub ucm: UcmJson,
    /// Null, or why the block's indices mean little (perfect compensation).
    pub degenerate: Option<String>,
}

#[derive(Serialize)]
pub struct ComparisonJson {
    pub blocks: [usize; 2],
    pub statistic: &'static str,
    pub difference: f64,
    /// Random re-splits of the two blocks' pooled throws the p value is over.
    pub permutations: usize,
    pub p_value: f64,
    pub p_adjusted: f64,
    pub correction: &'static str,
}

#[derive(Serialize)]
pub struct IcrvJson {
    pub index: f64,
    /// The index over every independent shuffle, exactly (the Monte Carlo `index` estimates it).
    pub exact_index: f64,
    pub p_value: f64,
    /// The exact permutation p for blocks of at most 6 trials.
    pub exact_p_value: Option<f64>,
    pub permutations: usize,
    /// Where 1 would fall among the surrogates under no covariation: a null region, not a
    /// confidence interval.
    pub surrogate_ratio_null_region: [f64; 2],
    /// Seeded percentile bootstrap 95 % interval of the exact index.
    pub ci95: Option<[f64; 2]>,
}

#[derive(Serialize)]
pub struct TncJson {
    pub performance_m: f64,
    pub t_cost_m: f64,
    pub n_cost_m: f64,
    pub c_cost_m: f64,
    /// The optimal shift used for T, in the variables' units and in block SDs, and the box.
    pub t_shift: serde_json::Value,
    pub t_shift_sd: serde_json::Value,
    pub t_bound_sd: f64,
    /// C over the restarts, [least, greatest] (the reported C is the greatest: the best
    /// pairing found), metres; and whether C came from the exhaustive search (≤ 6 trials).
    pub c_spread: [f64; 2],
    pub c_exhaustive: bool,
    /// With `--ci-costs`, seeded percentile bootstrap 95 % intervals of each cost, metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ci95: Option<CostsCiJson>,
}

#[derive(Serialize)]
pub struct CostsCiJson {
    pub t_cost_m: [f64; 2],
    pub n_cost_m: [f64; 2],
    pub c_cost_m: [f64; 2],
}

#[derive(Serialize)]
pub struct UcmJson {
    /// Of the units the table uses (standardized by default).
    pub v_ucm: f64,
    pub v_ort: f64,
    pub delta_v: f64,
    /// ΔV's Fisher z-transform over its bounds [−3, 1.5]: ½·ln((3 + ΔV)/(1.5 − ΔV)); with four
    /// variables over [−4, 4/3].
    pub delta_v_z: f64,
    /// Seeded percentile bootstrap 95 % interval of ΔV.
    pub delta_v_ci95: Option<[f64; 2]>,
    pub normalisation: &'static str,
    pub units: &'static str,
    /// Both analyses: standardized ΔV is a function of the linear ICRV, not independent evidence.
    pub raw_units: Option<UcmUnitsJson>,
    pub standardized_units: Option<UcmUnitsJson>,
}

#[derive(Serialize)]
pub struct UcmUnitsJson {
    pub v_ucm: f64,
    pub v_ort: f64,
    pub delta_v: f64,
    pub delta_v_z: f64,
}

fn ucm_units(u: &kinanim_coord::Ucm) -> UcmUnitsJson {
    UcmUnitsJson { v_ucm: u.v_ucm, v_ort: u.v_ort, delta_v: u.delta_v, delta_v_z: u.delta_v_z() }
}

/// A block that could not be analysed, and why.
#[derive(Serialize, Clone, Debug)]
pub struct SkippedBlock {
    pub block: usize,
    pub first_trial: usize,
    pub last_trial: usize,
    pub reason: String,
}

/// A session's coordination: its rows, the blocks analysed and skipped, the options used (the
/// target filled in from the trials).
#[derive(Clone, Debug)]
pub struct Coordination {
    pub rows: Vec<SessionRow>,
    pub blocks: Vec<BlockResult>,
    pub skipped: Vec<SkippedBlock>,
    pub options: CoordOptions,
}

/// The coordination of analysed trials in blocks of `options.per_block`, at the target the
/// trials name (a target in `options` is replaced by it; none is an error).
pub fn coordination(analyses: &[Analysis], mut options: CoordOptions) -> Result<Coordination, InputError> {
    let rows = session_rows(analyses, options.per_block)?;
    options.target = crate::analysis::session_target(analyses).ok_or_else(|| InputError::Usage {
        path: "--target".into(),
        message: "coordination needs a target to measure the miss at: give --target X,Y (the built-in session's files \
                  name theirs)"
            .into(),
    })?;
    let (blocks, skipped) = coordinate(&rows, &options)?;
    Ok(Coordination { rows, blocks, skipped, options })
}

/// What to warn about a coordination: blocks not analysed, blocks too short to trust.
pub fn coordination_warnings(skipped: &[SkippedBlock], per_block: usize) -> Vec<String> {
    let mut out: Vec<String> = skipped
        .iter()
        .map(|b| format!("block {} (trials {}–{}) not analysed: {}", b.block, b.first_trial, b.last_trial, b.reason))
        .collect();
    if per_block < kinanim_coord::MIN_RELIABLE_BLOCK {
        out.push(format!(
            "blocks of {per_block} trials: indices from fewer than {} throws are unreliable",
            kinanim_coord::MIN_RELIABLE_BLOCK
        ));
    }
    out
}

/// Runs the block analyses on the table's trials: the blocks that could be analysed, and the
/// ones that could not with their reasons. An error only when no block could be.
pub fn coordinate(
    rows: &[SessionRow],
    options: &CoordOptions,
) -> Result<(Vec<BlockResult>, Vec<SkippedBlock>), InputError> {
    let throws: Vec<Throw> = rows.iter().map(SessionRow::throw).collect();
    let mut done = Vec::new();
    let mut skipped = Vec::new();
    for (block, trials, result) in kinanim_coord::analyze_each_block(&throws, options) {
        match result {
            Ok(b) => done.push(b),
            Err(e) => skipped.push(SkippedBlock {
                block,
                first_trial: trials.start + 1,
                last_trial: trials.end,
                reason: match e {
                    kinanim_coord::CoordError::NonFinite { trial, what } if what.starts_with("release") => format!(
                        "trial {} ({}) has no release (or a {what} that is not a number)",
                        trials.start + trial + 1,
                        rows.get(trials.start + trial).map_or("", |r| r.file.as_str())
                    ),
                    other => other.to_string(),
                },
            }),
        }
    }
    if done.is_empty() {
        let why = skipped.iter().map(|s| format!("block {}: {}", s.block, s.reason)).collect::<Vec<_>>().join("; ");
        return Err(InputError::Usage {
            path: "coordination".into(),
            message: format!("no block could be analysed ({why})"),
        });
    }
    Ok((done, skipped))
}

pub fn coord_json(
    rows: &[SessionRow],
    blocks: &[BlockResult],
    skipped: &[SkippedBlock],
    options: &CoordOptions,
) -> CoordJson {
    let t = &options.target;
    CoordJson {
        target: serde_json::json!({
            "x_m": t.x_m, "y_m": t.y_m,
            "plane": match t.plane { kinanim_ball::TargetPlane::Vertical => "vertical", kinanim_ball::TargetPlane::Horizontal => "horizontal" }
        }),
        per_block: options.per_block,
        permutations: options.permutations,
        seed: options.seed,
        ucm_variables: if options.standardize {
            "standardized variables (each divided by its SD in the block)"
        } else {
            "raw units (m/s, rad, m)"
        },
        model: match (options.variables, options.hold_x) {
            (kinanim_coord::Variables::WithX, _) => "ballistic miss of (speed, angle, height, release x)",
            (_, kinanim_coord::HoldX::Own) => {
                "ballistic miss of (speed, angle, height), each throw from its own release x"
            }
            (_, kinanim_coord::HoldX::Mean) => {
                "ballistic miss of (speed, angle, height) with release x fixed at the block's mean"
            }
        },
        variables: options.variables.names(),
        hold_x: (options.variables != kinanim_coord::Variables::WithX).then(|| options.hold_x.name()),
        bootstrap: options.bootstrap,
        blocks: blocks
            .iter()
            .map(|b| BlockJson {
                block: b.block,
                trials: rows[b.trials.clone()].iter().map(|r| r.file.clone()).collect(),
                release_x_m: b.release_x_m,
                miss_mean_m: b.miss_mean_m,
                miss_sd_m: b.miss_sd_m,
                icrv: IcrvJson {
                    index: b.icrv.index,
                    exact_index: b.icrv.exact_index,
                    p_value: b.icrv.p_value,
                    exact_p_value: b.icrv.exact_p_value,
                    permutations: b.icrv.permutations,
                    surrogate_ratio_null_region: b.icrv.surrogate_ratio_quantiles,
                    ci95: b.icrv_ci95,
                },
                tnc: TncJson {
                    performance_m: b.tnc.performance_m,
                    t_cost_m: b.tnc.t_cost_m,
                    n_cost_m: b.tnc.n_cost_m,
                    c_cost_m: b.tnc.c_cost_m,
                    t_shift: {
                        let d = &b.tnc.best_shift;
                        let mut m = serde_json::json!({
                            "speed_m_per_s": d[0],
                            "angle_deg": d[1].to_degrees(),
                            "height_m": d[2],
                        });
                        if let Some(x) = d.get(3) {
                            m["x_m"] = (*x).into();
                        }
                        m
                    },
                    t_shift_sd: {
                        let d = &b.tnc.best_shift_sd;
                        let mut m = serde_json::json!({ "speed": d[0], "angle": d[1], "height": d[2] });
                        if let Some(x) = d.get(3) {
                            m["x"] = (*x).into();
                        }
                        m
                    },
                    t_bound_sd: b.tnc.t_bound_sd,
                    c_spread: b.tnc.c_spread_m,
                    c_exhaustive: b.tnc.c_exhaustive,
                    ci95: b.costs_ci95.map(|[t, n, c]| CostsCiJson { t_cost_m: t, n_cost_m: n, c_cost_m: c }),
                },
                ucm: {
                    let (std, raw) = if b.ucm.standardized {
                        (Some(&b.ucm), b.ucm_other.as_ref())
                    } else {
                        (b.ucm_other.as_ref(), Some(&b.ucm))
                    };
                    UcmJson {
                        v_ucm: b.ucm.v_ucm,
                        v_ort: b.ucm.v_ort,
                        delta_v: b.ucm.delta_v,
                        delta_v_z: b.ucm.delta_v_z(),
                        delta_v_ci95: b.delta_v_ci95,
                        normalisation: b.ucm.normalisation,
                        units: if b.ucm.standardized { "standardized" } else { "raw" },
                        raw_units: raw.map(ucm_units),
                        standardized_units: std.map(ucm_units),
                    }
                },
                degenerate: b.degenerate.clone(),
            })
            .collect(),
        skipped_blocks: skipped.to_vec(),
        comparisons: comparisons(rows, blocks, options),
        sensitivity: None,
    }
}

/// Re-splits of the first-versus-last comparison: `--bootstrap`'s B, at least 100 (so
/// `--bootstrap 0`, no intervals, still compares the blocks).
pub fn comparison_permutations(options: &CoordOptions) -> usize {
    options.bootstrap.max(100)
}

/// The first analysed block against the last.
fn comparisons(rows: &[SessionRow], blocks: &[BlockResult], options: &CoordOptions) -> Vec<ComparisonJson> {
    let (Some(first), Some(last)) = (blocks.first(), blocks.last()) else { return Vec::new() };
    if first.block == last.block {
        return Vec::new();
    }
    let throws = |b: &BlockResult| -> Vec<Throw> { rows[b.trials.clone()].iter().map(SessionRow::throw).collect() };
    let (a, b) = (throws(first), throws(last));
    let permutations = comparison_permutations(options);
    kinanim_coord::compare_blocks((first.block, &a), (last.block, &b), options, permutations)
        .unwrap_or_default()
        .into_iter()
        .map(|c| ComparisonJson {
            blocks: c.blocks,
            statistic: c.statistic,
            difference: c.difference,
            permutations,
            p_value: c.p_value,
            p_adjusted: c.p_adjusted,
            correction: "Holm over the two statistics",
        })
        .collect()
}

/// A p value as printed: `p ≤ 0.001` at the permutation test's floor 1/(K + 1), the exact p
/// where there is one.
pub(crate) fn p_text(icrv: &kinanim_coord::Icrv) -> String {
    match icrv.exact_p_value {
        Some(p) => format!("p {p:.3} exact"),
        None => permutation_p_text(icrv.p_value, icrv.permutations),
    }
}

/// A permutation test's p over `permutations` draws: `p ≤ …` at its floor 1/(K + 1).
fn permutation_p_text(p: f64, permutations: usize) -> String {
    let floor = 1.0 / (permutations as f64 + 1.0);
    if p <= floor * (1.0 + 1e-9) {
        format!("p ≤ {}", kinanim_io::fmt_f64((floor * 1e3).ceil() / 1e3))
    } else {
        format!("p {p:.3}")
    }
}

/// Rows of cells as a text table: every column as wide as its widest cell (characters, not
/// bytes), right-aligned but for the columns in `left`, two spaces apart, indented by two.
fn aligned(rows: &[Vec<String>], left: &[usize]) -> String {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let width: Vec<usize> = (0..columns)
        .map(|c| rows.iter().filter_map(|r| r.get(c)).map(|x| x.chars().count()).max().unwrap_or(0))
        .collect();
    let mut s = String::new();
    for r in rows {
        let cells: Vec<String> =
            r.iter()
                .enumerate()
                .map(|(c, x)| {
                    if left.contains(&c) {
                        format!("{x:<w$}", w = width[c])
                    } else {
                        format!("{x:>w$}", w = width[c])
                    }
                })
                .collect();
        s.push_str("  ");
        s.push_str(cells.join("  ").trim_end());
        s.push('\n');
    }
    s
}

/// The per-block table as printed text: the Monte Carlo ICRV with its p, the exact index, ΔV
/// and the three costs.
/// What `kinanim coord` prints: the run in one line, the table per block, the details, and the
/// estimator sensitivity when it was asked for.
pub fn coord_text(c: &Coordination, json: &CoordJson) -> String {
    use kinanim_coord::{HoldX, Variables};
    let o = &c.options;
    let x = match (o.variables, o.hold_x) {
        (Variables::WithX, _) => "release x a fourth variable (--variables …,x)",
        (_, HoldX::Own) => "each throw from its own release x",
        (_, HoldX::Mean) => "release x held at each block's mean (--hold-x mean)",
    };
    let (n, per, k, seed, ucm) = (c.rows.len(), o.per_block, o.permutations, o.seed, &json.ucm_variables);
    let mut out = format!("{n} throws, {per} per block; {x}; ICRV with {k} permutations (seed {seed}); UCM on {ucm}\n");
    out.push_str(&block_table(&c.blocks));
    out.push_str(&details_text(json));
    if let Some(runs) = &json.sensitivity {
        out.push_str("  the same under each release estimator (no bootstrap):\n");
        out.push_str(&sensitivity_text(runs));
    }
    out
}

pub fn block_table(blocks: &[BlockResult]) -> String {
    let mut rows = vec![["block", "trials", "miss SD", "ICRV", "p", "exact ICRV", "ΔV", "T cost", "N cost", "C cost"]
        .map(String::from)
        .to_vec()];
    for b in blocks {
        rows.push(vec![
            b.block.to_string(),
            format!("{}–{}", b.trials.start + 1, b.trials.end),
            format!("{:.3} m", b.miss_sd_m),
            format!("{:.2}", b.icrv.index),
            p_text(&b.icrv),
            format!("{:.2}", b.icrv.exact_index),
            format!("{:.3}", b.ucm.delta_v),
            format!("{:.3} m", b.tnc.t_cost_m),
            format!("{:.3} m", b.tnc.n_cost_m),
            format!("{:.3} m", b.tnc.c_cost_m),
        ]);
    }
    aligned(&rows, &[])
}

/// The bootstrap intervals and the first-versus-last comparison as printed text, below the
/// block table.
pub fn details_text(json: &CoordJson) -> String {
    let range = |ci: Option<[f64; 2]>, digits: usize| match ci {
        Some([lo, hi]) => format!("{lo:.digits$} … {hi:.digits$}"),
        None => "—".to_string(),
    };
    let mut s = String::new();
    if json.bootstrap > 0 && !json.blocks.is_empty() {
        s.push_str(&format!("  95 % bootstrap intervals ({} resamples of each block's throws):\n", json.bootstrap));
        let mut rows = vec![vec!["block".to_string(), "exact ICRV".into(), "ΔV".into()]];
        for b in &json.blocks {
            rows.push(vec![b.block.to_string(), range(b.icrv.ci95, 2), range(b.ucm.delta_v_ci95, 3)]);
        }
        s.push_str(&aligned(&rows, &[]));
    }
    if json.blocks.iter().any(|b| b.tnc.ci95.is_some()) {
        s.push_str("  95 % bootstrap intervals of the costs, metres:\n");
        let mut rows = vec![["block", "T cost", "N cost", "C cost"].map(String::from).to_vec()];
        for b in &json.blocks {
            let c = b.tnc.ci95.as_ref();
            rows.push(vec![
                b.block.to_string(),
                range(c.map(|c| c.t_cost_m), 3),
                range(c.map(|c| c.n_cost_m), 3),
                range(c.map(|c| c.c_cost_m), 3),
            ]);
        }
        s.push_str(&aligned(&rows, &[]));
    }
    for c in &json.comparisons {
        let p = permutation_p_text(c.p_value, c.permutations);
        s.push_str(&format!(
            "  block {} → {}: {} {:+.3} ({p} over {} re-splits of the pooled throws; Holm-adjusted {:.3})\n",
            c.blocks[0], c.blocks[1], c.statistic, c.difference, c.permutations, c.p_adjusted
        ));
    }
    s
}

/// The release estimators a sensitivity table compares.
pub const ESTIMATORS: [(kinanim_ball::release::Method, &str); 3] = [
    (kinanim_ball::release::Method::Paper, "paper"),
    (kinanim_ball::release::Method::Fit, "fit"),
    (kinanim_ball::release::Method::Finger, "finger"),
];

/// A session row from one release state (a throw's variables and its miss at `target`, the
/// state's own flight under 9.81 m/s²); a missing state keeps the row's place with no values.
pub fn row_from_state(
    trial: usize,
    file: String,
    block: usize,
    release_frame: i64,
    state: Option<kinanim_ball::ReleaseState>,
    target: &kinanim_ball::Target,
) -> SessionRow {
    let miss_m = state.and_then(|s| kinanim_ball::outcome(&s, target, kinanim_ball::G_M_PER_S2)).map(|o| o.miss_m);
    row(trial, file, block, release_frame, state, miss_m)
}

/// The session's rows under one estimator (paper, fit or finger), whatever estimator the
/// analyses chose.
pub fn session_rows_by(
    analyses: &[Analysis],
    per_block: usize,
    method: kinanim_ball::release::Method,
    target: &kinanim_ball::Target,
) -> Vec<SessionRow> {
    analyses
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let r = a.release.as_ref();
            let state = r.and_then(|r| match method {
                kinanim_ball::release::Method::Paper => r.paper.map(|p| p.0),
                kinanim_ball::release::Method::Fit => r.fit.map(|f| f.state),
                kinanim_ball::release::Method::Finger => r.finger,
            });
            let frame = r.map_or(0, |r| a.trial.frame_numbers[r.index]);
            row_from_state(k + 1, file_name(&a.path), k / per_block.max(1) + 1, frame, state, target)
        })
        .collect()
}

/// One block's indices in a sensitivity table.
#[derive(Serialize, Clone, Debug)]
pub struct SensitivityBlock {
    pub block: usize,
    pub miss_sd_m: f64,
    pub icrv_exact_index: f64,
    pub delta_v: f64,
    pub t_cost_m: f64,
    pub n_cost_m: f64,
    pub c_cost_m: f64,
}

/// The indices of every analysable block under one estimator (or one noise level).
#[derive(Serialize, Clone, Debug)]
pub struct SensitivityRun {
    /// `paper`, `fit`, `finger`, or `truth` / `fit, N mm` in the noise study.
    pub estimator: String,
    pub blocks: Vec<SensitivityBlock>,
    /// Why this estimator gave no analysis (no ball for `fit`, …), if it gave none.
    pub error: Option<String>,
}

/// The indices per block from `rows` (no bootstrap: the table compares point estimates).
pub fn sensitivity_run(name: &str, rows: &[SessionRow], options: &CoordOptions) -> SensitivityRun {
    let quick = CoordOptions { bootstrap: 0, ci_costs: false, ..*options };
    match coordinate(rows, &quick) {
        Ok((blocks, _)) => SensitivityRun {
            estimator: name.to_string(),
            blocks: blocks
                .iter()
                .map(|b| SensitivityBlock {
                    block: b.block,
                    miss_sd_m: b.miss_sd_m,
                    icrv_exact_index: b.icrv.exact_index,
                    delta_v: b.ucm.delta_v,
                    t_cost_m: b.tnc.t_cost_m,
                    n_cost_m: b.tnc.n_cost_m,
                    c_cost_m: b.tnc.c_cost_m,
                })
                .collect(),
            error: None,
        },
        Err(e) => SensitivityRun { estimator: name.to_string(), blocks: Vec::new(), error: Some(e.to_string()) },
    }
}

/// Each index per block under the paper, fit and finger estimators.
pub fn estimator_sensitivity(analyses: &[Analysis], options: &CoordOptions) -> Vec<SensitivityRun> {
    ESTIMATORS
        .iter()
        .map(|(m, name)| {
            sensitivity_run(name, &session_rows_by(analyses, options.per_block, *m, &options.target), options)
        })
        .collect()
}

/// A sensitivity table as printed text: one line per block and estimator.
pub fn sensitivity_text(runs: &[SensitivityRun]) -> String {
    let mut rows = vec![["block", "estimator", "miss SD", "exact ICRV", "ΔV", "T cost", "N cost", "C cost"]
        .map(String::from)
        .to_vec()];
    let blocks: std::collections::BTreeSet<usize> =
        runs.iter().flat_map(|r| r.blocks.iter().map(|b| b.block)).collect();
    for block in blocks {
        for r in runs {
            if let Some(b) = r.blocks.iter().find(|b| b.block == block) {
                rows.push(vec![
                    block.to_string(),
                    r.estimator.clone(),
                    format!("{:.3} m", b.miss_sd_m),
                    format!("{:.2}", b.icrv_exact_index),
                    format!("{:.3}", b.delta_v),
                    format!("{:.3} m", b.t_cost_m),
                    format!("{:.3} m", b.n_cost_m),
                    format!("{:.3} m", b.c_cost_m),
                ]);
            }
        }
    }
    let mut s = aligned(&rows, &[1]);
    for r in runs {
        if let Some(e) = &r.error {
            s.push_str(&format!("  {}: not analysed: {}\n", r.estimator, crate::printable(e)));
        }
    }
    s
}

/// Synthetic throws analysed in memory (in parallel, in their order), each under its file name
/// (`trial_001.csv` …) as if read from the files `kinanim synth` writes.
pub fn analyze_throws(
    throws: &[kinanim_synth::Throw],
    settings: &crate::analysis::AnalyzeSettings,
) -> Result<Vec<Analysis>, InputError> {
    use rayon::prelude::*;
    throws
        .par_iter()
        .map(|t| crate::analysis::analyze_trial(Path::new(&t.truth.file), t.trial.clone(), settings))
        .collect()
}

/// Digitizing noise levels of the noise study, millimetres.
pub const NOISE_STUDY_MM: [f64; 4] = [0.0, 1.0, 3.0, 5.0];

/// How release-estimation noise attenuates the ICRV: the built-in session (seed `seed`) with
/// its true release variables (`truth`), then digitized at each of [`NOISE_STUDY_MM`] and
/// analysed with the fit and the paper estimators. The throws are the same at every level (the noise has its
/// own random stream); the trials are analysed in memory, not written.
pub fn noise_study(
    seed: u64,
    settings: &crate::analysis::AnalyzeSettings,
    options: &CoordOptions,
) -> Result<Vec<SensitivityRun>, InputError> {
    let mut runs = Vec::new();
    for (k, mm) in NOISE_STUDY_MM.iter().enumerate() {
        let spec = kinanim_synth::SessionSpec { seed, noise_mm: *mm, ..kinanim_synth::SessionSpec::default() };
        let (throws, _) = kinanim_synth::session(&spec);
        if k == 0 {
            let rows: Vec<SessionRow> = throws
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    let tt = &t.truth;
                    let state = kinanim_ball::ReleaseState {
                        position_m: tt.release_position_m,
                        velocity_m_per_s: tt.release_velocity_m_per_s,
                    };
                    row_from_state(
                        i + 1,
                        tt.file.clone(),
                        i / options.per_block.max(1) + 1,
                        tt.release_frame,
                        Some(state),
                        &options.target,
                    )
                })
                .collect();
            runs.push(sensitivity_run("truth", &rows, options));
        }
        let analyses = analyze_throws(&throws, settings)?;
        for (method, name) in [ESTIMATORS[1], ESTIMATORS[0]] {
            let rows = session_rows_by(&analyses, options.per_block, method, &options.target);
            runs.push(sensitivity_run(&format!("{name}, {} mm", kinanim_io::fmt_f64(*mm)), &rows, options));
        }
    }
    Ok(runs)
}

/// The noise study as printed text: one line per run (truth, then each estimator at each noise
/// level) with the exact ICRV per block, and how much of the true (ICRV − 1), summed over the
/// blocks, the run keeps (below 100 %: attenuated toward 1).
pub fn noise_study_text(runs: &[SensitivityRun]) -> String {
    let blocks: std::collections::BTreeSet<usize> =
        runs.iter().flat_map(|r| r.blocks.iter().map(|b| b.block)).collect();
    let icrv =
        |r: &SensitivityRun, block: usize| r.blocks.iter().find(|b| b.block == block).map(|b| b.icrv_exact_index);
    let mut s = format!("  {:<16}", "release");
    for b in &blocks {
        s.push_str(&format!("  block {b:<2}"));
    }
    s.push_str("  (ICRV − 1) kept\n");
    let Some(truth) = runs.first() else { return s };
    for r in runs {
        s.push_str(&format!("  {:<16}", r.estimator));
        let (mut num, mut den) = (0.0, 0.0);
        for &block in &blocks {
            let v = icrv(r, block);
            s.push_str(&v.map_or_else(|| format!("  {:>8}", "—"), |v| format!("  {v:>8.2}")));
            if let (Some(t), Some(v)) = (icrv(truth, block), v) {
                num += v - 1.0;
                den += t - 1.0;
            }
        }
        s.push_str(&format!("  {:>9.0} %\n", 100.0 * num / den));
    }
    s
}
