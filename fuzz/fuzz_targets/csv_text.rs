//! Wide CSV and Tracker/Winter text: `csv::parse`, `text::parse` and `text::read_table` on the
//! same bytes.
#![no_main]

use std::path::Path;

use kinanim_fuzz::{check_trial, options_for};
use kinanim_io::{csv, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let options = options_for(data);
    if let Ok(trial) = csv::parse(Path::new("fuzz.csv"), data, &options) {
        check_trial("csv::parse", &trial);
    }
    if let Ok(trial) = text::parse(Path::new("fuzz.txt"), data, &options) {
        check_trial("text::parse", &trial);
    }
    if let Ok(table) = text::read_table(Path::new("fuzz.txt"), data) {
        assert_eq!(table.rows.len(), table.row_lines.len(), "read_table: a line number per row");
        assert!(
            table.rows.iter().all(|r| r.len() == table.columns.len()),
            "read_table: a row with other than {} values",
            table.columns.len()
        );
        assert!(table.rows.iter().flatten().all(|x| !x.is_infinite()), "read_table: an infinite value");
        assert!(table.row_lines.windows(2).all(|w| w[0] < w[1]), "read_table: row lines not increasing");
    }
});
