//! The trial (CSV) reader on arbitrary bytes. Checks: no panic; a parsed trial has a
//! positive finite rate and finite samples.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = trifuse::trial::parse(data, "fuzz.csv", "fuzz") {
        assert!(t.rate_hz.is_finite() && t.rate_hz > 0.0, "rate {}", t.rate_hz);
        for s in &t.samples {
            assert!(s.gyr_rad_s.iter().chain(s.acc_m_s2.iter()).all(|v| v.is_finite()));
        }
    }
});
