#!/usr/bin/env bash
# The POSIX firmware built with AddressSanitizer + UndefinedBehaviorSanitizer (build/asan,
# gcc, every error fatal) under the tests that drive the real executables: the whole
# hil_tests suite on the posix target, and the host tests of stride_fw (link end to end,
# lockstep simulation and its faults, model files) and stride_dxl_probe (bus driver against
# the mock servos). The executables are chosen with
# STRIDE_POSIX_DIR / STRIDE_FW (stride.native); the sanitizers write their reports under
# build/asan/reports/, and any report fails the run even when the test itself passed.
# Usage: scripts/asan_tests.sh [PYTEST ARGS...]   (default: the tests listed below, then
# hil_tests --target posix)
set -euo pipefail
cd "$(dirname "$0")/.."
B=build/asan
JOBS=${JOBS:-2}
if [ ! -f "$B/CMakeCache.txt" ]; then
  cmake -S firmware -B "$B" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSTRIDE_SANITIZE=ON >/dev/null
fi
cmake --build "$B" --target stride_fw stride_dxl_probe stride_link_echo -j "$JOBS" -- --no-print-directory 2>&1 \
  | { grep -v "^\[\|^--\|Built target\|Scanning\|Consolidate" || true; }
rm -rf "$B/reports" && mkdir -p "$B/reports"
export STRIDE_POSIX_DIR=$PWD/$B/ports/posix
export STRIDE_FW=$STRIDE_POSIX_DIR/stride_fw            # also what hil_tests takes (or --fw)
export STRIDE_BUILD=${STRIDE_BUILD:-$PWD/build/host}   # libstride.so for ctypes stays the plain build
export ASAN_OPTIONS=log_path=$PWD/$B/reports/asan:abort_on_error=1:detect_leaks=1
export UBSAN_OPTIONS=log_path=$PWD/$B/reports/ubsan:print_stacktrace=1:halt_on_error=1
rc=0
if [ $# -eq 0 ]; then
  # the link endpoint alone (stride_link_echo, test_link_e2e.py) is left to the plain build
  # and the fuzzers: its cost here bought nothing the firmware runs below do not cover
  .venv/bin/python -m pytest -q -p no:cacheprovider host/tests/test_link_firmware.py host/tests/test_dxl_firmware.py \
    host/tests/test_sim_lockstep.py host/tests/test_posix_model_file.py host/tests/test_sim_faults.py \
    -k "not test_garbage_at_link_rate and not test_every_scenario_sends_only_goals" || rc=$?
  # the hardware-in-the-loop suite on the posix target (it takes the firmware from $STRIDE_FW)
  .venv/bin/python -m pytest -q -p no:cacheprovider hil_tests --target posix || rc=$?
else
  .venv/bin/python -m pytest -q -p no:cacheprovider "$@" || rc=$?
fi
if [ -n "$(ls -A "$B/reports")" ]; then
  echo "asan_tests: sanitizer reports from the firmware executables:"
  for f in "$B"/reports/*; do echo "--- $f"; head -40 "$f"; done
  exit 1
fi
exit $rc
