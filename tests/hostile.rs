//! The black-box battery (issue "Never damage a recording"): what surrounds the file contents —
//! paths, links, pipes, special files, devices as outputs, same-path outputs, huge options,
//! duplicate stems, control bytes, huge chains. Every case: no panic, no hang (20 s), no input
//! modified, nothing half-written, and a refusal is one line naming the file or option, exit 2.

mod common;
use common::stderr;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs kinanim with a 20 s limit (a hang fails the test instead of the suite).
fn run(args: &[&str]) -> Output {
    run_in(None, args)
}

fn run_in(dir: Option<&Path>, args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_kinanim"));
    cmd.args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
    if let Some(d) = dir {
        cmd.current_dir(d);
    }
    let mut child = cmd.spawn().expect("run kinanim");
    let start = Instant::now();
    // Drain the pipes on threads so a chatty child cannot block on a full pipe.
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = so.read_to_end(&mut v);
        v
    });
    let t_err = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = se.read_to_end(&mut v);
        v
    });
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return Output { status, stdout: t_out.join().unwrap(), stderr: t_err.join().unwrap() };
        }
        if start.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("kinanim {args:?} hung for 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("hostile", name)
}

/// A refusal: exit 2, one line on stderr that starts `kinanim: error:` and names `what`.
fn refused(o: &Output, what: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2 naming {what}, got {:?}: {err}", o.status);
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("kinanim: error:")).collect();
    assert_eq!(errors.len(), 1, "one error line: {err}");
    assert!(errors[0].contains(what), "the error names {what}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

fn synth(dir: &Path, n: usize) {
    let o = run(&["synth", "--trials", &n.to_string(), "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn shared() -> Option<PathBuf> {
    kinanim_testkit::testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), "hostile")
}

#[cfg(unix)]
fn mkfifo(path: &Path) -> bool {
    Command::new("mkfifo").arg(path).status().is_ok_and(|s| s.success())
}

#[cfg(unix)]
#[test]
fn special_files_are_refused_before_they_are_opened() {
    let dir = scratch("special");
    synth(&dir, 1);
    let trial = dir.join("trial_001.csv");
    // A FIFO nobody writes, as input and as model: refused, not a hang.
    let fifo = dir.join("pipe.csv");
    if !mkfifo(&fifo) {
        kinanim_testkit::testdata::skip_or_fail("special_files_are_refused_before_they_are_opened", "mkfifo failed");
        return;
    }
    refused(&run(&["analyze", fifo.to_str().unwrap()]), "FIFO");
    let fifo_model = dir.join("model.toml");
    assert!(mkfifo(&fifo_model));
    refused(&run(&["analyze", "--model", fifo_model.to_str().unwrap(), trial.to_str().unwrap()]), "model.toml");
    // /dev/zero and /dev/urandom, directly and through a link: refused, not read to 4 GB.
    for dev in ["/dev/zero", "/dev/urandom"] {
        let link = dir.join(format!("{}.c3d", dev.trim_start_matches("/dev/")));
        std::os::unix::fs::symlink(dev, &link).unwrap();
        refused(&run(&["analyze", link.to_str().unwrap()]), "character device");
        refused(&run(&["info", link.to_str().unwrap()]), "character device");
        let model = dir.join(format!("{}.toml", dev.trim_start_matches("/dev/")));
        std::os::unix::fs::symlink(dev, &model).unwrap();
        refused(&run(&["analyze", "--model", model.to_str().unwrap(), trial.to_str().unwrap()]), "regular file");
    }
    // A folder as model; a model over 1 MiB.
    refused(&run(&["analyze", "--model", dir.to_str().unwrap(), trial.to_str().unwrap()]), "regular file");
    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; (1 << 20) + 1]).unwrap();
    refused(&run(&["analyze", "--model", big.to_str().unwrap(), trial.to_str().unwrap()]), "1 MiB");
}

#[cfg(unix)]
#[test]
fn an_input_is_never_overwritten() {
    let Some(s) = shared() else { return };
    let dir = scratch("inputs");
    let c3d = dir.join("a.c3d");
    std::fs::copy(s.join("data/c3d/c3dorg_sample_01_Eb015pi.c3d"), &c3d).unwrap();
    let original = std::fs::read(&c3d).unwrap();
    let model = dir.join("leg.toml");
    std::fs::write(&model, "chain = [\"RFT1\", \"RFT2\", \"RFT3\"]\n").unwrap();
    // convert a.c3d a.c3d; through a link; export into the input's own folder (the default --out).
    refused(&run(&["convert", c3d.to_str().unwrap(), c3d.to_str().unwrap()]), "never writes over an input");
    let link = dir.join("link.c3d");
    std::os::unix::fs::symlink(&c3d, &link).unwrap();
    refused(&run(&["convert", link.to_str().unwrap(), c3d.to_str().unwrap()]), "never writes over an input");
    refused(&run(&["convert", c3d.to_str().unwrap(), link.to_str().unwrap()]), "never writes over an input");
    refused(&run_in(Some(&dir), &["export", "a.c3d", "--model", "leg.toml", "--format", "c3d"]), "a.c3d");
    refused(&run_in(Some(&dir), &["export", "a.c3d", "--model", "leg.toml", "--format", "c3d", "--out", "."]), "a.c3d");
    // The model file is an input too.
    refused(&run(&["filter", c3d.to_str().unwrap(), "--column", "x", "--out", c3d.to_str().unwrap()]), "a.c3d");
    assert_eq!(std::fs::read(&c3d).unwrap(), original, "the recording's bytes are unchanged");
    // export --format trc --out data, where data holds t.trc.
    let data = dir.join("data");
    synth(&data, 1);
    let o =
        run(&["convert", data.join("trial_001.csv").to_str().unwrap(), data.join("trial_001.trc").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_file(data.join("trial_001.csv")).unwrap();
    let trc = std::fs::read(data.join("trial_001.trc")).unwrap();
    refused(
        &run(&["export", data.to_str().unwrap(), "--format", "trc", "--out", data.to_str().unwrap()]),
        "never writes over an input",
    );
    assert_eq!(std::fs::read(data.join("trial_001.trc")).unwrap(), trc);
    // No temporary file left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "left {name}");
    }
}

#[cfg(unix)]
#[test]
fn devices_are_never_outputs() {
    let dir = scratch("devices");
    synth(&dir, 2);
    // A character device made here (as root), standing in for /dev/null, which a regression
    // would destroy.
    let dev = dir.join("nulldev");
    let made = Command::new("mknod").arg(&dev).args(["c", "1", "3"]).status().is_ok_and(|s| s.success());
    let target = if made { dev.clone() } else { PathBuf::from("/dev/null") };
    if !made {
        // Without mknod, the real /dev/null: the refusal happens before anything is written.
        eprintln!("mknod failed; checking against /dev/null itself");
    }
    let t = target.to_str().unwrap();
    let trial = dir.join("trial_001.csv");
    refused(&run(&["report", "--out", t, trial.to_str().unwrap()]), "character device");
    refused(&run(&["convert", trial.to_str().unwrap(), &format!("{t}")]), "");
    refused(&run(&["render", "--out", t, trial.to_str().unwrap()]), "");
    let fifo = dir.join("out.html");
    if mkfifo(&fifo) {
        refused(&run(&["report", "--out", fifo.to_str().unwrap(), trial.to_str().unwrap()]), "FIFO");
    }
    let meta = std::fs::metadata(&target).unwrap();
    use std::os::unix::fs::FileTypeExt;
    assert!(meta.file_type().is_char_device(), "the device is still a device");
}

#[test]
fn options_that_ask_for_the_impossible_are_errors() {
    let dir = scratch("options");
    synth(&dir, 6);
    let d = dir.to_str().unwrap();
    for args in [
        vec!["coord", d, "--permutations", "1000000000000"],
        vec!["coord", d, "--permutations", "18446744073709551615"],
        vec!["report", d, "--permutations", "0"],
        vec!["synth", "--trials", "100000000000", "--out", d],
        vec!["render", d, "--block", "0", "--out", "x.gif"],
        vec!["report", d, "--block", "0"],
        vec!["coord", d, "--block", "2"],
        vec!["analyze", d, "--rate-hz", "1e-300"],
        vec!["analyze", d, "--rate-hz", "nan"],
        vec!["analyze", d, "--fit-frames", "0"],
        vec!["analyze", d, "--max-gap", "99999999999"],
        vec!["synth", "--noise-mm", "-1", "--out", d],
        vec!["render", d, "--size", "100000x10", "--out", "x.gif"],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked") && !stderr(&o).contains("memory"), "{args:?}: {}", stderr(&o));
    }
    // The forms the help shows are accepted.
    for args in [vec!["analyze", d, "--plane", "-x,y"], vec!["analyze", d, "--target", "-5,1"]] {
        let o = run(&args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
}

#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_quietly_and_a_full_disk_is_one_line() {
    let dir = scratch("pipes");
    synth(&dir, 60);
    // analyze --json of 60 trials into a reader that closes after 100 bytes.
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinanim"))
        .args(["analyze", "--json", dir.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut first = [0u8; 100];
    out.read_exact(&mut first).unwrap();
    drop(out);
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = child.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    assert!(status.code() == Some(0) || status.signal() == Some(13), "{status:?}");
    assert!(err.is_empty(), "nothing on stderr: {err}");
    // The text output into a reader that takes one line.
    let sh = format!(
        "{} analyze {} | head -1 >/dev/null; echo ${{PIPESTATUS[0]}}",
        env!("CARGO_BIN_EXE_kinanim"),
        dir.display()
    );
    let o = Command::new("bash").args(["-c", &sh]).output().unwrap();
    let code: i32 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
    assert!(code == 0 || code == 141, "exit {code}: {}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    // A full disk: one line, exit 1.
    if Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_kinanim"))
            .args(["analyze", "--json", dir.join("trial_001.csv").to_str().unwrap()])
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
        assert!(stderr(&o).contains("standard output"));
    }
}

#[test]
fn one_writer_per_output_and_outputs_are_not_inputs() {
    let dir = scratch("stems");
    let (d1, d2) = (dir.join("d1"), dir.join("d2"));
    synth(&d1, 2);
    synth(&d2, 2);
    std::fs::remove_file(d1.join("truth.json")).unwrap();
    std::fs::remove_file(d2.join("truth.json")).unwrap();
    // The same stems from two folders: one output each, in subfolders.
    let out = dir.join("o");
    let o = run(&["analyze", d1.to_str().unwrap(), d2.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["d1/trial_001.json", "d2/trial_001.json", "d1/trial_002.angles.csv", "d2/trial_002.angles.csv"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert_ne!(
        std::fs::read(out.join("d1/trial_001.json")).unwrap(),
        std::fs::read(out.join("d2/trial_001.json")).unwrap()
    );
    // t.csv and t.trc in one folder: t.csv.bvh beside t.trc.bvh.
    let t = dir.join("t");
    synth(&t, 1);
    let o = run(&["convert", t.join("trial_001.csv").to_str().unwrap(), t.join("trial_001.trc").to_str().unwrap()]);
    assert!(o.status.success());
    std::fs::remove_file(t.join("truth.json")).unwrap();
    let bvh = dir.join("bvh");
    let o = run(&["export", t.to_str().unwrap(), "--format", "bvh", "--out", bvh.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(bvh.join("trial_001.csv.bvh").is_file() && bvh.join("trial_001.trc.bvh").is_file());
    // analyze d --out d twice: the second run does not read the first run's outputs as trials.
    let o = run(&["analyze", d1.to_str().unwrap(), "--out", d1.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = std::fs::read(d1.join("session_summary.csv")).unwrap();
    let o = run(&["analyze", d1.to_str().unwrap(), "--out", d1.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(d1.join("session_summary.csv")).unwrap(), first, "the same two trials, nothing more");
    // A file named twice is analysed once.
    let f = d2.join("trial_001.csv");
    let o = run(&["analyze", "--json", f.to_str().unwrap(), f.to_str().unwrap()]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v.is_object(), "one report, not an array of two");
}

/// Writes a C3D with a label holding ESC[2J (clear screen) and checks no message prints it raw.
#[test]
fn control_bytes_are_escaped_in_messages() {
    let dir = scratch("control");
    synth(&dir, 1);
    let trial = dir.join("trial_001.csv");
    let text = std::fs::read_to_string(&trial).unwrap().replace("hip_x", "h\u{1b}[2Jip_x");
    let bad = dir.join("esc.csv");
    std::fs::write(&bad, text).unwrap();
    let o = run(&["analyze", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!o.stderr.contains(&0x1b), "a raw ESC on stderr: {:?}", stderr(&o));
    // A TOML snippet with ESC.
    let model = dir.join("esc.toml");
    std::fs::write(&model, "chain = [\"a\u{1b}[2J\", \"b\"\n").unwrap();
    let o = run(&["analyze", "--model", model.to_str().unwrap(), trial.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!o.stderr.contains(&0x1b), "a raw ESC on stderr: {:?}", stderr(&o));
}

/// Model names with spaces were written into BVH and ASF, which other programs cannot read.
#[test]
fn bvh_and_asf_names_are_single_tokens() {
    let Some(s) = shared() else { return };
    let dir = scratch("names");
    let model = dir.join("leg.toml");
    std::fs::write(
        &model,
        "chain = [\"rib cage\", \"right hip\", \"right knee\"]\nsegments = [\"the trunk\", \"the thigh\"]\n",
    )
    .unwrap();
    let path = s.join("data/text/WinterTableA1.txt");
    for f in ["bvh", "asf"] {
        let out = dir.join(format!("w.{f}"));
        let o = run(&[
            "export",
            "--format",
            f,
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            path.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = std::fs::read_to_string(&out).unwrap();
        for bad in ["ROOT rib cage", "JOINT right hip", "name the trunk", "name the thigh"] {
            assert!(!text.contains(bad), "{f}: {bad}");
        }
    }
}

/// A chain of 20 000 markers: analysed and exported in well under the 20 s limit (it took 36 s
/// and 47 s with 2.6 GB).
#[test]
fn a_huge_chain_is_linear() {
    let dir = scratch("huge_chain");
    let n = 20_000;
    let mut csv = String::from("frame,time_s");
    for i in 0..n {
        csv.push_str(&format!(",m{i}_x,m{i}_y"));
    }
    csv.push('\n');
    for f in 0..3 {
        csv.push_str(&format!("{},{}", f + 1, f as f64 / 30.0));
        for i in 0..n {
            csv.push_str(&format!(",{},{}", i as f64 * 0.01, (i % 7) as f64 * 0.01 + f as f64 * 0.001));
        }
        csv.push('\n');
    }
    let trial = dir.join("chain.csv");
    std::fs::write(&trial, csv).unwrap();
    let chain: Vec<String> = (0..n).map(|i| format!("\"m{i}\"")).collect();
    let model = dir.join("chain.toml");
    std::fs::write(&model, format!("chain = [{}]\n", chain.join(","))).unwrap();
    let (m, t) = (model.to_str().unwrap(), trial.to_str().unwrap());
    let o = run(&["analyze", "--model", m, t]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["export", "--format", "bvh", "--model", m, "--out", dir.join("c.bvh").to_str().unwrap(), t]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Input problems that exited 1 ("internal"): coordinates of 1e300 (export c3d, glb), a rate of
/// 1e-300 (the ball track not finite); a TRC whose DataRate is 0, negative or empty was told to
/// give a rate although its Time column has one.
#[test]
fn input_problems_exit_2() {
    let dir = scratch("exit2");
    let mut csv = String::from(
        "# units=m sample_rate_hz=30\nframe,time_s,hip_x,hip_y,shoulder_x,shoulder_y,elbow_x,elbow_y,wrist_x,wrist_y,finger_x,finger_y\n",
    );
    for f in 0..5 {
        csv.push_str(&format!(
            "{},{},0,0,0,1e300,0.1,0.5,0.2,0.3,0.3,{}\n",
            f + 1,
            f as f64 / 30.0,
            0.2 + 0.01 * f as f64
        ));
    }
    let huge = dir.join("huge.csv");
    std::fs::write(&huge, csv).unwrap();
    for f in ["c3d", "glb"] {
        let out = dir.join(format!("h.{f}"));
        let o = run(&["export", "--format", f, "--out", out.to_str().unwrap(), huge.to_str().unwrap()]);
        // The message names what cannot be held: the marker.
        refused(&o, "shoulder");
        assert!(!out.exists(), "nothing written");
    }
    synth(&dir, 1);
    let text = std::fs::read_to_string(dir.join("trial_001.csv"))
        .unwrap()
        .replace("sample_rate_hz=30", "sample_rate_hz=1e-300");
    let slow = dir.join("slow.csv");
    std::fs::write(&slow, text).unwrap();
    refused(&run(&["analyze", slow.to_str().unwrap()]), "slow.csv");
    // TRC DataRate unusable: the Time column's rate, with a warning that names line 3.
    let o = run(&["convert", dir.join("trial_001.csv").to_str().unwrap(), dir.join("t.trc").to_str().unwrap()]);
    assert!(o.status.success());
    let trc = std::fs::read_to_string(dir.join("t.trc")).unwrap();
    for bad in ["0", "-30", ""] {
        let lines: Vec<String> = trc
            .lines()
            .enumerate()
            .map(|(k, l)| {
                if k == 2 {
                    let mut cells: Vec<&str> = l.split('\t').collect();
                    cells[0] = bad;
                    cells.join("\t")
                } else {
                    l.to_string()
                }
            })
            .collect();
        let p = dir.join("bad_rate.trc");
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
        let o = run(&["info", "--json", p.to_str().unwrap()]);
        assert!(o.status.success(), "DataRate {bad:?}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["sample_rate_hz"], 30.0, "DataRate {bad:?}");
        assert!(v["warnings"].to_string().contains("line 3: DataRate"), "{}", v["warnings"]);
    }
}
