//! A run split over machines: `analyze --shard I/N` and `export --shard I/N` on three shards,
//! joined by `kinanim merge`, give the bytes of one unsharded run — with a bad file among the
//! inputs and two trials of the same name in different folders.

mod common;
use common::{kinanim, scratch, stderr};
use std::path::{Path, PathBuf};

/// Every file under `dir`, relative, with its bytes, sorted.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push((p.strip_prefix(root).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Two folders of the built-in session's throws (the second's first trial renamed to collide
/// with the first's), and a file that is not a trial.
fn inputs(dir: &Path) -> Vec<String> {
    let (a, b) = (dir.join("d1"), dir.join("d2"));
    for (d, trials) in [(&a, "5"), (&b, "4")] {
        let o = kinanim(&["synth", "--trials", trials, "--out", d.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::remove_file(d.join("truth.json")).unwrap();
    }
    std::fs::rename(b.join("trial_004.csv"), b.join("trial_001x.csv")).unwrap();
    std::fs::rename(b.join("trial_001.csv"), b.join("trial_004.csv")).unwrap();
    std::fs::write(a.join("broken.csv"), "frame,hip_x\n1,abc\n").unwrap();
    vec![a.to_str().unwrap().to_string(), b.to_str().unwrap().to_string()]
}

#[test]
fn three_shards_merged_equal_one_unsharded_run() {
    let dir = scratch("shards", "analyze");
    let ins = inputs(&dir);
    let ins: Vec<&str> = ins.iter().map(String::as_str).collect();
    let full = dir.join("full");
    let o = kinanim(&[&["analyze", "--out", full.to_str().unwrap()][..], &ins].concat());
    // One bad file among ten: the others written, exit 2.
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let mut shards = Vec::new();
    for i in 1..=3 {
        let s = dir.join(format!("s{i}"));
        let o = kinanim(&[&["analyze", "--shard", &format!("{i}/3"), "--out", s.to_str().unwrap()][..], &ins].concat());
        assert!(matches!(o.status.code(), Some(0) | Some(2)), "{}", stderr(&o));
        shards.push(s);
    }
    let merged = dir.join("merged");
    let shard_args: Vec<&str> = shards.iter().map(|s| s.to_str().unwrap()).collect();
    let o = kinanim(&[&["merge", "--out", merged.to_str().unwrap()][..], &shard_args].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let (want, got) = (tree(&full), tree(&merged));
    let names = |t: &[(PathBuf, Vec<u8>)]| t.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&got), names(&want));
    for ((p, a), (_, b)) in want.iter().zip(&got) {
        assert!(a == b, "{} differs", p.display());
    }
    // The collision is named as the whole run names it, in every shard.
    assert!(want.iter().any(|f| f.0 == Path::new("d1/trial_002.json")), "{:?}", names(&want));
    // The summary holds the bad file's error row in its place.
    let summary =
        String::from_utf8(want.iter().find(|f| f.0 == Path::new("session_summary.csv")).unwrap().1.clone()).unwrap();
    assert_eq!(summary.lines().count(), 2 + 10);
    assert!(summary.lines().nth(2).unwrap().contains("broken.csv\",error"), "{summary}");

    // A shard missing, a shard twice, a folder that is no shard: exit 2, one line, nothing written.
    for (bad, why) in [
        (vec![shard_args[0], shard_args[1]], "shard 3/3 is missing"),
        (vec![shard_args[0], shard_args[0], shard_args[1], shard_args[2]], "given twice"),
        (vec![ins[0]], "no manifest"),
    ] {
        let out = dir.join("bad_merge");
        let o = kinanim(&[&["merge", "--out", out.to_str().unwrap()][..], &bad].concat());
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(why) && stderr(&o).lines().count() == 1, "{}", stderr(&o));
        assert!(!out.exists());
    }
    // Merging into a shard's own folder would overwrite its files: refused.
    let o = kinanim(&[&["merge", "--out", shard_args[0]][..], &shard_args].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn sharded_exports_merge_to_the_unsharded_files() {
    let dir = scratch("shards", "export");
    let ins = inputs(&dir);
    let ins: Vec<&str> = ins.iter().map(String::as_str).collect();
    let full = dir.join("full");
    let o = kinanim(&[&["export", "--format", "bvh", "--out", full.to_str().unwrap()][..], &ins].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let mut shards = Vec::new();
    for i in 1..=2 {
        let s = dir.join(format!("s{i}"));
        let o = kinanim(
            &[&["export", "--format", "bvh", "--shard", &format!("{i}/2"), "--out", s.to_str().unwrap()][..], &ins]
                .concat(),
        );
        assert!(matches!(o.status.code(), Some(0) | Some(2)), "{}", stderr(&o));
        shards.push(s.to_str().unwrap().to_string());
    }
    let merged = dir.join("merged");
    let shard_args: Vec<&str> = shards.iter().map(String::as_str).collect();
    let o = kinanim(&[&["merge", "--out", merged.to_str().unwrap()][..], &shard_args].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(tree(&merged), tree(&full));
    assert_eq!(tree(&full).len(), 9);
    // One .glb of every trial cannot be sharded.
    let o = kinanim(
        &[&["export", "--format", "glb", "--shard", "1/2", "--out", dir.join("g").to_str().unwrap()][..], &ins]
            .concat(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--shard"), "{}", stderr(&o));
}

/// The shipped Slurm array script, run as Slurm would run its three tasks (the task's
/// variables set, kinanim on PATH), then merged: the unsharded run's bytes.
#[test]
fn the_slurm_array_script_shards_and_merges() {
    let dir = scratch("shards", "slurm");
    let ins = inputs(&dir);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/cluster/analyze_array.slurm");
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_kinanim")).parent().unwrap().to_path_buf();
    let path = std::env::join_paths(
        std::iter::once(bin_dir).chain(std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())),
    )
    .unwrap();
    for i in 1..=3 {
        let o = std::process::Command::new("bash")
            .arg(&script)
            .args(&ins)
            .current_dir(&dir)
            .env("PATH", &path)
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_CPUS_PER_TASK", "1")
            .output()
            .unwrap();
        assert!(matches!(o.status.code(), Some(0) | Some(2)), "{}", stderr(&o));
    }
    let o = kinanim(&[
        "merge",
        "--out",
        dir.join("results").to_str().unwrap(),
        dir.join("shards/1").to_str().unwrap(),
        dir.join("shards/2").to_str().unwrap(),
        dir.join("shards/3").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let full = dir.join("full");
    let ins: Vec<&str> = ins.iter().map(String::as_str).collect();
    let o = kinanim(&[&["analyze", "--filter", "auto", "--out", full.to_str().unwrap()][..], &ins].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(tree(&full) == tree(&dir.join("results")), "the script's shards merge to the unsharded run");
}

/// Regressions from review: shards analysed with other options are refused, a shard's folder
/// loses its old manifest before the shard runs (so an interrupted shard cannot be merged), and
/// inputs named through `..` get output names inside the output folder.
#[test]
fn merges_refuse_mixed_runs_and_names_stay_inside() {
    let dir = scratch("shards", "review");
    let ins = inputs(&dir);
    let ins: Vec<&str> = ins.iter().map(String::as_str).collect();
    let (s1, s2) = (dir.join("s1"), dir.join("s2"));
    let run = |extra: &[&str], shard: &str, out: &Path| {
        let o = kinanim(&[&["analyze", "--shard", shard, "--out", out.to_str().unwrap()][..], extra, &ins].concat());
        assert!(matches!(o.status.code(), Some(0) | Some(2)), "{}", stderr(&o));
    };
    run(&["--filter", "auto"], "1/2", &s1);
    run(&[], "2/2", &s2);
    let merged = dir.join("merged");
    let o = kinanim(&["merge", "--out", merged.to_str().unwrap(), s1.to_str().unwrap(), s2.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a shard of the same run"), "{}", stderr(&o));
    assert!(!merged.exists());
    // A shard that starts again loses its old manifest first: here it then fails (its model
    // file does not exist), and the folder is no longer mergeable.
    assert!(s2.join("kinanim-shard.json").exists());
    let nowhere = dir.join("nowhere.toml");
    let o = kinanim(
        &[
            &["analyze", "--model", nowhere.to_str().unwrap(), "--shard", "2/2", "--out", s2.to_str().unwrap()][..],
            &ins,
        ]
        .concat(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!s2.join("kinanim-shard.json").exists(), "a stale manifest survived a failed shard");
    // Names through `..` stay inside --out.
    let up = dir.join("d1").join("..").join("d2").join("trial_002.csv");
    let same = dir.join("d1").join("trial_002.csv");
    let out = dir.join("dots");
    let o = kinanim(&["analyze", "--out", out.to_str().unwrap(), up.to_str().unwrap(), same.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let written: Vec<PathBuf> = tree(&out).into_iter().map(|f| f.0).collect();
    assert!(
        written.contains(&PathBuf::from("d2/trial_002.json")) && written.contains(&PathBuf::from("d1/trial_002.json")),
        "{written:?}"
    );
    assert!(!dir.join("d2/trial_002.json").exists() && !dir.join("trial_002.json").exists());
}
