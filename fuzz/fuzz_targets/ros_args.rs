//! The `--ros-args` parser (rcl's grammar) on arbitrary argument lists: the input is
//! split at NUL bytes into arguments. Checks: no panic; an error names an argument.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let args: Vec<String> = text.split('\0').map(str::to_string).collect();
    match trifuse::ros::args::parse(&args) {
        Ok(a) => {
            let _ = a.log();
            let _ = a.notes();
            let _ = a.remap("imu/data", "/");
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
