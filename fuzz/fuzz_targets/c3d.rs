//! C3D: `c3d::read_info` (and every parameter's accessors), then `c3d::parse`.
#![no_main]

use std::path::Path;

use kinanim_fuzz::{check_trial, options_for};
use kinanim_io::c3d;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.c3d");
    if let Ok(info) = c3d::read_info(path, data) {
        for p in &info.parameters {
            // The public accessors a caller of read_info uses on any parameter.
            let _ = p.numbers();
            let _ = p.first_number();
            let _ = p.count();
            let _ = p.strings();
        }
    }
    if let Ok(trial) = c3d::parse(path, data, &options_for(data)) {
        check_trial("c3d::parse", &trial);
        assert_eq!(trial.dims, 3, "c3d::parse: C3D trials are 3-D");
    }
});
