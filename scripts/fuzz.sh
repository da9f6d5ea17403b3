#!/usr/bin/env bash
# Build the libFuzzer targets (firmware/fuzz, clang, ASan + UBSan) in build/fuzz, replay every
# kept regression input (firmware/fuzz/regressions/<target>/), then fuzz each target for
# FUZZ_SECONDS (default 300) from its committed seeds (firmware/fuzz/corpus/<target>/),
# FUZZ_JOBS (default 2) at a time. New inputs go to build/fuzz/work/<target>/ (not committed);
# a crash leaves build/fuzz/artifacts/<target>-crash-* and fails the run.
# Usage: scripts/fuzz.sh [TARGET...]   (default: every fuzz_*.c)
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${FUZZ_SECONDS:-300}
JOBS=${FUZZ_JOBS:-2}
B=build/fuzz
if [ ! -f "$B/CMakeCache.txt" ]; then
  CC=clang cmake -S firmware -B "$B" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSTRIDE_FUZZ=ON >/dev/null
fi
cmake --build "$B" --target fuzz_targets -j "$JOBS" -- --no-print-directory 2>&1 | { grep -v "^\[\|^--\|Built target\|Scanning\|Consolidate" || true; }
if [ $# -gt 0 ]; then targets=("$@"); else
  targets=(); for f in firmware/fuzz/fuzz_*.c; do targets+=("$(basename "$f" .c)"); done
fi
mkdir -p "$B/artifacts" "$B/logs"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

run_one() {
  local t=$1 exe="$B/fuzz/$1" log="$B/logs/$1.log" max_len=4096
  case $t in fuzz_model*) max_len=20000 ;; esac
  local reg=firmware/fuzz/regressions/$t
  if [ -d "$reg" ] && [ -n "$(ls -A "$reg")" ]; then
    if ! "$exe" "$reg"/* >"$log" 2>&1; then
      echo "FAIL $t: a kept regression input crashes again (see $log)"; tail -30 "$log"; return 1
    fi
  fi
  mkdir -p "$B/work/$t"
  if "$exe" -max_total_time="$SECONDS_EACH" -timeout=10 -seed=1 -max_len=$max_len -print_final_stats=1 \
       -artifact_prefix="$B/artifacts/$t-" "$B/work/$t" "firmware/fuzz/corpus/$t" >"$log" 2>&1; then
    echo "ok   $t: $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$') inputs in ${SECONDS_EACH}s, $(grep -c . <(ls "$B/work/$t")) in its corpus"
  else
    echo "FAIL $t (log $log): keep the input as a regression once fixed:"
    echo "     cp $B/artifacts/$t-crash-* firmware/fuzz/regressions/$t/"
    grep -E "ERROR|runtime error|property failed|SUMMARY|artifact" "$log" | head -8
    return 1
  fi
}
export -f run_one
export B SECONDS_EACH
printf '%s\n' "${targets[@]}" | xargs -P "$JOBS" -I{} bash -c 'run_one {}'
