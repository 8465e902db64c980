//! The body's proportions a drawing or a mesh needs.

/// The proximal and distal radius of a segment's capsule, metres: by the segment's name (arm,
/// leg and trunk segments), else a limb's; at most 0.3 of the length.
pub fn capsule_radii(segment: Option<&str>, length: f64) -> (f64, f64) {
    // Body proportions of an adult of about 1.7 m (segment girths after Winter's and de Leva's
    // tables, rounded): a thigh is thicker than a shank whatever their lengths.
    let name = segment.map(kinanim_kinematics::model::normalize_name).unwrap_or_default();
    let (r0, r1): (f64, f64) = match name.as_str() {
        "trunk" | "torso" | "thorax" | "pelvis" | "ribhip" => (0.07, 0.06),
        "upperarm" | "arm" | "humerus" => (0.045, 0.035),
        "forearm" | "lowerarm" => (0.035, 0.028),
        "hand" => (0.028, 0.015),
        "thigh" | "upperleg" | "femur" => (0.075, 0.05),
        "shank" | "leg" | "lowerleg" | "shin" | "calf" | "tibia" => (0.05, 0.035),
        "foot" => (0.035, 0.022),
        "neck" => (0.05, 0.05),
        "head" => (0.09, 0.08),
        // Unknown segments: one limb-like girth, not a share of the length.
        _ => (0.04, 0.032),
    };
    let cap = 0.3 * length;
    (r0.min(cap), r1.min(cap))
}
