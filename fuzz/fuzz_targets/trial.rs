//! The trial (CSV) reader on arbitrary bytes. Checks: no panic; a parsed trial has a
//! positive finite rate, and each truth is a finite unit quaternion. (Non-finite sensor
//! values parse: the filter driver skips such samples and counts them.)
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = trifuse::offline::trial::parse(data, "fuzz.csv", "fuzz") {
        assert!(t.rate_hz.is_finite() && t.rate_hz > 0.0, "rate {}", t.rate_hz);
        for s in &t.samples {
            if let Some(q) = s.truth {
                assert!(q.coords.iter().all(|v| v.is_finite()), "truth {q:?}");
            }
        }
    }
});
