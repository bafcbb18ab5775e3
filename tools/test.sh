#!/usr/bin/env bash
# Install what is missing, build, and run every test (CTest prints its summary).
# Usage: tools/test.sh [ctest arguments...]   e.g. tools/test.sh -L unit
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh --with net   # net: tshark, for the RTPS capture test
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)"
# The independent clients the tests use (tests/js/package.json: MCAP readers from npm), pinned by
# tests/js/package-lock.json, installed into build/js (only the npm registry is contacted).
if [ ! -f build/js/package-lock.json ] || ! cmp -s tests/js/package-lock.json build/js/package-lock.json ||
   [ ! -d build/js/node_modules ]; then
  mkdir -p build/js
  cp tests/js/package.json tests/js/package-lock.json build/js/
  npm ci --prefix build/js --no-audit --no-fund --loglevel=error
fi
cd build
ctest --output-on-failure -j2 --timeout 900 "$@"
