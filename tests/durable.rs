//! Durable output at batch speed (issue 17, part 4): `analyze DIR --out OUT` killed at any
//! moment leaves no partial file under a final name, and a run that finished wrote everything.

mod common;

use std::process::{Command, Stdio};
use std::time::Instant;

use common::{kinanim, scratch, stderr};

/// Every `.json` under `out` parses and every `.angles.csv` is whole (its rows end with a
/// newline, and there are as many as its trial has frames): what was renamed is complete.
fn all_whole(out: &std::path::Path, frames: usize) -> usize {
    let mut seen = 0;
    for entry in std::fs::read_dir(out).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with('.') {
            continue; // a temporary file, never a final name
        }
        let text = std::fs::read_to_string(&path).unwrap();
        if name.ends_with(".json") {
            serde_json::from_str::<serde_json::Value>(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
            seen += 1;
        } else if name.ends_with(".angles.csv") {
            assert!(text.ends_with('\n'), "{name} ends mid-line");
            // The `# kinanim angles` line, the header, a row per frame.
            assert_eq!(text.lines().count(), frames + 2, "{name}");
            seen += 1;
        }
    }
    seen
}

#[test]
fn analyze_out_killed_at_any_moment_leaves_no_partial_file() {
    let dir = scratch("durable", "killed");
    let trials = dir.join("trials");
    let o = kinanim(&["synth", "--trials", "300", "--out", trials.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = std::fs::read_dir(&trials)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.extension().is_some_and(|e| e == "csv") && p.file_name().unwrap().to_string_lossy().starts_with("trial_")
        })
        .unwrap();
    let frames = kinanim_io::read_trial(&first, &Default::default()).unwrap().n_frames();
    let run = |out: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_kinanim"))
            .args(["analyze", trials.to_str().unwrap(), "--filter", "6", "--out", out.to_str().unwrap()])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    // A whole run, timed: the kills fall within it.
    let whole = dir.join("whole");
    let t = Instant::now();
    assert!(run(&whole).wait().unwrap().success());
    let span = t.elapsed();
    assert_eq!(all_whole(&whole, frames), 600);
    // Killed at twelve moments across the run (and past its end: then it simply finished).
    let mut partial = 0;
    for k in 0..12 {
        let out = dir.join(format!("killed_{k}"));
        let mut child = run(&out);
        std::thread::sleep(span.mul_f64(k as f64 / 10.0));
        let _ = child.kill();
        let _ = child.wait();
        if out.is_dir() {
            let n = all_whole(&out, frames);
            partial += usize::from(n > 0 && n < 600);
        }
    }
    eprintln!("a run takes {span:?}; {partial} of 12 kills left some files, every one whole");
    // A run after a kill (its temporary files still there) writes everything.
    let again = dir.join("killed_5");
    assert!(run(&again).wait().unwrap().success());
    assert_eq!(all_whole(&again, frames), 600);
}
