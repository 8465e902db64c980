mod common;

#[test]
fn forward_kinematics_rebuilds_the_noiseless_markers() {
    let (c, _) = common::noiseless_character(3);
    let fk = common::forward_kinematics(&c);
    for (i, frame) in fk.iter().enumerate() {
        for (j, p) in frame.iter().enumerate() {
            let m = c.markers_m[j].1[i];
            // Rigid segments: FK from the rest offsets and rotations is exact up to rounding.
            assert!((p[0] - m[0]).abs() < 1e-9 && (p[1] - m[1]).abs() < 1e-9, "frame {i} joint {j}: {p:?} vs {m:?}");
        }
    }
    assert_eq!(
        c.skeleton.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        ["hip", "shoulder", "elbow", "wrist", "finger"]
    );
    assert_eq!(c.motion.rotation_rad.len(), 4);
    assert!(c.motion.rotation_rad.iter().all(|r| r[0] == 0.0), "rest pose is frame 1");
}

#[test]
fn ball_track_rides_the_finger_then_follows_the_ball() {
    let (c, tt) = common::noiseless_character(0);
    let ball = c.ball_m.as_ref().unwrap();
    let r = c.release_index.unwrap();
    let finger = &c.markers_m[4].1;
    assert_eq!(ball[r], finger[r]);
    // After the wall (the tracked ball is missing there) the ball stays at the crossing.
    let last = ball[ball.len() - 1];
    assert!((last[0] - 5.0).abs() < 1e-9 && (last[1] - (1.0 + tt.miss_m)).abs() < 1e-9, "{last:?}");
}
