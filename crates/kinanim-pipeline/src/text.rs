//! The text kinanim prints for a trial.

use crate::analysis::Analysis;

/// What `kinanim analyze` prints for a trial: the file, the chain and plane, segment lengths,
/// angle ranges, the reconstruction, the filter, gaps, the release and outcome.
pub fn summary(a: &Analysis) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let c = &a.chain;
    _ = writeln!(
        out,
        "{}: {} frames at {} Hz, model {}, {} marker{} in file",
        a.path.display(),
        a.trial.n_frames(),
        a.trial.sample_rate_hz,
        c.model(),
        a.file_markers.len(),
        if a.file_markers.len() == 1 { "" } else { "s" }
    );
    let side = c.side().map(|s| format!(" ({} side)", s.name())).unwrap_or_default();
    // The trial's names (unique: RKNE_2 for a repeated RKNE), root first.
    let names: Vec<&str> =
        if c.segments().is_empty() { c.labels() } else { c.names() }.iter().map(String::as_str).collect();
    _ = writeln!(out, "  chain{side}: {}", names.join(" → "));
    let axes = kinanim_kinematics::plane::axes_name(&c.orientation());
    _ = writeln!(out, "  plane {}: {}", axes.as_deref().unwrap_or("oblique"), c.plane_rule());
    for (name, s) in c.segments().iter().zip(&a.summary.segments) {
        let (mean, sd) = s.length_m;
        if mean.is_finite() {
            _ = writeln!(out, "  segment {:<10} {:>8.4} m  (SD {:.4} m)", name, mean, sd);
        } else {
            _ = writeln!(out, "  segment {:<10}  no frame has both markers", name);
        }
    }
    for (name, j) in c.chain().iter().skip(1).zip(&a.summary.joints) {
        let missing = j.missing;
        match (j.flexion_range_rad, j.theta_range_rad) {
            (Some((flo, fhi)), Some((lo, hi))) => {
                _ = writeln!(
                    out,
                    "  joint   {:<10} flexion {:>7.2}° to {:>7.2}°, θ {:>8.2}° to {:>8.2}°  ({} frames missing)",
                    name,
                    flo.to_degrees(),
                    fhi.to_degrees(),
                    lo.to_degrees(),
                    hi.to_degrees(),
                    missing
                )
            }
            _ => _ = writeln!(out, "  joint   {:<10} no frame has the angle", name),
        }
    }
    if !c.segments().is_empty() {
        let worst = a.summary.reconstruction_rms_m.iter().copied().filter(|e| e.is_finite()).fold(0.0, f64::max);
        _ = writeln!(out, "  reconstruction with mean segment lengths: worst marker RMS {:.4} mm", worst * 1e3);
    }
    let cut: Vec<f64> = a.cleaning.cutoffs.iter().flat_map(|c| c.cutoff_hz.iter().flatten().copied()).collect();
    let (lo, hi) = cut.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &c| (l.min(c), h.max(c)));
    if let Some(conv) = a.cleaning.convention {
        _ = writeln!(out, "  filter: {} convention, cutoffs {:.2}–{:.2} Hz", conv.name(), lo, hi);
    } else if a.cutoff == kinanim_signal::trial::Cutoff::Gcv && !cut.is_empty() {
        _ = writeln!(
            out,
            "  filter: GCV quintic spline, λ per coordinate by generalized cross-validation (gain ½ at {:.2}–{:.2} Hz)",
            lo, hi
        );
    }
    // Gaps of the chain's markers and the ball (the JSON lists every marker's).
    let in_chain = |m: &str| names.contains(&m) || kinanim_kinematics::model::normalize_name(m) == "ball";
    let filled = a.cleaning.filled_gaps.iter().filter(|g| in_chain(&g.marker)).count();
    let unfilled = a.cleaning.unfilled_gaps.iter().filter(|g| in_chain(&g.marker)).count();
    if filled + unfilled > 0 {
        _ = writeln!(out, "  gaps in the chain: {filled} filled, {unfilled} left missing");
    }
    if let Some(r) = &a.release {
        _ = writeln!(
            out,
            "  release: frame {} (from {}), {}: {:.3} m/s at {:.2}°, height {:.3} m, x {:.3} m",
            a.trial.frame_numbers[r.index],
            r.detection.name(),
            r.method.name(),
            r.state.speed_m_per_s(),
            r.state.angle_rad().to_degrees(),
            r.state.position_m[1],
            r.state.position_m[0]
        );
        if let Some(o) = r.outcome {
            _ = writeln!(out, "  outcome: miss {:+.3} m after {:.3} s of flight", o.miss_m, o.flight_time_s);
        }
        if let Some(g) = &r.gravity {
            _ = writeln!(out, "  gravity check: the tracked flight implies g = {:.2} m/s²", g.g_fit_m_per_s2);
        }
    }
    out
}
