#!/usr/bin/env bash
# The main job: install what is missing, build, fly the paper mission on the distributed
# system (every service its own process, loopback-only DDS), and plot it.
# Usage: tools/run-mission.sh [OUT_DIR] [extra `tandem run` options, e.g. --dds cyclonedds]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/paper-mission}"
[ $# -gt 0 ] && shift
tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)" --target tandem_system
build/bin/tandem run --scenario scenarios/paper-mission.yaml --out "$out" "$@"
tools/plot "$out"
echo "outputs: $out/trajectory.csv $out/summary.json $out/figures/"
