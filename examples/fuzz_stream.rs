//! Long randomised run of `trifuse::sim::testkit::stream_case` on every core.
//! usage: cargo run --release --example fuzz_stream -- [CASES] [FRAMES_PER_CASE]
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cases: u64 = args
        .get(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000_000);
    let frames: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(8);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
    let next = AtomicU64::new(0);
    let bytes = AtomicU64::new(0);
    let decoded = AtomicU64::new(0);
    let start = Instant::now();
    let failed = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| loop {
                    let seed = next.fetch_add(1, Ordering::Relaxed);
                    if seed >= cases {
                        return None;
                    }
                    match trifuse::sim::testkit::stream_case(seed, frames) {
                        Ok(c) => {
                            bytes.fetch_add(c.bytes, Ordering::Relaxed);
                            decoded.fetch_add(c.frames_decoded, Ordering::Relaxed);
                        }
                        Err(e) => return Some(e.to_string()),
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .find_map(|h| h.join().unwrap_or_else(|_| Some("a case panicked".into())))
    });
    let secs = start.elapsed().as_secs_f64();
    match failed {
        Some(e) => {
            eprintln!("fuzz_stream: FAILED: {e}");
            std::process::exit(1);
        }
        None => println!(
            "fuzz_stream: {cases} cases, {} frames decoded, {:.1} MB of stream, {secs:.1} s on {threads} threads: 0 failures",
            decoded.load(Ordering::Relaxed),
            bytes.load(Ordering::Relaxed) as f64 / 1e6
        ),
    }
}
