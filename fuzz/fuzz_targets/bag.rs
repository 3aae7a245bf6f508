//! The bag reader, the streaming reader (replay), `info` and `recover` on arbitrary
//! bytes (seeded with the library's bags, so the mutations are mostly damaged real
//! bags). Checks: no panic; the stream ends after its first error; recover writes a bag
//! that opens again and holds as many messages as it reported.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use trifuse::bag::reader::{recover, BagReader};

fn scratch(name: &str) -> PathBuf {
    // tmpfs where there is one: a file per run, written and read back each input.
    let dir = if std::path::Path::new("/dev/shm").is_dir() { "/dev/shm" } else { "/tmp" };
    PathBuf::from(dir).join(format!("trifuse-fuzz-{}-{name}.mcap", std::process::id()))
}

fuzz_target!(|data: &[u8]| {
    let input = scratch("in");
    let output = scratch("out");
    if std::fs::write(&input, data).is_err() {
        return;
    }
    if let Ok(r) = BagReader::open(&input) {
        let _ = r.check_complete();
        let _ = r.metadata();
        let _ = r.channels(true);
        let _ = r.channels(false);
        let _ = r.messages(false);
        let _ = r.messages(true);
    }
    if let Ok(ix) = trifuse::bag::stream::BagIndex::open(&input) {
        let mut s = ix.stream();
        while let Some(m) = s.next_message() {
            if m.is_err() {
                assert!(s.next_message().is_none(), "the stream goes on after an error");
                break;
            }
        }
    }
    let _ = trifuse::bag::info::info(&input);
    if let Ok((n, _damaged)) = recover(&input, &output) {
        let again = BagReader::open(&output).expect("a recovered bag opens");
        again.check_complete().expect("a recovered bag is complete");
        let msgs = again.messages(false).expect("a recovered bag reads");
        assert_eq!(msgs.len() as u64, n, "recover's count");
    }
    let _ = std::fs::remove_file(&output);
});
