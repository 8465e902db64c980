//! `kinanim coord`: coordination of release variables across throws, per practice block.

use std::path::Path;

use anyhow::Result;
use kinanim_coord::{BlockResult, CoordOptions, Throw};
use serde::Serialize;

use crate::analysis::{Analysis, InputError};

/// One row of the per-session table.
#[derive(Serialize)]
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
}

/// The per-session table: release variables, miss and block of every trial.
pub fn session_rows(analyses: &[Analysis], per_block: usize) -> Result<Vec<SessionRow>, InputError> {
    analyses
        .iter()
        .enumerate()
        .map(|(k, a)| {
            // A trial without a release keeps its place (its block then says why it could not
            // be analysed); the other blocks go on.
            let Some(r) = a.release.as_ref() else {
                return Ok(SessionRow {
                    trial: k + 1,
                    file: file_name(&a.path),
                    block: k / per_block.max(1) + 1,
                    release_frame: 0,
                    speed_m_per_s: f64::NAN,
                    angle_deg: f64::NAN,
                    height_m: f64::NAN,
                    x_m: f64::NAN,
                    miss_m: None,
                });
            };
            Ok(SessionRow {
                trial: k + 1,
                file: file_name(&a.path),
                block: k / per_block.max(1) + 1,
                release_frame: a.trial.frame_numbers[r.index],
                speed_m_per_s: r.state.speed_m_per_s(),
                angle_deg: r.state.angle_rad().to_degrees(),
                height_m: r.state.position_m[1],
                x_m: r.state.position_m[0],
                miss_m: r.outcome.map(|o| o.miss_m),
            })
        })
        .collect()
}

fn file_name(p: &Path) -> String {
    p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string()
}

pub fn session_csv(rows: &[SessionRow]) -> String {
    let f = kinanim_io::fmt_f64;
    let mut s =
        String::from("# kinanim session\ntrial,file,block,release_frame,speed_m_per_s,angle_deg,height_m,x_m,miss_m\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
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
    /// The permuted (execution) variables, and how the release x enters the result function.
    pub variables: [&'static str; 3],
    pub hold_x: &'static str,
    pub bootstrap: usize,
    pub blocks: Vec<BlockJson>,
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
    /// ΔV's Fisher z-transform over its bounds [−3, 1.5]: ½·ln((3 + ΔV)/(1.5 − ΔV)).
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
    UcmUnitsJson { v_ucm: u.v_ucm, v_ort: u.v_ort, delta_v: u.delta_v, delta_v_z: kinanim_coord::delta_v_z(u.delta_v) }
}

/// A block that could not be analysed, and why.
#[derive(Serialize, Clone, Debug)]
pub struct SkippedBlock {
    pub block: usize,
    pub first_trial: usize,
    pub last_trial: usize,
    pub reason: String,
}

/// Runs the block analyses on the table's trials: the blocks that could be analysed, and the
/// ones that could not with their reasons. An error only when no block could be.
pub fn coordinate(rows: &[SessionRow], options: &CoordOptions) -> Result<(Vec<BlockResult>, Vec<SkippedBlock>)> {
    let throws: Vec<Throw> = rows
        .iter()
        .map(|r| Throw {
            speed_m_per_s: r.speed_m_per_s,
            angle_rad: r.angle_deg.to_radians(),
            height_m: r.height_m,
            x_m: r.x_m,
            miss_m: r.miss_m.unwrap_or(f64::NAN),
        })
        .collect();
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
        anyhow::bail!(InputError::Usage {
            path: "coordination".into(),
            message: format!("no block could be analysed ({why})")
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
            "standardized (each divided by its SD in the block)"
        } else {
            "raw units (m/s, rad, m)"
        },
        model: "ballistic miss of (speed, angle, height) with release x fixed at the block's mean",
        variables: ["speed", "angle", "height"],
        hold_x: "mean",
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
                    t_shift: serde_json::json!({
                        "speed_m_per_s": b.tnc.best_shift[0],
                        "angle_deg": b.tnc.best_shift[1].to_degrees(),
                        "height_m": b.tnc.best_shift[2],
                    }),
                    t_shift_sd: serde_json::json!({
                        "speed": b.tnc.best_shift_sd[0],
                        "angle": b.tnc.best_shift_sd[1],
                        "height": b.tnc.best_shift_sd[2],
                    }),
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
                        delta_v_z: kinanim_coord::delta_v_z(b.ucm.delta_v),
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
    }
}

/// The first analysed block against the last.
fn comparisons(rows: &[SessionRow], blocks: &[BlockResult], options: &CoordOptions) -> Vec<ComparisonJson> {
    let (Some(first), Some(last)) = (blocks.first(), blocks.last()) else { return Vec::new() };
    if first.block == last.block {
        return Vec::new();
    }
    let throws = |b: &BlockResult| -> Vec<Throw> {
        rows[b.trials.clone()]
            .iter()
            .map(|r| Throw {
                speed_m_per_s: r.speed_m_per_s,
                angle_rad: r.angle_deg.to_radians(),
                height_m: r.height_m,
                x_m: r.x_m,
                miss_m: r.miss_m.unwrap_or(f64::NAN),
            })
            .collect()
    };
    let (a, b) = (throws(first), throws(last));
    kinanim_coord::compare_blocks((first.block, &a), (last.block, &b), options, options.bootstrap.max(100))
        .unwrap_or_default()
        .into_iter()
        .map(|c| ComparisonJson {
            blocks: c.blocks,
            statistic: c.statistic,
            difference: c.difference,
            p_value: c.p_value,
            p_adjusted: c.p_adjusted,
            correction: "Holm over the two statistics",
        })
        .collect()
}

/// A p value as printed: `p ≤ 0.001` at the permutation test's floor 1/(K + 1), the exact p
/// where there is one.
fn p_text(icrv: &kinanim_coord::Icrv) -> String {
    if let Some(p) = icrv.exact_p_value {
        return format!("p {p:.3} exact");
    }
    let floor = 1.0 / (icrv.permutations as f64 + 1.0);
    if icrv.p_value <= floor * (1.0 + 1e-9) {
        format!("p ≤ {}", kinanim_io::fmt_f64((floor * 1e3).ceil() / 1e3))
    } else {
        format!("p {:.3}", icrv.p_value)
    }
}

/// The per-block table as printed text.
pub fn block_table(blocks: &[BlockResult]) -> String {
    let mut s = String::from("  block  trials   miss SD    ICRV (p)          ΔV      T cost   N cost   C cost\n");
    for b in blocks {
        s.push_str(&format!(
            "  {:>5}  {:>3}–{:<3} {:>7.3} m  {:>6.2} ({:<9})  {:>6.3}  {:>6.3} m {:>6.3} m {:>6.3} m\n",
            b.block,
            b.trials.start + 1,
            b.trials.end,
            b.miss_sd_m,
            b.icrv.index,
            p_text(&b.icrv),
            b.ucm.delta_v,
            b.tnc.t_cost_m,
            b.tnc.n_cost_m,
            b.tnc.c_cost_m
        ));
    }
    s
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
        s.push_str(&format!(
            "  95 % bootstrap intervals ({} resamples of each block's throws):\n  block   exact ICRV        ΔV\n",
            json.bootstrap
        ));
        for b in &json.blocks {
            s.push_str(&format!(
                "  {:>5}   {:<16}  {}\n",
                b.block,
                range(b.icrv.ci95, 2),
                range(b.ucm.delta_v_ci95, 3)
            ));
        }
    }
    if json.blocks.iter().any(|b| b.tnc.ci95.is_some()) {
        s.push_str("  block   T cost            N cost            C cost  (95 % bootstrap, m)\n");
        for b in &json.blocks {
            let c = b.tnc.ci95.as_ref();
            s.push_str(&format!(
                "  {:>5}   {:<16}  {:<16}  {}\n",
                b.block,
                range(c.map(|c| c.t_cost_m), 3),
                range(c.map(|c| c.n_cost_m), 3),
                range(c.map(|c| c.c_cost_m), 3)
            ));
        }
    }
    for c in &json.comparisons {
        s.push_str(&format!(
            "  block {} → {}: {} {:+.3} (permutation p {:.3}, Holm {:.3})\n",
            c.blocks[0], c.blocks[1], c.statistic, c.difference, c.p_value, c.p_adjusted
        ));
    }
    s
}
