//! The parameter-file loader (ROS 2 YAML, `/**` and node keys, every type) on arbitrary
//! text. Checks: no panic; what loads is in range, writes back as YAML and loads again to
//! the same values.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use trifuse::params::Params;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut p = Params::default();
    if p.load_str(text, Path::new("fuzz.yaml"), "trifuse", "/").is_ok() {
        let yaml = p.to_yaml();
        let mut q = Params::default();
        q.load_str(&yaml, Path::new("again.yaml"), "trifuse", "/")
            .expect("the node's own dump loads");
        assert_eq!(p, q, "a dump loads to other values");
        let _ = p.pipeline_config();
    }
});
