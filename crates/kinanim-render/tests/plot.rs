//! The plots: SVG that parses and holds the expected series, PNG of the requested size with
//! something drawn on it.

mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

use kinanim_render::plot::{learning_curve, release_scatter, segment_lengths, theta_plot, theta_plots, Plot};
use kinanim_render::SessionView;

fn session() -> &'static SessionView {
    static S: OnceLock<SessionView> = OnceLock::new();
    S.get_or_init(|| common::session_view(150, 3.0))
}

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plots");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Parses the SVG, checks every number in it is finite, and returns the series' names with
/// their number of circles.
fn series_of(svg: &str) -> Vec<(String, usize)> {
    let doc = roxmltree::Document::parse(svg).expect("well-formed SVG");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    for w in ["NaN", "inf"] {
        assert!(!svg.contains(w), "SVG holds {w}");
    }
    for n in doc.descendants().filter(|n| n.is_element()) {
        for a in n.attributes() {
            if ["x", "y", "cx", "cy", "r", "width", "height", "stroke-width"].contains(&a.name()) {
                let v: f64 = a.value().parse().unwrap_or_else(|_| panic!("{}={:?}", a.name(), a.value()));
                assert!(v.is_finite());
            }
        }
    }
    doc.descendants()
        .filter(|n| n.attribute("class") == Some("series"))
        .map(|n| {
            let circles = n.descendants().filter(|c| c.tag_name().name() == "circle").count();
            (n.attribute("data-name").unwrap_or("").to_string(), circles)
        })
        .collect()
}

/// Decodes the PNG, checks its size and that it is not blank; saves both forms.
fn check_png(plot: &Plot, name: &str, width: u32, height: u32) {
    let png = plot.to_png(width, height);
    std::fs::write(out_dir().join(format!("{name}.png")), &png).unwrap();
    std::fs::write(out_dir().join(format!("{name}.svg")), plot.to_svg()).unwrap();
    let pm = tiny_skia::Pixmap::decode_png(&png).unwrap();
    assert_eq!((pm.width(), pm.height()), (width, height));
    let px = pm.pixels();
    let white = px.iter().filter(|p| p.red() == 255 && p.green() == 255 && p.blue() == 255).count();
    let dark = px.iter().filter(|p| (p.red() as u32 + p.green() as u32 + p.blue() as u32) < 200).count();
    let colourful = px.iter().filter(|p| p.red().abs_diff(p.blue()) > 60 || p.green().abs_diff(p.blue()) > 60).count();
    assert!(white > px.len() / 3, "a white background");
    assert!(dark > 500, "text and axes are drawn ({dark} dark pixels)");
    assert!(colourful > 300, "coloured data are drawn ({colourful} pixels)");
}

#[test]
fn theta_plot_has_a_series_per_block() {
    let s = session();
    let joint = s.trials[0].joint_names[1].clone();
    let p = theta_plot(s, &joint).unwrap();
    let series = series_of(&p.to_svg());
    assert_eq!(series.len(), 5, "{series:?}");
    for (b, (name, _)) in series.iter().enumerate() {
        assert!(name.starts_with(&format!("block {}", b + 1)), "{name}");
    }
    assert!(p.x_label.contains("(s)") && p.y_label.contains("(°)"));
    check_png(&p, "theta", 800, 500);
    assert_eq!(theta_plots(s).len(), s.trials[0].joint_names.len());
    assert!(theta_plot(s, "no such joint").is_none());
}

#[test]
fn release_scatter_has_every_throw() {
    let s = session();
    let p = release_scatter(s);
    let svg = p.to_svg();
    let series = series_of(&svg);
    assert_eq!(series.len(), 1);
    assert_eq!(series[0].1, 150, "one point per throw");
    assert!(svg.contains("miss (m)"), "the colour bar's label");
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(doc.descendants().any(|n| n.attribute("class") == Some("colorbar")));
    check_png(&p, "release_scatter", 800, 500);
}

#[test]
fn learning_curve_has_trials_and_block_means() {
    let s = session();
    let p = learning_curve(s);
    let series = series_of(&p.to_svg());
    let names: Vec<&str> = series.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(names, ["trials", "block mean", "block mean |miss|"]);
    assert_eq!(series[0].1, 150);
    assert_eq!(series[1].1, 5, "one mean per block");
    assert!(p.h_lines.contains(&0.0), "the zero line");
    check_png(&p, "learning_curve", 800, 500);
    // Learning: the last block misses less than the first.
    let kinanim_render::plot::SeriesKind::Line { points, .. } = &p.series[2].kind else { panic!() };
    assert!(points[4][1] < points[0][1], "{points:?}");
}

#[test]
fn segment_lengths_has_each_segment() {
    let s = session();
    let p = segment_lengths(s);
    let series = series_of(&p.to_svg());
    let names: Vec<&str> = series.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(names, s.trials[0].segment_names.iter().map(|n| n.as_str()).collect::<Vec<_>>());
    assert!(p.y_label.contains("(m)"));
    check_png(&p, "segment_lengths", 800, 500);
}

#[test]
fn png_at_other_sizes() {
    let s = session();
    let p = learning_curve(s);
    check_png(&p, "learning_curve_1600x1000", 1600, 1000);
    let small = p.to_png(400, 250);
    let pm = tiny_skia::Pixmap::decode_png(&small).unwrap();
    assert_eq!((pm.width(), pm.height()), (400, 250));
    assert!(series_of(&p.to_svg_sized(1200, 700)).len() == 3);
}

#[test]
fn plots_of_a_session_with_gaps() {
    // Missing angles and a throw that never reaches the target still give finite SVG.
    let mut s = common::session_view(6, 0.0);
    for v in s.trials[0].theta_deg[0].iter_mut().step_by(3) {
        *v = f64::NAN;
    }
    if let Some(r) = s.trials[1].release.as_mut() {
        r.miss_m = f64::NAN;
    }
    s.trials[2].release = None;
    let joint = s.trials[0].joint_names[0].clone();
    for p in [theta_plot(&s, &joint).unwrap(), release_scatter(&s), learning_curve(&s), segment_lengths(&s)] {
        series_of(&p.to_svg());
        assert!(!p.to_png(320, 200).is_empty());
    }
    assert_eq!(series_of(&release_scatter(&s).to_svg())[0].1, 5);
}
