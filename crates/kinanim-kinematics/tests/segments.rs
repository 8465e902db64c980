//! Joint angles from marker clusters against analytic truth: two segments whose frames are
//! built from known rotations (elementary rotations written here, not kinanim's), their
//! markers placed in those frames; every one of the 12 sequences gives back the angles the
//! distal frame was turned by, to rounding.

use std::path::Path;

use kinanim_core::{LengthUnit, Marker, Trial};
use kinanim_kinematics::euler::Sequence;
use kinanim_kinematics::segments::{joint_angles, Segments};

type M = [[f64; 3]; 3];

fn about(axis: usize, t: f64) -> M {
    let (s, c) = t.sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

fn mul(a: M, b: M) -> M {
    std::array::from_fn(|r| std::array::from_fn(|c| (0..3).map(|k| a[r][k] * b[k][c]).sum()))
}

fn apply(r: M, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|k| r[i][k] * v[k]).sum())
}

fn at(o: [f64; 3], r: M, local: [f64; 3]) -> [f64; 3] {
    let d = apply(r, local);
    [o[0] + d[0], o[1] + d[1], o[2] + d[2]]
}

/// Every frame of `got` present and equal to `truth`'s within rounding (positions built and
/// subtracted in double precision).
#[track_caller]
fn assert_frames(got: &[Option<M>], truth: &[M], what: &str) {
    assert_eq!(got.len(), truth.len(), "{what}");
    for (got, want) in got.iter().zip(truth) {
        let got = got.unwrap_or_else(|| panic!("{what}: a frame is missing"));
        for (g, w) in got.iter().flatten().zip(want.iter().flatten()) {
            assert!((g - w).abs() < 1e-12, "{what}: {got:?} against {want:?}");
        }
    }
}

const SPEC: &str = r#"
[[segment]]
name = "upper_arm"
origin = "elbow_o"
axis = "y"
toward = "elbow_y"
plane_axis = "x"
plane = "elbow_p"

[[segment]]
name = "forearm"
origin = "wrist_o"
axis = "y"
toward = "wrist_y"
plane_axis = "z"
plane = "wrist_p"

[[joint]]
name = "elbow"
proximal = "upper_arm"
distal = "forearm"
sequence = "SEQ"
"#;

#[test]
fn every_sequence_gives_back_the_turn_between_two_clusters() {
    for name in Sequence::ALL {
        let seq: Sequence = name.parse().unwrap();
        let [i, j, k] = seq.axes();
        let n = 50;
        let mut tracks = vec![Vec::new(); 6];
        let mut truth = vec![[0.0; 3]; n];
        for (f, t) in truth.iter_mut().enumerate() {
            let s = f as f64 / n as f64;
            // The upper arm's frame: any rotation, changing.
            let rp = mul(mul(about(2, 0.3 + 0.5 * s), about(0, -0.4 * s)), about(1, 1.1 - s));
            // The elbow's turn in the sequence, the middle angle well inside its range.
            *t = [0.5 * (3.0 * s).sin(), 0.5 + 0.4 * s, -0.6 + 0.9 * s];
            let rd = mul(rp, mul(mul(about(i, t[0]), about(j, t[1])), about(k, t[2])));
            let (op, od) = ([0.1, 1.0 + 0.2 * s, 0.3], [0.35 + 0.1 * s, 0.9, 0.25]);
            // Markers in each frame: along its named axis, and in its plane on the plane
            // axis's positive side.
            tracks[0].push(op);
            tracks[1].push(at(op, rp, [0.0, 0.28, 0.0]));
            tracks[2].push(at(op, rp, [0.06, 0.1, 0.0]));
            tracks[3].push(od);
            tracks[4].push(at(od, rd, [0.0, 0.25, 0.0]));
            tracks[5].push(at(od, rd, [0.0, -0.05, 0.04]));
        }
        let names = ["elbow_o", "elbow_y", "elbow_p", "wrist_o", "wrist_y", "wrist_p"];
        let markers = names.iter().zip(tracks).map(|(nm, p)| Marker::from_raw(*nm, *nm, p)).collect();
        let trial = Trial::new(3, 100.0, (0..n as i64).collect(), 0.0, markers, LengthUnit::Metre).unwrap();
        let spec = Segments::parse(Path::new("segments.toml"), &SPEC.replace("SEQ", name)).unwrap();
        let angles = joint_angles(&trial, &spec).unwrap();
        assert_eq!(angles.len(), 1);
        for (f, want) in truth.iter().enumerate() {
            for a in 0..3 {
                let got = angles[0].rad[a][f];
                // Rotations composed and decomposed in double precision: rounding only.
                assert!((got - want[a]).abs() < 1e-12, "{name} frame {f} angle {a}: {got} against {}", want[a]);
            }
            assert!(!angles[0].near_lock[f], "{name}");
        }
    }
}

#[test]
fn bad_segment_files_say_what_is_wrong() {
    let p = Path::new("s.toml");
    let base = SPEC.replace("SEQ", "ZXY");
    assert!(Segments::parse(p, &base).is_ok());
    for (bad, needle) in [
        (base.replace("sequence = \"ZXY\"", "sequence = \"ZZY\""), "neighbours"),
        (base.replace("distal = \"forearm\"", "distal = \"hand\""), "no segment \"hand\""),
        (base.replacen("plane_axis = \"x\"", "plane_axis = \"y\"", 1), "must differ"),
        (base.replacen("axis = \"y\"", "axis = \"w\"", 1), "x, y or z"),
        ("".to_string(), "segment"),
    ] {
        let e = Segments::parse(p, &bad).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
    }
}

/// A point as the mean of markers, the ISB's way to a joint centre: a humerus frame with its y
/// from the epicondyles' midpoint to the shoulder's centre and z toward the lateral
/// epicondyle (the plane of the three), equal to the frame the markers were placed in.
#[test]
fn a_joint_centre_between_two_markers_defines_a_frame() {
    let spec = r#"
[[point]]
name = "elbow_centre"
mean = ["EL", "EM"]

[[segment]]
name = "humerus"
origin = "elbow_centre"
axis = "y"
toward = "GH"
plane_axis = "z"
plane = "EL"
"#;
    let spec = Segments::parse(Path::new("isb.toml"), spec).unwrap();
    let n = 20;
    let mut tracks = vec![Vec::new(); 3];
    let mut truth = Vec::new();
    for f in 0..n {
        let s = f as f64 / n as f64;
        let r = mul(mul(about(1, 0.9 * s), about(0, 0.3 - 0.5 * s)), about(2, 0.2 + s));
        let centre = [0.1, 1.1 + 0.1 * s, 0.2];
        // The epicondyles 3.5 cm either side of the centre along z, their midpoint exactly it.
        tracks[0].push(at(centre, r, [0.0, 0.0, 0.035]));
        tracks[1].push(at(centre, r, [0.0, 0.0, -0.035]));
        tracks[2].push(at(centre, r, [0.0, 0.29, 0.0]));
        truth.push(r);
    }
    let markers = ["EL", "EM", "GH"].iter().zip(tracks).map(|(nm, p)| Marker::from_raw(*nm, *nm, p)).collect();
    let trial = Trial::new(3, 100.0, (0..n as i64).collect(), 0.0, markers, LengthUnit::Metre).unwrap();
    assert_frames(&kinanim_kinematics::segments::frames(&trial, &spec, &spec.segments[0]).unwrap(), &truth, "humerus");
    let bad = "[[point]]\nname = \"c\"\nmean = []\n[[segment]]\nname = \"s\"\norigin = \"a\"\naxis = \"y\"\ntoward = \"b\"\nplane_axis = \"x\"\nplane = \"c\"\n";
    assert!(Segments::parse(Path::new("b.toml"), bad).unwrap_err().to_string().contains("mean of which"));
}

/// A marker and a joint axis instead of three markers: a forearm's frame from its long axis
/// and the line through two epicondyle-like markers (set off along the long axis too, so only
/// the line's part square to it can give the frame's z), and a hinge's distal frame from the
/// proximal segment's z axis; both equal the frames the markers were placed in, and the hinge
/// turns about z only.
#[test]
fn a_joint_axis_through_two_markers_or_a_segments_axis_defines_a_frame() {
    let spec = r#"
[[segment]]
name = "upper_arm"
origin = "uo"
axis = "y"
toward = "uy"
plane_axis = "x"
plane = "up"

[[segment]]
name = "forearm"
origin = "fo"
axis = "y"
toward = "fy"
plane_axis = "z"
along = ["EM", "EL"]

[[segment]]
name = "hinged"
origin = "fo"
axis = "y"
toward = "fy"
plane_axis = "z"
along_axis = "upper_arm.z"

[[joint]]
name = "elbow"
proximal = "upper_arm"
distal = "hinged"
sequence = "ZXY"
"#;
    let spec = Segments::parse(Path::new("axes.toml"), spec).unwrap();
    let n = 24;
    let names = ["uo", "uy", "up", "fo", "fy", "EM", "EL"];
    let mut tracks = vec![Vec::new(); names.len()];
    let (mut forearm, mut flexion) = (Vec::new(), Vec::new());
    for f in 0..n {
        let s = f as f64 / n as f64;
        let ru = mul(mul(about(2, 0.4 * s - 0.2), about(0, 0.3 + 0.2 * s)), about(1, 0.5 - s));
        // A hinge: the forearm turned about the upper arm's z only.
        let flex = 0.2 + 2.1 * s;
        let rf = mul(ru, about(2, flex));
        let elbow = [0.05 * s, 1.0 - 0.1 * s, 0.3];
        tracks[0].push(elbow);
        tracks[1].push(at(elbow, ru, [0.0, 0.3, 0.0]));
        tracks[2].push(at(elbow, ru, [0.04, 0.1, 0.0]));
        tracks[3].push(elbow);
        tracks[4].push(at(elbow, rf, [0.0, 0.26, 0.0]));
        // The epicondyles: 3 and 4 cm either side along z, and off along y by 2 and −1 cm.
        tracks[5].push(at(elbow, rf, [0.0, 0.02, -0.03]));
        tracks[6].push(at(elbow, rf, [0.0, -0.01, 0.04]));
        forearm.push(rf);
        flexion.push(flex);
    }
    let markers = names.iter().zip(tracks).map(|(nm, p)| Marker::from_raw(*nm, *nm, p)).collect();
    let trial = Trial::new(3, 100.0, (0..n as i64).collect(), 0.0, markers, LengthUnit::Metre).unwrap();
    for g in [&spec.segments[1], &spec.segments[2]] {
        assert_frames(&kinanim_kinematics::segments::frames(&trial, &spec, g).unwrap(), &forearm, &g.name);
    }
    let elbow = &joint_angles(&trial, &spec).unwrap()[0];
    for (i, flex) in flexion.iter().enumerate() {
        assert!((elbow.rad[0][i] - flex).abs() < 1e-12, "frame {i}: {} against {flex}", elbow.rad[0][i]);
        assert!(elbow.rad[1][i].abs() < 1e-12 && elbow.rad[2][i].abs() < 1e-12, "frame {i}: not a hinge");
    }
    // Exactly one of plane, along, along_axis; along_axis names a segment's axis.
    let head = "[[segment]]\nname = \"s\"\norigin = \"a\"\naxis = \"y\"\ntoward = \"b\"\nplane_axis = \"x\"\n";
    for (extra, says) in [
        ("plane = \"c\"\nalong = [\"c\", \"d\"]\n", "give one of"),
        ("", "give one of"),
        ("along_axis = \"t.z\"\n", "give one of"),
        ("along_axis = \"s.z\"\n", "not itself"),
        ("along = [\"c\", \"c\"]\n", "two markers"),
    ] {
        let e = Segments::parse(Path::new("b.toml"), &format!("{head}{extra}")).unwrap_err().to_string();
        assert!(e.contains(says), "{extra}: {e}");
    }
}
