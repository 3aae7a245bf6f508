#!/usr/bin/env bash
# Runs every test of trifuse. On a fresh machine it first installs what the tests need:
# Debian packages (util-linux for unshare, iproute2 for the private network namespace,
# the AVR toolchain and simavr, Fast DDS for the C++ peer)
# and a Python venv with the interop peers (tests/peers/requirements.txt).
# Usage: scripts/test.sh        (CI: .ci/run calls this)
set -euo pipefail
cd "$(dirname "$0")/.."

# Each stage with the time since the script started, so a run's log shows what takes long.
log() { printf '== [%d:%02d] %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*"; }

# --- Debian packages -------------------------------------------------------------------
need=()
command -v unshare >/dev/null || need+=(util-linux)
# systemd-analyze rates and verifies the service unit (tests/app_service_unit.rs).
command -v systemd-analyze >/dev/null || need+=(systemd)
command -v ip >/dev/null || need+=(iproute2)
# nsenter (util-linux) joins the second namespace of the two-host test; openssl makes
# the Zenoh TLS certificates (tests/zenoh_peers.rs).
command -v nsenter >/dev/null || need+=(util-linux)
command -v openssl >/dev/null || need+=(openssl)
command -v cc >/dev/null || need+=(gcc)   # zstd for the MCAP writer is built from C
command -v make >/dev/null || need+=(make)
# Firmware: AVR toolchain, and simavr for the firmware-in-the-loop test.
command -v avr-gcc >/dev/null || need+=(gcc-avr)
[ -f /usr/lib/avr/include/avr/io.h ] || need+=(avr-libc)
command -v pkg-config >/dev/null || need+=(pkg-config)
# OpenSSL's headers: DDS Security (cargo feature `security`) links the system's OpenSSL.
[ -f /usr/include/openssl/ssl.h ] || need+=(libssl-dev)
[ -f /usr/include/simavr/sim_avr.h ] || need+=(simavr libsimavr-dev)
[ -f /usr/include/libelf.h ] || [ -f /usr/include/libelf/libelf.h ] || need+=(libelf-dev)
# Fast DDS (eProsima, rmw_fastrtps's DDS) for the C++ interop peer, built by the test.
command -v g++ >/dev/null || need+=(g++)
[ -f /usr/include/fastdds/dds/domain/DomainParticipantFactory.hpp ] || need+=(libfastrtps-dev)
# Cyclone DDS 0.10 C with its security plugins, and idlc, for the secured Cyclone peer
# (tests/ros_security.rs).
[ -f /usr/include/dds/dds.h ] || need+=(cyclonedds-dev)
command -v idlc >/dev/null || need+=(cyclonedds-tools)
if ((${#need[@]})); then
  log "installing ${need[*]}"
  if [ "$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq "${need[@]}"
  else sudo apt-get update -qq && sudo apt-get install -y -qq "${need[@]}"; fi
fi

# --- Python peers ----------------------------------------------------------------------
if ! .venv/bin/python -c 'import cyclonedds, mcap, mcap_ros2, vqf, colcon_core, colcon_ros_cargo, zenoh' 2>/dev/null; then
  log "creating .venv with the interop peers"
  python3 -m venv .venv
  # `python -m pip`: a venv moved after its creation keeps a working python, not pip's shebang.
  .venv/bin/python -m pip install -q --disable-pip-version-check -r tests/peers/requirements.txt
fi
export TRIFUSE_PYTHON="$PWD/.venv/bin/python"
# Real ROS 2 (rclpy on rmw_fastrtps_cpp, PyPI wheels), one venv per distribution: both
# install the module `rclpy` (tests/ros_rclpy.rs).
for distro in jazzy kilted; do
  if ! ".venv-$distro/bin/python" -c 'import rclpy, sensor_msgs, std_srvs, rcl_interfaces' 2>/dev/null; then
    log "creating .venv-$distro with rclpy ($distro)"
    rm -rf ".venv-$distro"
    python3 -m venv ".venv-$distro"
    ".venv-$distro/bin/python" -m pip install -q --disable-pip-version-check -r "tests/peers/rclpy-$distro.txt"
  fi
done
export TRIFUSE_RCLPY_JAZZY="$PWD/.venv-jazzy/bin/python"
export TRIFUSE_RCLPY_KILTED="$PWD/.venv-kilted/bin/python"

# --- Foxglove client (npm) -------------------------------------------------------------
# Foxglove's own client libraries for the live-view test (tests/app_foxglove.rs) and its
# MCAP readers (@mcap/core, tests/bag_readers.rs), pinned
# by tests/peers/foxglove/package-lock.json; Node.js and npm come with the machine.
command -v node >/dev/null || { echo "test.sh: node (Node.js) is needed for tests/app_foxglove.rs" >&2; exit 1; }
if [ ! -d tests/peers/foxglove/node_modules/@foxglove/ws-protocol ] || [ ! -d tests/peers/foxglove/node_modules/@mcap/core ]; then
  log "installing the Foxglove client's npm packages"
  (cd tests/peers/foxglove && npm ci --no-audit --no-fund --loglevel=error)
fi

# --- Cargo tools -----------------------------------------------------------------------
# cargo-ament-build: what colcon-ros-cargo calls (tests/ros_colcon.rs); cargo-fuzz: the
# coverage-guided fuzzers (scripts/fuzz.sh). Both build on stable Rust.
command -v cargo-ament-build >/dev/null || { log "installing cargo-ament-build"; cargo install --locked -q cargo-ament-build@0.1.11; }
command -v cargo-fuzz >/dev/null || { log "installing cargo-fuzz"; cargo install --locked -q cargo-fuzz@0.13.2; }

# --- Checks and tests ------------------------------------------------------------------
log "cargo fmt --check"
cargo fmt --all -- --check
# The tests and benches build with the Zenoh transport (cargo feature `zenoh`), one
# build for all; the SROS2 tests add DDS Security (`security`) in a build of their own
# (below); clippy checks both features; the firmware-in-the-loop test (make, below)
# builds the default features, so every configuration compiles.
log "cargo clippy -D warnings (with the zenoh and security features)"
cargo clippy --release --features zenoh,security --all-targets -- -D warnings
log "golden vectors are what scripts/gen_golden.py makes"
python3 scripts/gen_golden.py | diff -u firmware/protocol/golden_v1.txt - \
  || { echo "firmware/protocol/golden_v1.txt is stale: regenerate it" >&2; exit 1; }
python3 scripts/gen_golden.py v2 | diff -u firmware/protocol/golden_v2.txt - \
  || { echo "firmware/protocol/golden_v2.txt is stale: regenerate it" >&2; exit 1; }
log "firmware: build, budget, host tests, firmware in the loop (make -C firmware test)"
make -C firmware test
log "cargo test (unit, integration, and interop in private network namespaces)"
# lib, bin, tests/ and examples (no doc tests: the crate's docs hold no examples).
# The firmware-in-the-loop test ran above, through make.
out=$(mktemp)
bout=$(mktemp)
trap 'rm -f "$out" "$bout"' EXIT
# The colcon build (a fresh build of its own) runs alone, below.
cargo test --release --features zenoh --no-fail-fast --lib --bins --tests --examples -- --include-ignored --skip firmware_in_simavr \
  --skip colcon_build_installs 2>&1 | tee "$out"
log "SROS2 (DDS Security): its own build with the feature \`security\` (tests/ros_security.rs, the keystore's unit tests)"
# A build of its own: the other tests run on the build users get by default (the
# feature is off by default).
cargo test --release --features zenoh,security --no-fail-fast --lib -- ros::keystore ros::policy 2>&1 | tee -a "$out"
cargo test --release --features zenoh,security --no-fail-fast --test ros_security -- --include-ignored 2>&1 | tee -a "$out"
log "benches as smoke tests (criterion runs each benchmark once; the live latency run lasts 2 s)"
# Timing figures come from scripts/bench.sh, not from here.
cargo test --release --features zenoh --bench trifuse --bench latency --bench smoother 2>&1 | tee "$bout"
log "colcon build in a fresh workspace, and the installed node (tests/ros_colcon.rs)"
cargo test --release --features zenoh --test ros_colcon -- --ignored 2>&1 | tee -a "$out"
# 20 s per target keeps the whole run under 45 minutes on a fresh 2-core machine (46.5 with
# 30 s on 2026-12-23); the 10-minute runs are scripts/fuzz.sh 600.
log "coverage-guided fuzzing, 20 s per target (scripts/fuzz.sh; 10-minute figures in docs/reliability.md)"
fout=$(mktemp)
trap 'rm -f "$out" "$bout" "$fout"' EXIT
scripts/fuzz.sh 20 2>&1 | tee "$fout"
# Tests re-executed inside a network namespace print their own result line too; count
# each test binary once (the outer line); each benchmark that ran counts as one test.
benches=$(grep -c -E '^Success|^LATENCY |^SMOOTH ' "$bout" || true)
# Each fuzz target that ran its time without a crash counts as one test (fuzz.sh fails
# the run on any crash, so a red target never reaches this line).
fuzzed=$(grep -c -E '^\| [a-z_]+ \| [0-9]+ \| [0-9]+ .* \| 0 \|$' "$fout" || true)
benches=$((benches + fuzzed))
awk -v b="$benches" '/^     Running /{run=1} /^test result:/{ if (run) { p+=$4; f+=$6; run=0 } }
     END { printf "trifuse tests: %d passed, %d failed\n", p + b, f; exit (f > 0) }' "$out"
