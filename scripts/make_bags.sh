#!/usr/bin/env bash
# Regenerates the bag library in bags/ from the virtual board, through the real serial
# path: virtual board -> pseudo-terminal -> trifuse's serial edge -> pipeline -> bag
# (`trifuse demo --no-publish`, so no DDS participant is opened). Seeded: the sensor data
# is the same on every run; only the host receive times differ.
# Usage: scripts/make_bags.sh   (about 2 minutes: the board runs in real time)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/trifuse

# The library is recorded with the seed's complementary filter: the Kalman filter's
# full covariance on every imu/data message does not compress, and would push each bag
# over its 2 MiB budget. One shorter bag (kalman_tilt) records the default filter, so
# golden replay covers both.
comp=$(mktemp); trap 'rm -f "$comp"' EXIT
printf '/**:\n  ros__parameters:\n    filter: complementary\n' >"$comp"
# name            scenario          seconds seed  extra
bags=(
  "standstill       standstill        15      11"
  "seed_tilt        seed_tilt_quick   14.0    12"
  "fast_rotation    fast_rotation     13      13"
  "shaking          shaking           14      14"
  "mag_disturbance  mag_disturbance   13      15"
  "temperature_ramp temperature_ramp  14      16"
  "corrupted_link   seed_tilt_quick   12      17    --corrupt"
  "kalman_tilt      seed_tilt_quick   9       18    kalman"
)
for spec in "${bags[@]}"; do
  read -r name scenario secs seed extra <<<"$spec"
  rm -rf "bags/$name"
  params=(--params-file "$comp")
  if [ "$extra" = kalman ]; then params=(); extra=; fi
  # shellcheck disable=SC2086
  "$bin" demo --no-publish --scenario "$scenario" --duration "$secs" --seed "$seed" "${params[@]}" $extra --record "bags/$name" | sed "s/^/$name: /"
  size=$(du -b "bags/$name"/*.mcap | cut -f1)
  if [ "$size" -gt $((2 * 1024 * 1024)) ]; then
    echo "bags/$name is $size bytes, over the 2 MiB budget" >&2
    exit 1
  fi
done
du -h bags/*/
