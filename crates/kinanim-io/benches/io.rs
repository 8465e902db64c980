//! Reading C3D and CSV: `cargo bench -p kinanim-io`. Throughput in bytes of file per second.
use std::path::{Path, PathBuf};

use divan::counter::BytesCount;
use divan::Bencher;

fn main() {
    divan::main();
}

fn shared_file(rel: &str) -> Option<PathBuf> {
    kinanim_testkit::testdata::shared_dir(env!("CARGO_MANIFEST_DIR")).map(|s| s.join(rel)).filter(|p| p.is_file())
}

#[divan::bench(args = ["c3d/BMClab_Gait.c3d", "c3d/c3dorg_sample_01_Eb015pi.c3d", "c3d/c3dorg_sample_34_Basketball_xsens.c3d", "trc/BMClab_walk.trc"])]
fn read(bencher: Bencher, file: &str) {
    let Some(path) = shared_file(&format!("data/{file}")) else { return };
    let bytes = std::fs::read(&path).unwrap_or_default();
    let opts = kinanim_io::ReadOptions::default();
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    bencher.counter(BytesCount::new(bytes.len())).bench(|| match ext {
        "c3d" => kinanim_io::c3d::parse(Path::new("x.c3d"), &bytes, &opts).is_ok(),
        _ => kinanim_io::trc::parse(Path::new("x.trc"), &bytes, &opts).is_ok(),
    });
}

#[divan::bench]
fn csv_round_trip(bencher: Bencher) {
    let Some(path) = shared_file("data/c3d/BMClab_Gait.c3d") else { return };
    let Ok(trial) = kinanim_io::read_trial(&path, &kinanim_io::ReadOptions::default()) else { return };
    let bytes = kinanim_io::csv::to_bytes(&trial);
    bencher
        .counter(BytesCount::new(bytes.len()))
        .bench(|| kinanim_io::csv::parse(Path::new("x.csv"), &bytes, &Default::default()).is_ok());
}
