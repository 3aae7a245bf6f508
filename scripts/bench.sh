#!/usr/bin/env bash
# Benchmarks (issue 8): builds in release, runs the criterion benches (benches/trifuse.rs:
# every stage, and the peer filters vqf-rs, imu-fusion and ahrs on the same data), the
# replay throughput of a long bag on one core, and the live latency/CPU/RSS measurement
# (benches/latency.rs, in a private network namespace) beside the floor (the minimal
# reader benches/floor_reader.c, issue 26), the cost as work grows (scripts/scale.sh) and
# a day of recording (scripts/rss_day.sh, which also writes docs/rss_day.svg). Prints one
# markdown document; docs/benchmarks.md is its latest output:
#   scripts/bench.sh | tee docs/benchmarks.md
# About 22 minutes on 2 cores (plus the first build of the dev-dependencies); 16 GB of
# temporary disk for the day of recording.
set -euo pipefail
cd "$(dirname "$0")/.."
# Everything after this line goes to stderr unless it is the document.
exec 3>&1 1>&2
# One build for everything: with the Zenoh transport (the live run over Zenoh below).
cargo build --release --quiet --features zenoh,security
cargo bench --features zenoh,security --bench trifuse --no-run --quiet
cargo bench --features zenoh,security --bench latency --no-run --quiet
cargo bench --features zenoh,security --bench smoother --no-run --quiet
bin=$PWD/target/release/trifuse
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cc -O2 -Wall -o "$work/floor_reader" benches/floor_reader.c

echo "bench: criterion (about 2 minutes)"
rm -rf target/criterion
cargo bench --features zenoh,security --bench trifuse --quiet >"$work/criterion.txt" 2>&1

echo "bench: replay throughput"
"$bin" demo --no-publish --speed 0 --duration 120 --scenario seed_tilt --seed 3 \
  --record "$work/long.mcap" >"$work/demo.txt" 2>&1
for c in zstd lz4 none; do
  sed "s/bag_compression: zstd/bag_compression: $c/" config/trifuse.yaml >"$work/$c.yaml"
done
# One core (the issue's measure), and two: a compressed recording's chunks are then
# compressed on a thread of their own (bag/mcap_out.rs). The runs are interleaved, three
# rounds over every case, best of 3 each: this machine's speed drifts by up to 2x within
# minutes (docs/profile.md), and a case run three times in a row would carry the drift.
declare -A best
replay_once() { # label, cores (taskset list), extra args...
  local label=$1 cores=$2; shift 2
  rm -f "$work/out.mcap"
  fps=$(taskset -c "$cores" "$bin" replay "$work/long.mcap" "$@" | awk '/processed/ {print $(NF-1)}')
  best[$label]=$(awk -v a="${best[$label]:-0}" -v b="$fps" 'BEGIN {print (b > a) ? b : a}')
}
for _ in 1 2 3; do
  for cores in 0 0,1; do
    replay_once "no_record@$cores" "$cores"
    for c in zstd lz4 none; do
      replay_once "record_$c@$cores" "$cores" --params-file "$work/$c.yaml" --record "$work/out.mcap"
    done
  done
done
for k in "${!best[@]}"; do echo "$k ${best[$k]}"; done >"$work/replay.txt"

echo "bench: live latency, CPU and RSS (25 s)"
cargo bench --features zenoh,security --bench latency --quiet -- 20 >"$work/latency.txt" 2>&1 || {
  cat "$work/latency.txt"; exit 1; }
echo "bench: the floor: the minimal reader on the same stream (25 s)"
TRIFUSE_LATENCY_FLOOR="$work/floor_reader" \
  cargo bench --features zenoh,security --bench latency --quiet -- 20 >"$work/latency_floor.txt" 2>&1 || {
  cat "$work/latency_floor.txt"; exit 1; }
echo "bench: the same over Zenoh (this process is the router and the subscriber; 25 s)"
TRIFUSE_LATENCY_ZENOH=1 \
  cargo bench --features zenoh,security --bench latency --quiet -- 20 >"$work/latency_zenoh.txt" 2>&1 || {
  cat "$work/latency_zenoh.txt"; exit 1; }
echo "bench: the same under SROS2 (DDS Security: keystore by trifuse security, both ends secured; 25 s)"
TRIFUSE_LATENCY_SECURE=1 \
  cargo bench --features zenoh,security --bench latency --quiet -- 20 >"$work/latency_secure.txt" 2>&1 || {
  cat "$work/latency_secure.txt"; exit 1; }
echo "bench: the same with the Foxglove live view: no client, one reading client, one client that reads nothing (3 x 25 s)"
TRIFUSE_LATENCY_ARGS="--foxglove 127.0.0.1:18765" \
  cargo bench --features zenoh,security --bench latency --quiet -- 20 >"$work/latency_view.txt" 2>&1 || {
  cat "$work/latency_view.txt"; exit 1; }
TRIFUSE_LATENCY_ARGS="--foxglove 127.0.0.1:18765" TRIFUSE_LATENCY_FOXGLOVE=ws://127.0.0.1:18765 \
  cargo bench --features zenoh,security --bench latency --quiet -- 20 >"$work/latency_foxglove.txt" 2>&1 || {
  cat "$work/latency_foxglove.txt"; exit 1; }
TRIFUSE_LATENCY_ARGS="--foxglove 127.0.0.1:18765" TRIFUSE_LATENCY_FOXGLOVE=ws://127.0.0.1:18765 \
  TRIFUSE_LATENCY_FOXGLOVE_STALL=1 \
  cargo bench --features zenoh,security --bench latency --quiet -- 20 >"$work/latency_stall.txt" 2>&1 || {
  cat "$work/latency_stall.txt"; exit 1; }

echo "bench: offline smoother over 1 h at 819.2 Hz (one core)"
taskset -c 0 cargo bench --features zenoh,security --bench smoother --quiet -- 1 >"$work/smoother.txt" 2>&1 || {
  cat "$work/smoother.txt"; exit 1; }

echo "bench: cost as work grows (scripts/scale.sh, about 4 minutes)"
scripts/scale.sh >"$work/scale.md"
echo "bench: a day of recording (scripts/rss_day.sh, about 12 minutes)"
scripts/rss_day.sh 24 docs/rss_day.svg >"$work/day.md"

cpu=$(awk -F: '/model name/ {gsub(/^ +/, "", $2); print $2; exit}' /proc/cpuinfo)
python3 - "$work" "$cpu" "$(nproc)" "$(rustc --version)" "$(date -u +%Y-%m-%d)" <<'EOF' >&3
import json, os, sys
work, cpu, cores, rustc, day = sys.argv[1:6]
root = "target/criterion"

def bench(group, bid):
    d = os.path.join(root, group, bid, "new")
    est = json.load(open(os.path.join(d, "estimates.json")))
    meta = json.load(open(os.path.join(d, "benchmark.json")))
    thr = meta["throughput"]
    n = thr.get("Elements") or thr.get("Bytes")
    return est["mean"]["point_estimate"] / n, "Bytes" in thr, n

print("# Benchmarks\n")
print(f"Latest output of `scripts/bench.sh` ({day}); machine: {cpu}, {cores} cores, {rustc}.")
print("Criterion means (2 s per benchmark); every filter runs the same 14 747 samples of the")
print("virtual board's seed scenario (819.2 Hz). \"9D\" feeds a magnetometer sample with every")
print("gyro/accelerometer sample, to every filter (the peers' `update(gyr, acc, mag)`).\n")

print("## Stages\n")
print("| stage | ns per item | items/s | note |")
print("|---|---|---|---|")
ns, _, n = bench("decoder", "wire_bytes")
per_frame = ns * 41
print(f"| wire decoder (COBS + CRC + parse) | {per_frame:.1f} per frame | {1e9 / per_frame:,.0f} frames/s | {1e3 / ns:,.0f} MB/s of stream |")
for b, label in [("ours", "CRC-16 of a frame (37 bytes): ours, sliced by 16/8/4/1"),
                 ("crc_crate_slice16", "CRC-16 of a frame: the `crc` crate 3, slice-by-16"),
                 ("bitwise", "CRC-16 of a frame: bitwise (the firmware's loop)")]:
    ns, _, _ = bench("crc16", b)
    print(f"| {label} | {ns * 37:.1f} per frame | {1e9 / (ns * 37):,.0f} frames/s | {1e3 / ns:,.0f} MB/s |")
for g, b, label in [
    ("board_model", "imu_and_mag", "board model (raw -> SI, axes)"),
    ("pipeline", "to_messages", "pipeline: bytes -> fused -> ROS messages"),
    ("pipeline", "to_cdr", "pipeline: bytes -> ... -> CDR (data_raw, data, mag)"),
    ("pipeline", "to_mcap_zstd", "pipeline: ... -> MCAP, zstd chunks (as replay --record)"),
    ("pipeline", "to_mcap_none", "pipeline: ... -> MCAP, uncompressed chunks"),
]:
    ns, _, _ = bench(g, b)
    print(f"| {label} | {ns:.1f} per frame | {1e9 / ns:,.0f} frames/s | |")
for b, label in [("imu", "sensor_msgs/Imu"), ("magnetic_field", "sensor_msgs/MagneticField"),
                 ("diagnostic_array", "diagnostic_msgs/DiagnosticArray")]:
    ns, _, _ = bench("cdr", b)
    print(f"| CDR encode {label} | {ns:.1f} per message | {1e9 / ns:,.0f} msgs/s | |")
for b, label in [("imu_zstd", "zstd"), ("imu_lz4", "lz4"), ("imu_none", "none")]:
    ns, _, _ = bench("mcap_write", b)
    crate_ns, _, _ = bench("mcap_write", "crate_" + b)
    print(f"| MCAP write of one Imu message, {label} | {ns:.1f} per message | {1e9 / ns:,.0f} msgs/s | ours (bag/mcap_out.rs) |")
    print(f"| the same with the mcap crate 0.26, used well | {crate_ns:.1f} per message | {1e9 / crate_ns:,.0f} msgs/s | ours is {crate_ns / ns:.2f}x as fast |")

filters = ["trifuse_complementary", "trifuse_kalman", "vqf_rs", "imu_fusion", "ahrs_madgwick", "ahrs_mahony"]
names = {"trifuse_complementary": "trifuse complementary (seed)", "trifuse_kalman": "trifuse Kalman (MEKF)",
         "vqf_rs": "vqf-rs 0.3 (VQF)", "imu_fusion": "imu-fusion 0.2 (x-io Fusion, f32)",
         "ahrs_madgwick": "ahrs 0.8 Madgwick", "ahrs_mahony": "ahrs 0.8 Mahony"}
for group, title in [("filter_9d", "9D (gyro + accelerometer + magnetometer)"), ("filter_6d", "6D (gyro + accelerometer)")]:
    print(f"\n## Filter update, {title}\n")
    print("| filter | ns per update | updates/s | vqf-rs time / this time |")
    print("|---|---|---|---|")
    vqf, _, _ = bench(group, "vqf_rs")
    for f in filters:
        ns, _, _ = bench(group, f)
        print(f"| {names[f]} | {ns:.1f} | {1e9 / ns:,.0f} | {vqf / ns:.2f} |")

print("\n## End to end\n")
rep = dict(l.split() for l in open(os.path.join(work, "replay.txt")))
print("Replay of a 120 s bag (98 304 frames) on one core (`taskset -c 0 trifuse replay`), the")
print("processing loop, which since session 10 streams the bag: reading and decompressing it")
print("are included (until then it was read beforehand and not counted); best of 3. Beside it")
print("the same on two cores (`taskset -c 0,1`), where a compressed recording's chunks are")
print("compressed on a thread of their own (since session 19, `bag/mcap_out.rs`).\n")
print("| replay | frames/s, one core | ns per frame | frames/s, two cores |")
print("|---|---|---|---|")
for k, label in [("no_record", "decode -> fuse -> CDR -> golden comparison"),
                 ("record_zstd", "... + MCAP write, zstd level 1 (default bag_compression)"),
                 ("record_lz4", "... + MCAP write, lz4"),
                 ("record_none", "... + MCAP write, uncompressed")]:
    fps, two = float(rep[k + "@0"]), float(rep[k + "@0,1"])
    print(f"| {label} | {fps:,.0f} | {1e9 / fps:.0f} | {two:,.0f} |")
lat = next(l for l in open(os.path.join(work, "latency.txt")) if l.startswith("LATENCY"))
v = dict(kv.split("=") for kv in lat.split()[1:])
print("\nLive: the virtual board writes 16 384 frames, one at a time at 819.2 frames/s, into a")
print("pseudo-terminal; `trifuse run` publishes; a ros2-client subscriber in the same private")
print("network namespace takes `imu/data_raw`. Latency = arrival - last byte written (a pty has")
print("no line time; a 460800-baud line adds 0.89 ms before the last byte is in).\n")
print("| live (benches/latency.rs) | value |")
print("|---|---|")
print(f"| messages matched to frames | {v['matched']} ({v['lost']} missing) |")
print(f"| latency p50 / p99 / max | {float(v['p50_us']):.0f} / {float(v['p99_us']):.0f} / {float(v['max_us']):.0f} us |")
print(f"| CPU of `trifuse run` | {float(v['cpu_pct']):.2f} % of one core |")
print(f"| RSS of `trifuse run` | {float(v['rss_mib']):.1f} MiB (peak {float(v['hwm_mib']):.1f} MiB) |")
def lat(name):
    l = next(l for l in open(os.path.join(work, name)) if l.startswith("LATENCY"))
    return dict(kv.split("=") for kv in l.split()[1:])
fl = lat("latency_floor.txt")
print("\nThe floor, in the same run: `benches/floor_reader.c` reads the same pty stream, finds")
print("the frame boundaries and makes one loopback UDP `sendto` per message trifuse publishes")
print("for a frame (two); no decoding, no fusion, no DDS. Same frames, same pacing, same")
print("measurement (arrival of the first datagram of a frame).\n")
print("| live | latency p50 / p99 / max | CPU, % of one core | CPU per frame | RSS |")
print("|---|---|---|---|---|")
zn = lat("latency_zenoh.txt")
sec = lat("latency_secure.txt")
for label, r in [("trifuse run (DDS)", v), ("trifuse run (DDS under SROS2: signed, submessages encrypted)", sec), ("trifuse run (Zenoh, via a router)", zn), ("floor reader (UDP)", fl)]:
    print(f"| {label} | {float(r['p50_us']):.0f} / {float(r['p99_us']):.0f} / {float(r['max_us']):.0f} us | {float(r['cpu_pct']):.2f} % | {float(r['cpu_pct']) / 100 / 819.2 * 1e6:.1f} us | {float(r['rss_mib']):.1f} MiB |")
ratio = float(v["cpu_pct"]) / float(fl["cpu_pct"])
print(f"\ntrifuse takes {ratio:.2f}x the floor's CPU per frame; its p99 is {float(v['p99_us']) - float(fl['p99_us']):.0f} us above the floor's.")
runs = [("no view", v), ("view, no client", lat("latency_view.txt")),
        ("view, one reading client", lat("latency_foxglove.txt")),
        ("view, one client that reads nothing", lat("latency_stall.txt"))]
print("\nThe same run with the Foxglove live view (`--foxglove`): without a client, with one")
print("client (Foxglove's npm libraries, `tests/peers/foxglove/client.mjs`, on the same two")
print("cores) subscribed to every channel and decoding the CDR, and with one that subscribes")
print("and then reads nothing:\n")
print("| live | DDS latency p50 / p99 | CPU of `trifuse run` | RSS |")
print("|---|---|---|---|")
for label, r in runs:
    print(f"| {label} | {float(r['p50_us']):.0f} / {float(r['p99_us']):.0f} us | {float(r['cpu_pct']):.2f} % | {float(r['rss_mib']):.1f} MiB |")

sm = next(l for l in open(os.path.join(work, "smoother.txt")) if l.startswith("SMOOTH"))
sv = dict(kv.split("=") for kv in sm.split()[1:])
print("\nOffline smoother (`benches/smoother.rs`, `fusion::smoother`): a synthetic recording of")
print("1 h at 819.2 Hz (a field sample every 33 frames), streamed through the smoother on one")
print("core (`taskset -c 0`), the synthetic data's generation included.\n")
print("| offline smoother | value |")
print("|---|---|")
print(f"| samples | {int(sv['samples']):,} ({float(sv['hours']):.2f} h) |")
print(f"| time | {float(sv['secs']):.2f} s ({float(sv['ns_per_sample']):.0f} ns per sample) |")
print(f"| peak RSS | {float(sv['hwm_mib']):.1f} MiB |")

print(open(os.path.join(work, "scale.md")).read())
print(open(os.path.join(work, "day.md")).read())

print("\n## Targets (issues 8 and 26)\n")
print("| target | measured | |")
print("|---|---|---|")
def target(name, measured, ok):
    print(f"| {name} | {measured} | {'met' if ok else 'MISSED'} |")
nr, rz, rn = float(rep["no_record@0"]), float(rep["record_zstd@0"]), float(rep["record_none@0"])
rz2 = float(rep["record_zstd@0,1"])
dec_ns, _, _ = bench("decoder", "wire_bytes")
target("decoder <= 50 ns per frame (>= 800 MB/s)", f"{dec_ns * 41:.1f} ns, {1e3 / dec_ns:,.0f} MB/s", dec_ns * 41 <= 50)
target("replay >= 1 000 000 frames/s (read the bag, decode, fuse, CDR, compare)", f"{nr:,.0f} frames/s", nr >= 1e6)
target("replay >= 1 000 000 frames/s recording uncompressed", f"{rn:,.0f} frames/s", rn >= 1e6)
target("replay >= 500 000 frames/s recording with the default compression (zstd 1)", f"{rz:,.0f} frames/s", rz >= 5e5)
target("... the same on two cores (compression on its own thread)", f"{rz2:,.0f} frames/s", rz2 >= 5e5)
target("live CPU per frame <= 1.5x the floor's", f"{ratio:.2f}x", ratio <= 1.5)
target("live p99 <= the floor's p99 + 50 us", f"{float(v['p99_us']):.0f} us, floor {float(fl['p99_us']):.0f} us", float(v['p99_us']) <= float(fl['p99_us']) + 50)
vqf9, _, _ = bench("filter_9d", "vqf_rs")
for f in ["trifuse_kalman", "trifuse_complementary"]:
    ns, _, _ = bench("filter_9d", f)
    target(f"9D update <= 500 ns and faster than vqf-rs: {names[f]}", f"{ns:.0f} ns, vqf-rs {vqf9:.0f} ns", ns <= 500 and ns < vqf9)
p99 = float(v["p99_us"])
target("latency p99 <= 200 us beyond the line time", f"{p99:.0f} us", p99 <= 200)
cpu = float(v["cpu_pct"])
target("<= 2 % of one core at 819.2 frames/s", f"{cpu:.2f} %", cpu <= 2)
hwm = float(v["hwm_mib"])
target("<= 30 MiB RSS at 819.2 frames/s", f"{hwm:.1f} MiB peak", hwm <= 30)
smt = float(sv["secs"])
target("offline smoother: 1 h at 819.2 Hz in < 60 s on one core, bounded memory", f"{smt:.1f} s, {float(sv['hwm_mib']):.1f} MiB peak", smt < 60)
k9, _, _ = bench("filter_9d", "trifuse_kalman")
target("9D Kalman update >= 1.5x as fast as vqf-rs (same run)", f"{vqf9 / k9:.2f}x", vqf9 / k9 >= 1.5)
none_ns, _, _ = bench("mcap_write", "imu_none")
crate_none_ns, _, _ = bench("mcap_write", "crate_imu_none")
target("own MCAP writer >= 2x the mcap crate used well (uncompressed, issue 26.3)", f"{crate_none_ns / none_ns:.2f}x", crate_none_ns / none_ns >= 2)
if rn < 1e6:
    print(f"\nThe MCAP write: our writer takes {none_ns:.0f} ns per message into an uncompressed chunk")
    print(f"(the mcap crate took {crate_none_ns:.0f}); a replay records about 3.3 messages per frame")
    print("(imu/data_raw, imu/data, ground truth, the serial chunk of every 4th frame, imu/mag every")
    print(f"33rd), about {3.3 * none_ns:.0f} ns per frame, while everything before it takes {1e9 / nr:.0f} ns: the")
    print("1 M frames/s target is out of reach on this machine before any recording (docs/profile.md).")
# Where the time goes (perf, strace): hand-written, kept beside this output.
print()
print(open("docs/profile.md").read().rstrip())
EOF
