# Entry points: `make test` (the README's test command), `make demo`,
# `make bench`, `make fuzz`. Each sets itself up on a fresh machine.
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
.DEFAULT_GOAL := test

VENV      := .venv
PY        := $(VENV)/bin/python
PIO       := $(VENV)/bin/pio
PYTHON    ?= python3
FUZZ_RUNS ?= 1000000
# Short bounded fuzz run inside `make test`; `make fuzz` runs the full count.
TEST_FUZZ_RUNS ?= 20000

# PlatformIO: no telemetry, no update checks (nothing may touch the network).
export PLATFORMIO_SETTING_ENABLE_TELEMETRY := no
export PLATFORMIO_SETTING_CHECK_PLATFORMIO_INTERVAL := 3650
export PLATFORMIO_SETTING_CHECK_PRUNE_SYSTEM_THRESHOLD := 0

.PHONY: setup test test-native test-portability test-qemu test-qemu-m4f test-qemu-rv32 test-glue \
        test-fuzz test-py demo bench fuzz clean

build/.apt-stamp: tools/apt-packages.txt tools/setup_apt.sh
	@bash tools/setup_apt.sh
	@mkdir -p build && touch $@

$(VENV)/.stamp: requirements.txt
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt
	@touch $@

setup: build/.apt-stamp $(VENV)/.stamp

test: setup
	@$(MAKE) --no-print-directory test-native
	@$(MAKE) --no-print-directory test-portability
	@$(MAKE) --no-print-directory test-qemu
	@$(MAKE) --no-print-directory test-glue
	@$(MAKE) --no-print-directory test-fuzz
	@$(MAKE) --no-print-directory test-py

# Run without any network where we may (root): proves the build is offline.
NONET := $(shell unshare -n true 2>/dev/null && echo "unshare -n")
test-native:
	$(NONET) $(PIO) test -e native $(PIOFLAGS)

# lib/ compiled for Cortex-M4F, RV32IMC and the ESP32's Xtensa, with size tables.
test-portability:
	bash tools/portability_gate.sh

# The Unity suites on emulated MCUs (QEMU); the M4F run also prints each
# suite's stack high-water mark (full output in build/qemu-m4f.log).
test-qemu: test-qemu-m4f test-qemu-rv32

test-qemu-m4f:
	@mkdir -p build
	$(NONET) $(PIO) test -v -e qemu-m4f $(PIOFLAGS) | tee build/qemu-m4f.log
	@awk '/^Processing test_/ { s = $$2 } /^m4f stack high-water:/ { printf "m4f stack high-water %-22s %6s of %s bytes\n", s, $$4, $$6 }' build/qemu-m4f.log

test-qemu-rv32:
	$(NONET) $(PIO) test -e qemu-rv32 $(PIOFLAGS)

# The ESP32 glue (src/) against declaration-only Arduino-ESP32/ESP-IDF headers.
test-glue:
	bash tools/glue_check.sh

test-fuzz:
	FUZZ_RUNS=$(TEST_FUZZ_RUNS) bash tools/fuzz.sh

test-py:
	$(PY) -m pytest -q hil host_tools tools

demo: setup
	$(PY) -m hil demo

bench: setup
	$(PY) tools/bench.py

fuzz: setup
	FUZZ_RUNS=$(FUZZ_RUNS) bash tools/fuzz.sh

clean:
	rm -rf build .pio/build
