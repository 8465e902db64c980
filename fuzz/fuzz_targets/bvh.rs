//! BVH and ASF/AMC (crate kinanim-export): `Bvh::parse`, `Asf::parse` and `Amc::parse` on the
//! bytes read as lossy UTF-8. A BVH that parses must be consistent and read back identically
//! from its own `to_text` (the module promises an exact round trip).
#![no_main]

use std::path::Path;

use kinanim_export::asf::{Amc, Asf};
use kinanim_export::bvh::Bvh;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(bvh) = Bvh::parse(Path::new("fuzz.bvh"), &text) {
        let width = bvh.channel_count();
        assert!(bvh.frames.iter().all(|f| f.len() == width), "Bvh::parse: a frame of other than {width} values");
        assert!(bvh.frame_time_s.is_finite(), "Bvh::parse: frame time {}", bvh.frame_time_s);
        for (i, j) in bvh.joints.iter().enumerate() {
            assert!(j.parent.is_none_or(|p| p < i), "Bvh::parse: joint {i}'s parent {:?} is not before it", j.parent);
        }
        let again = Bvh::parse(Path::new("again.bvh"), &bvh.to_text());
        assert_eq!(again.as_ref(), Ok(&bvh), "Bvh: to_text does not read back as the same BVH");
    }
    let _ = Asf::parse(Path::new("fuzz.asf"), &text);
    let _ = Amc::parse(Path::new("fuzz.amc"), &text);
});
