//! What is drawn of a session: its view for rendering and the report, and the coordination
//! section's plots and table.

use kinanim_render::plot::{Plot, Series, SeriesKind};
use kinanim_render::SessionView;

use crate::analysis::{session_target, Analysis, InputError};

/// The session view of analysed trials, trial k in block `k / per_block + 1`.
pub fn session_view(analyses: &[Analysis], per_block: usize) -> Result<SessionView, InputError> {
    let mut trials =
        analyses.iter().enumerate().map(|(k, a)| a.view(k / per_block.max(1) + 1)).collect::<Result<Vec<_>, _>>()?;
    // Trials are labelled as their outputs are named: `d1/trial` and `d2/trial`, not "trial" twice.
    let paths: Vec<std::path::PathBuf> = analyses.iter().map(|a| a.path.clone()).collect();
    for (t, name) in trials.iter_mut().zip(crate::inputs::output_names(&paths)) {
        t.character.name = name.to_string_lossy().replace('\\', "/");
    }
    let target = session_target(analyses);
    let plane = analyses.first().map(|a| a.plane_words()).unwrap_or_default();
    Ok(SessionView { trials, target, plane })
}

/// Plots of each coordination index per block.
pub fn coord_plots(blocks: &[kinanim_coord::BlockResult]) -> Vec<(String, Plot)> {
    let line = |name: &str, color: [u8; 3], pts: Vec<[f64; 2]>, dashed: bool| Series {
        name: name.into(),
        color,
        kind: SeriesKind::Line { points: pts, band: vec![], dashed, dots: true },
        in_legend: true,
    };
    let per = |f: &dyn Fn(&kinanim_coord::BlockResult) -> f64| -> Vec<[f64; 2]> {
        blocks.iter().map(|b| [b.block as f64, f(b)]).collect()
    };
    let base = |title: &str, y: &str| Plot {
        title: title.into(),
        subtitle: String::new(),
        x_label: "practice block".into(),
        y_label: y.into(),
        series: vec![],
        h_lines: vec![],
        v_lines: vec![],
        color_bar: None,
    };
    let mut icrv = base("ICRV per block (covariation by randomization)", "ICRV (surrogate / actual variance)");
    icrv.subtitle = "> 1: release variables covary so that their errors compensate".into();
    icrv.series.push(line("ICRV", [0x1f, 0x77, 0xb4], per(&|b| b.icrv.index), false));
    icrv.h_lines.push(1.0);
    let mut ucm = base("UCM per block", "ΔV = (V_UCM − V_ORT) / V_TOT");
    let standardized = blocks.first().is_none_or(|b| b.ucm.standardized);
    ucm.subtitle = if standardized {
        "standardized variables, per degree of freedom".into()
    } else {
        "raw units (m/s, rad, m), per degree of freedom".into()
    };
    ucm.series.push(line("ΔV", [0x2c, 0xa0, 0x2c], per(&|b| b.ucm.delta_v), false));
    ucm.h_lines.push(0.0);
    let mut tnc = base("TNC costs per block", "cost (m of mean |miss|)");
    tnc.series.push(line("T (tolerance)", [0x94, 0x67, 0xbd], per(&|b| b.tnc.t_cost_m), false));
    tnc.series.push(line("N (noise)", [0x8c, 0x56, 0x4b], per(&|b| b.tnc.n_cost_m), false));
    tnc.series.push(line("C (covariation)", [0xd6, 0x27, 0x28], per(&|b| b.tnc.c_cost_m), false));
    tnc.series.push(line("miss SD", [0x7f, 0x7f, 0x7f], per(&|b| b.miss_sd_m), true));
    tnc.h_lines.push(0.0);
    vec![("coord_icrv".into(), icrv), ("coord_ucm".into(), ucm), ("coord_tnc".into(), tnc)]
}

/// The coordination section of the report: the per-block table and the index plots.
pub fn coord_section(blocks: &[kinanim_coord::BlockResult], plots: &[(String, Plot)]) -> (String, String) {
    let mut html = String::from(
        "<p>Per practice block: ICRV (mean surrogate variance of the miss after permuting each release variable independently, over the actual variance; &gt; 1 means compensating covariation; the exact index over every shuffle with its seeded bootstrap 95&nbsp;% interval), TNC costs (Müller &amp; Sternad 2004) and UCM ΔV (Scholz &amp; Schöner 1999) with its interval. Each throw from its own release x.</p>\n<table class=\"coord\"><thead><tr><th>block</th><th>trials</th><th>miss SD (m)</th><th>ICRV</th><th>p</th><th>exact ICRV [95 % CI]</th><th>ΔV [95 % CI]</th><th>T (m)</th><th>N (m)</th><th>C (m)</th></tr></thead><tbody>\n",
    );
    let ci = |c: Option<[f64; 2]>, d: usize| c.map_or(String::new(), |[lo, hi]| format!(" [{lo:.d$}, {hi:.d$}]"));
    for b in blocks {
        html.push_str(&format!(
            "<tr><td>{}</td><td>{}–{}</td><td>{:.3}</td><td>{:.2}</td><td>{}</td><td>{:.2}{}</td><td>{:.3}{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td></tr>\n",
            b.block,
            b.trials.start + 1,
            b.trials.end,
            b.miss_sd_m,
            b.icrv.index,
            crate::session::p_text(&b.icrv).trim_start_matches("p ").replace('≤', "&le;"),
            b.icrv.exact_index,
            ci(b.icrv_ci95, 2),
            b.ucm.delta_v,
            ci(b.delta_v_ci95, 3),
            b.tnc.t_cost_m,
            b.tnc.n_cost_m,
            b.tnc.c_cost_m
        ));
    }
    html.push_str("</tbody></table>\n<div class=\"coord-plots\">\n");
    for (_, p) in plots {
        html.push_str(&p.to_svg_sized(560, 350));
        html.push('\n');
    }
    html.push_str("</div>\n");
    ("Coordination across throws".into(), html)
}

/// The report's coordination section for analysed trials in blocks of `per_block`, when they
/// allow one (a target, a release each, blocks of at least 3), and what to warn about: blocks
/// not analysed, or why there is no section.
pub fn coordination_section(
    analyses: &[Analysis],
    per_block: usize,
    permutations: usize,
) -> (Option<(String, String)>, Vec<String>) {
    // A session of throws at a target only: `coord`'s steps and warnings.
    if per_block < 3 || session_target(analyses).is_none() {
        return (None, Vec::new());
    }
    let options = kinanim_coord::CoordOptions { per_block, permutations, ..kinanim_coord::CoordOptions::default() };
    match crate::session::coordination(analyses, options) {
        Ok(c) => {
            let warnings = crate::session::coordination_warnings(&c.skipped, per_block)
                .into_iter()
                .map(|w| format!("coordination: {w}"))
                .collect();
            (Some(coord_section(&c.blocks, &coord_plots(&c.blocks))), warnings)
        }
        Err(e) => (None, vec![format!("no coordination section: {e}")]),
    }
}
