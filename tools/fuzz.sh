#!/usr/bin/env bash
# Build the libFuzzer targets with clang in their own tree and run them on copies of their seed
# corpora (tests/fuzz/corpus/<target>/); fails if a target crashes, hangs or leaks.
# Usage: tools/fuzz.sh (--target NAME | --all | --build-only) [--seconds N] [options]
#   --target NAME      fuzz_params, fuzz_scenario or fuzz_messages (repeatable)
#   --all              every tests/fuzz/fuzz_*.cpp
#   --seconds N        run time per target (default 15; e.g. --all --seconds 600 for a long run)
#   --build-dir DIR    clang build tree (default build/fuzz-build), configured once and reused
#   --jobs N           build parallelism (default 2)
#   --build-only       configure and build, run nothing
#   --no-build         use the tree as it is (CTest: the fuzz_build test built it)
#   --keep-corpus DIR  keep each target's grown corpus in DIR/<target>/ (default: discarded)
#   -- ARGS            passed to every fuzzer (e.g. -- -max_len=8192 -only_ascii=1)
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
build_dir="$root/build/fuzz-build"
seconds=15
jobs=2
build=1
run=1
all=0
keep_corpus=""
targets=()
extra=()

usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "fuzz.sh: $*" >&2; exit 2; }

while [ $# -gt 0 ]; do
  case "$1" in
    --target) [ $# -ge 2 ] || die "--target needs a name"; targets+=("$2"); shift ;;
    --all) all=1 ;;
    --seconds) [ $# -ge 2 ] || die "--seconds needs a number"; seconds="$2"; shift ;;
    --build-dir) [ $# -ge 2 ] || die "--build-dir needs a path"; build_dir="$2"; shift ;;
    --jobs) [ $# -ge 2 ] || die "--jobs needs a number"; jobs="$2"; shift ;;
    --build-only) run=0 ;;
    --no-build) build=0 ;;
    --keep-corpus) [ $# -ge 2 ] || die "--keep-corpus needs a path"; keep_corpus="$2"; shift ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
  shift
done

[[ "$seconds" =~ ^[1-9][0-9]*$ ]] || die "--seconds must be a positive integer, not '$seconds'"
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || die "--jobs must be a positive integer, not '$jobs'"

known=()
for src in "$root"/tests/fuzz/fuzz_*.cpp; do known+=("$(basename "$src" .cpp)"); done
if [ "$all" -eq 1 ]; then targets=("${known[@]}"); fi
if [ "$run" -eq 1 ] && [ ${#targets[@]} -eq 0 ]; then
  die "give --target NAME, --all or --build-only (targets: ${known[*]})"
fi
for t in "${targets[@]}"; do
  [ -f "$root/tests/fuzz/$t.cpp" ] || die "unknown target '$t' (targets: ${known[*]})"
done

if [ "$build" -eq 1 ]; then
  command -v clang++-14 >/dev/null || die "clang++-14 not found: run tools/install-deps.sh"
  # Configure once: later builds re-run CMake by themselves when a CMakeLists.txt changes.
  # The whole project is configured (its find_package calls and targets are needed to define
  # tandem_config and tandem_msgs) but only the fuzz targets and their dependencies are built.
  # TANDEM_BUILD_TESTS=ON because tests/ holds the fuzz targets; no test is built.
  if [ ! -f "$build_dir/CMakeCache.txt" ]; then
    echo "fuzz.sh: configuring $build_dir"
    cmake -S "$root" -B "$build_dir" \
      -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
      -DTANDEM_WITH_FASTDDS=OFF -DTANDEM_WITH_CYCLONEDDS=OFF \
      -DTANDEM_BUILD_TESTS=ON -DTANDEM_BUILD_FUZZERS=ON >/dev/null
  fi
  # -O1 -g without NDEBUG: Eigen's and the library's assertions stay active under the fuzzer.
  echo "fuzz.sh: building the fuzz targets in $build_dir"
  cmake --build "$build_dir" -j"$jobs" --target tandem_fuzzers
fi

[ "$run" -eq 1 ] || exit 0

artifacts="$build_dir/fuzz-artifacts"
mkdir -p "$artifacts"
work="$(mktemp -d "${TMPDIR:-/tmp}/tandem-fuzz.XXXXXX")"
trap 'rm -rf "$work"' EXIT

# Stack traces with symbols; UBSan reports abort (the targets are also built without recovery).
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1:symbolize=1:detect_stack_use_after_return=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

failed=()
for t in "${targets[@]}"; do
  exe="$build_dir/fuzz/$t"
  [ -x "$exe" ] || die "$exe not built (run without --no-build)"
  seeds="$root/tests/fuzz/corpus/$t"
  # The fuzzer writes new inputs into its first corpus directory: a copy keeps the checked-in
  # seeds small and reviewed.
  mkdir -p "$work/$t"
  if [ -d "$seeds" ]; then cp -R "$seeds/." "$work/$t/"; fi
  # Keys and YAML tokens that mutations of single bytes would take long to assemble.
  dict=()
  if [ -f "$root/tests/fuzz/$t.dict" ]; then dict=(-dict="$root/tests/fuzz/$t.dict"); fi
  echo "fuzz.sh: $t for ${seconds} s ($(find "$work/$t" -type f | wc -l) seed inputs)"
  touch "$work/$t.start"
  status=0
  "$exe" -max_total_time="$seconds" -timeout=5 -rss_limit_mb=2048 -print_final_stats=1 \
         -artifact_prefix="$artifacts/$t-" ${dict[@]+"${dict[@]}"} ${extra[@]+"${extra[@]}"} \
         "$work/$t" \
         > "$work/$t.log" 2>&1 || status=$?
  if [ "$status" -ne 0 ]; then
    tail -n 80 "$work/$t.log" >&2
    echo "fuzz.sh: $t FAILED (exit $status)" >&2
    find "$artifacts" -name "$t-*" -newer "$work/$t.start" -type f | while read -r input; do
      echo "fuzz.sh: input saved as $input; reproduce with $exe $input" >&2
    done
    failed+=("$t")
  else
    grep -E '^(stat::number_of_executed_units|stat::peak_rss_mb)|Done [0-9]+ runs' "$work/$t.log" \
      | sed "s/^/fuzz.sh: $t: /" || true
  fi
  if [ -n "$keep_corpus" ]; then
    mkdir -p "$keep_corpus/$t"
    cp -R "$work/$t/." "$keep_corpus/$t/"
  fi
done

if [ ${#failed[@]} -ne 0 ]; then
  echo "fuzz.sh: failed: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz.sh: ${targets[*]}: no failures"
