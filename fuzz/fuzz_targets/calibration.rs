//! The calibration-file parser on arbitrary text. Checks: no panic; what parses is
//! written back and parses to the same calibration, and applies to a pipeline.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use trifuse::core::calib::file::Calibration;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(c) = Calibration::parse(text, Path::new("fuzz.yaml")) {
        let again = Calibration::parse(&c.to_yaml(), Path::new("again.yaml"))
            .expect("its own YAML parses");
        assert_eq!(c.to_yaml(), again.to_yaml());
        let mut cfg = trifuse::core::pipeline::PipelineConfig::default();
        let _ = cfg.apply_calibration(&c, Path::new("fuzz.yaml"));
    }
});
