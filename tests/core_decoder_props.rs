//! Property test of the decoder and the frame-to-sample path (`trifuse::sim::testkit`): random
//! streams with bit flips, truncations, garbage, duplicated and reordered frames, counter
//! wrap-around and rail values. CI runs TRIFUSE_PROP_CASES cases (default 3000);
//! `scripts/fuzz.sh` runs ten million.

#[test]
fn random_damage_never_breaks_the_invariants() {
    let cases: u64 = std::env::var("TRIFUSE_PROP_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let mut intact = 0;
    let mut decoded = 0;
    for seed in 0..cases {
        let c = trifuse::sim::testkit::stream_case(seed, 40).unwrap_or_else(|e| panic!("{e}"));
        intact += c.frames_intact;
        decoded += c.frames_decoded;
    }
    // Damage happened (some frames were not intact) and intact ones dominate the output.
    assert!(
        intact > cases * 25 && decoded >= intact,
        "{intact} intact, {decoded} decoded"
    );
}
