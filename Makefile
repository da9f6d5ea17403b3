# Stride: the two commands a user runs are `make demo` and `make test`; both set up
# everything they need (Debian packages when missing, .venv from the lock file).
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
BUILD := build/host
JOBS  ?= 2
PYTEST_ARGS ?=
FUZZ_TEST_SECONDS ?= 10

.PHONY: all setup build test test-c test-py test-reliability fuzz demo bench clean models link-codegen firmware hil

all: build

setup:
	@scripts/setup.sh

build: setup firmware
	@cmake -S firmware -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=$(abspath $(PY)) >/dev/null
	@cmake --build $(BUILD) -j $(JOBS) -- --no-print-directory | grep -v "^\[\|Built target\|Scanning\|Consolidate" || true

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)
	STRIDE_BUILD=$(abspath $(BUILD)) $(PY) -m pytest -q host/tests $(PYTEST_ARGS)
	$(MAKE) --no-print-directory hil
	@$(MAKE) --no-print-directory test-reliability

# docs/reliability.md: every fuzz target briefly (regressions replayed first), then the host
# tests that drive the POSIX executables against their ASan + UBSan build.
test-reliability: build
	FUZZ_SECONDS=$(FUZZ_TEST_SECONDS) FUZZ_JOBS=$(JOBS) scripts/fuzz.sh
	STRIDE_BUILD=$(abspath $(BUILD)) JOBS=$(JOBS) scripts/asan_tests.sh

# Fuzz every target for FUZZ_SECONDS (default 300) each, FUZZ_JOBS (default 2) at a time.
fuzz: build
	@scripts/fuzz.sh

# The hardware-in-the-loop suite on the POSIX build and on the STM32F4 image in QEMU (for a
# real board: .venv/bin/pytest hil_tests --target serial:/dev/ttyACM0, see docs/hardware.md).
hil: build
	STRIDE_BUILD=$(abspath $(BUILD)) $(PY) -m pytest -q -p no:cacheprovider hil_tests --target posix
	STRIDE_BUILD=$(abspath $(BUILD)) $(PY) -m pytest -q -p no:cacheprovider hil_tests --target qemu

test-c: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

test-py: build
	STRIDE_BUILD=$(abspath $(BUILD)) $(PY) -m pytest -q host/tests $(PYTEST_ARGS)

demo: build
	STRIDE_BUILD=$(abspath $(BUILD)) $(VENV)/bin/stride demo

bench: build
	STRIDE_BUILD=$(abspath $(BUILD)) $(PY) -m stride.bench

# The STM32F4 image (Cortex-M4F, hard float): build/stm32f4/stride_fw.elf, .bin and .map.
firmware: setup
	@set -o pipefail; $(MAKE) --no-print-directory -s -C firmware/ports/stm32f4 OUT=$(abspath build/stm32f4) -j $(JOBS) | { grep -v "^arm-none-eabi" || true; }

# Regenerate the committed model tables from models/*/ (a test checks they are current).
models: setup
	@for d in models/*/; do $(VENV)/bin/stride model compile $$d || exit 1; done

# Regenerate the firmware's link codec from firmware/protocol/stride.dbc (a test checks it is current).
link-codegen: setup
	@$(VENV)/bin/stride link codegen

clean:
	rm -rf build out
