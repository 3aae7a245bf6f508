//! Inputs that the coverage-guided fuzzers (scripts/fuzz.sh, fuzz/fuzz_targets/) found to
//! crash trifuse, kept in tests/data/fuzz/ and named by the parser they reach
//! (`bag_*`, `trial_*`, `params_*`, `calibration_*`, `ros_args_*`, `decoder_*`). Each must
//! now get an answer, a value or an error naming what is wrong, and the checks of its
//! fuzz target must hold.

use std::path::{Path, PathBuf};

fn inputs(prefix: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
        })
        .collect();
    v.sort();
    v
}

/// `bag_huge_record_in_chunk*.mcap`: a chunk whose inner record length was damaged;
/// `bag recover` and the readers allocated that length (7.8e18 bytes) and aborted.
/// `bag_record_length_overflow.mcap`: a length near 2^64 overflowed in the reader.
/// `bag_tiny_chunk_recovered.mcap`: recover wrote a chunk of 44 bytes, shorter than its
/// own header, which the bounded chunk reading then called damaged.
/// `bag_short_attachment.mcap`: an attachment shorter than its lengths made the mcap
/// crate's `parse_record` panic (slice out of range).
#[test]
fn bag_inputs_get_an_answer() {
    let found = inputs("bag_");
    assert!(!found.is_empty());
    let dir = std::env::temp_dir().join(format!("trifuse-fuzzreg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for bag in found {
        let _ = trifuse::bag::info::info(&bag);
        if let Ok(r) = trifuse::bag::reader::BagReader::open(&bag) {
            let _ = r.messages(true);
            let _ = r.channels(true);
        }
        // The streaming reader (replay): an answer for each message, then the end.
        if let Ok(ix) = trifuse::bag::stream::BagIndex::open(&bag) {
            let mut errors = 0;
            for m in ix.stream() {
                errors += usize::from(m.is_err());
            }
            assert!(
                errors <= 1,
                "{}: the stream goes on after an error",
                bag.display()
            );
        }
        let out = dir.join("recovered.mcap");
        let _ = std::fs::remove_file(&out);
        match trifuse::bag::reader::recover(&bag, &out) {
            Ok((n, _)) => {
                let again = trifuse::bag::reader::BagReader::open(&out).unwrap();
                again
                    .check_complete()
                    .unwrap_or_else(|e| panic!("{}: recovered bag: {e}", bag.display()));
                assert_eq!(again.messages(false).unwrap().len() as u64, n);
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `trial_no_rate.csv`: a damaged rate header and one sample gave a trial of rate 0 Hz.
#[test]
fn trial_inputs_get_an_answer() {
    let found = inputs("trial_");
    assert!(!found.is_empty());
    for f in found {
        match trifuse::offline::trial::load(&f) {
            Ok(t) => assert!(t.rate_hz.is_finite() && t.rate_hz > 0.0, "{}", f.display()),
            Err(e) => assert!(e.to_string().contains("rate"), "{}: {e}", f.display()),
        }
    }
}
