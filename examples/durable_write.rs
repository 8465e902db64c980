//! Per-file `write_atomic` (each file flushed alone) against `write_atomic_all` (one `syncfs`)
//! on the same files: `durable_write SOURCE_DIR OUT_DIR ROUNDS` copies every file of
//! SOURCE_DIR (say, an `analyze --out` folder) into OUT_DIR both ways, alternating, and prints
//! the best time of each and the calls to flush.

use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: durable_write SOURCE_DIR OUT_DIR ROUNDS";
    let (src, out) = (PathBuf::from(args.get(1).ok_or(usage)?), PathBuf::from(args.get(2).ok_or(usage)?));
    let rounds: usize = args.get(3).ok_or(usage)?.parse()?;
    let mut files = Vec::new();
    for e in std::fs::read_dir(&src)? {
        let p = e?.path();
        if p.is_file() {
            files.push((out.join(p.file_name().ok_or(usage)?), std::fs::read(&p)?));
        }
    }
    files.sort();
    std::fs::create_dir_all(&out)?;
    let bytes: usize = files.iter().map(|f| f.1.len()).sum();
    let (mut one, mut all) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..rounds {
        let t = Instant::now();
        for (p, b) in &files {
            kinanim_io::write_atomic(p, b)?;
        }
        one = one.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        kinanim_io::write_atomic_all(&files)?;
        all = all.min(t.elapsed().as_secs_f64());
    }
    println!(
        "{} files, {:.1} MB: each flushed alone {:.1} ms ({} fsyncs), together {:.1} ms (1 syncfs, 1 folder fsync): {:.1}×",
        files.len(),
        bytes as f64 / 1e6,
        one * 1e3,
        files.len(),
        all * 1e3,
        one / all
    );
    Ok(())
}
