//! OpenSim TRC: `trc::parse`.
#![no_main]

use std::path::Path;

use kinanim_fuzz::{check_trial, options_for};
use kinanim_io::trc;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(trial) = trc::parse(Path::new("fuzz.trc"), data, &options_for(data)) {
        check_trial("trc::parse", &trial);
        assert_eq!(trial.dims, 3, "trc::parse: TRC trials are 3-D");
    }
});
