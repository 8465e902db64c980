//! Animation export of a synthetic throw: `cargo bench -p kinanim-export`.
use divan::Bencher;
use kinanim_export::{ball_track, from_kinematics, Character};

fn main() {
    divan::main();
}

fn characters(n: usize) -> Vec<Character> {
    let spec = kinanim_synth::SessionSpec { trials: n, ..Default::default() };
    let (throws, truth) = kinanim_synth::session(&spec);
    throws
        .iter()
        .zip(&truth.trials)
        .filter_map(|(t, tt)| {
            let kin =
                kinanim_kinematics::analyze(&t.trial, &kinanim_kinematics::Model::arm5(), &Default::default()).ok()?;
            let (skeleton, motion) = from_kinematics(&kin, t.trial.sample_rate_hz).ok()?;
            let r = (tt.release_frame - 1) as usize;
            let state = kinanim_ball::ReleaseState {
                position_m: tt.release_position_m,
                velocity_m_per_s: tt.release_velocity_m_per_s,
            };
            let ball = ball_track(kin.points_m.last()?, None, r, &state, 30.0, Some(&kinanim_ball::Target::default()));
            Some(Character {
                name: tt.file.clone(),
                skeleton,
                motion,
                ball_m: Some(ball),
                release_index: Some(r),
                markers_m: vec![],
            })
        })
        .collect()
}

#[divan::bench(args = [1, 30])]
fn glb(bencher: Bencher, n: usize) {
    let cs = characters(n);
    let opts = kinanim_export::gltf::GlbOptions { layout: kinanim_export::gltf::Layout::Overlay, ..Default::default() };
    bencher.bench(|| kinanim_export::gltf::to_glb(&cs, &opts).map(|b| b.len()));
}

#[divan::bench]
fn bvh(bencher: Bencher) {
    let cs = characters(1);
    bencher.bench(|| kinanim_export::bvh::from_character(&cs[0]).map(|b| b.to_text().len()));
}
