mod common;

#[test]
fn session_view_has_blocks_and_release_times() {
    let s = common::session_view(31, 0.0);
    assert_eq!(s.n_blocks(), 2);
    let t = &s.trials[0];
    let r = t.release.as_ref().unwrap().index;
    assert_eq!(t.time_rel_release_s(r), 0.0);
    assert_eq!(t.joints_at(0).len(), 5);
}
