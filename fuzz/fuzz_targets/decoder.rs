//! The wire decoder and the frame-to-output pipeline on arbitrary bytes.
//! Checks: no panic; the frames do not depend on how the stream is split (the first
//! byte picks a split length); the counters add up (frames and v2 replies); every output
//! is finite, whatever the replies in the stream set the range and rate to.
#![no_main]
use libfuzzer_sys::fuzz_target;
use trifuse::core::pipeline::{Pipeline, PipelineConfig};
use trifuse::core::wire::{Decoder, Event};

fuzz_target!(|data: &[u8]| {
    let Some((&split, stream)) = data.split_first() else {
        return;
    };
    let whole: Vec<_> = Decoder::new().push(stream).collect();
    let mut d = Decoder::new();
    let mut parts = Vec::new();
    for chunk in stream.chunks(usize::from(split) + 1) {
        parts.extend(d.push(chunk));
    }
    assert_eq!(whole, parts, "frames depend on the split");
    let s = d.stats();
    let frames = parts.iter().filter(|e| matches!(e, Event::Frame(_))).count();
    assert_eq!(s.frames_ok, frames as u64);
    assert_eq!(s.replies, (parts.len() - frames) as u64);
    assert_eq!(s.bytes_in, stream.len() as u64);
    assert!(s.skipped_bytes <= s.bytes_in);

    let mut p = Pipeline::new(PipelineConfig::default());
    let mut t = 1.0;
    for chunk in stream.chunks(usize::from(split) + 1) {
        t += 0.01;
        p.push_bytes(chunk, t, &mut |o| {
            assert!(o.time.stamp_s.is_finite());
            assert!(o.imu.gyr_rad_s.iter().chain(o.imu.acc_m_s2.iter()).all(|v| v.is_finite()));
            assert!(o.orientation.is_none_or(|q| q.coords.iter().all(|v| v.is_finite())));
            assert!(o.mag.is_none_or(|m| m.mag_t.iter().all(|v| v.is_finite())));
        });
    }
});
