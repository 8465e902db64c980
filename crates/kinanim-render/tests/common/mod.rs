//! Shared by the render tests: synthetic sessions as [`SessionView`]s, built the way the
//! binary builds them (kinematics of the markers, the true release, the ball's path).
#![allow(dead_code)]

use kinanim_export::{ball_track, from_kinematics, Character};
use kinanim_kinematics::{analyze, Model, Options};
use kinanim_render::{ReleaseView, SessionView, TrialView};

/// The first `n` throws of the built-in session (seed 1) with `noise_mm` digitizing noise.
pub fn session_view(n: usize, noise_mm: f64) -> SessionView {
    let spec = kinanim_synth::SessionSpec { trials: n, noise_mm, ..Default::default() };
    let (throws, truth) = kinanim_synth::session(&spec);
    let target = kinanim_ball::Target::default();
    let trials = throws
        .iter()
        .zip(&truth.trials)
        .map(|(t, tt)| {
            let trial = &t.trial;
            let kin = analyze(trial, &Model::arm5(), &Options::default()).unwrap();
            let (skeleton, motion) = from_kinematics(&kin, trial.sample_rate_hz).unwrap();
            let r = (tt.release_frame - 1) as usize;
            let state = kinanim_ball::ReleaseState {
                position_m: tt.release_position_m,
                velocity_m_per_s: tt.release_velocity_m_per_s,
            };
            let tracked: Vec<[f64; 2]> =
                trial.marker("ball").unwrap().positions_m.iter().map(|p| [p[0], p[1]]).collect();
            let finger = kin.points_m.last().unwrap();
            let ball = ball_track(finger, Some(&tracked), r, &state, trial.sample_rate_hz, Some(&target));
            let markers_m = kinanim_export::chain_markers(&kin, &skeleton);
            let character = Character {
                name: tt.file.trim_end_matches(".csv").to_string(),
                skeleton,
                motion,
                ball_m: Some(ball),
                release_index: Some(r),
                markers_m,
            };
            TrialView {
                character,
                block: tt.block,
                sample_rate_hz: trial.sample_rate_hz,
                joint_names: kin.joints.iter().map(|j| j.name.clone()).collect(),
                theta_deg: kin.joints.iter().map(|j| j.theta_rad.iter().map(|v| v.to_degrees()).collect()).collect(),
                alpha_deg: kin.joints.iter().map(|j| j.alpha_rad.iter().map(|v| v.to_degrees()).collect()).collect(),
                flexion_deg: kin
                    .joints
                    .iter()
                    .map(|j| j.flexion_rad.iter().map(|v| v.to_degrees()).collect())
                    .collect(),
                segment_names: kin.segments.iter().map(|s| s.name.clone()).collect(),
                segment_lengths_m: kin.segments.iter().map(|s| s.lengths_m.clone()).collect(),
                release: Some(ReleaseView {
                    index: r,
                    frame: r as i64 + 1,
                    speed_m_per_s: tt.release_speed_m_per_s,
                    angle_deg: tt.release_angle_deg,
                    height_m: tt.release_height_m,
                    x_m: tt.release_position_m[0],
                    miss_m: tt.miss_m,
                    flight_time_s: tt.flight_time_s,
                }),
            }
        })
        .collect();
    SessionView { trials, target: Some(target), plane: "right = +x, up = +y, seen from +z".into() }
}
