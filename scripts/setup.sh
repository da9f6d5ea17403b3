#!/usr/bin/env bash
# One-shot set-up for a fresh machine: Debian build packages (only when missing) and the
# Python virtual environment in .venv from the pinned lock file. Idempotent and quick when
# nothing changed, so every make target can call it.
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian packages the build and tests need. Extend DEB_PKGS as later layers need them.
# clang, libclang-rt-14-dev (libFuzzer, sanitizer runtimes) and llvm (llvm-symbolizer, for
# readable sanitizer stacks) serve the fuzzing and sanitizer runs of docs/reliability.md.
DEB_PKGS=(cmake make gcc g++ libcmocka-dev python3-venv libosmesa6
          gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm   # the STM32F4 port, run under QEMU
          valgrind                                                    # instruction counts in make bench
          clang libclang-rt-14-dev llvm)
missing=()
for p in "${DEB_PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null || PY=python3
LOCK=host/requirements.lock
STAMP=.venv/.stamp
if [ ! -x .venv/bin/python ] || [ ! -f "$STAMP" ] || ! cmp -s "$LOCK" "$STAMP" || [ host/pyproject.toml -nt "$STAMP" ]; then
  echo "setup: building .venv from $LOCK"
  [ -x .venv/bin/python ] || "$PY" -m venv .venv
  .venv/bin/pip install -q --disable-pip-version-check -r "$LOCK"
  .venv/bin/pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e host 2>/dev/null \
    || .venv/bin/pip install -q --disable-pip-version-check --no-deps -e host
  cp "$LOCK" "$STAMP"
fi
