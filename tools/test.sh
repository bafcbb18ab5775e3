#!/usr/bin/env bash
# Install what is missing, build, and run every test (CTest prints its summary).
# Usage: tools/test.sh [ctest arguments...]   e.g. tools/test.sh -L unit
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh --with net   # net: tshark, for the RTPS capture test
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)"
cd build
ctest --output-on-failure -j2 --timeout 900 "$@"
