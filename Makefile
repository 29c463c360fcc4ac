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

.PHONY: setup test test-native test-order test-arm test-fuzz test-py demo bench fuzz mutate clean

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
	@$(MAKE) --no-print-directory test-order
	@$(MAKE) --no-print-directory test-arm
	@$(MAKE) --no-print-directory test-fuzz
	@$(MAKE) --no-print-directory test-py

# Run without any network where we may (root): proves the build is offline.
NONET := $(shell unshare -n true 2>/dev/null && echo "unshare -n")
test-native:
	$(NONET) $(PIO) test -e native $(PIOFLAGS)

# Test independence: every Unity suite again with its tests in reverse order
# (the stand-in's UNITY_STANDIN_REVERSE), so no test leans on an earlier one.
test-order:
	$(PY) tools/csuite.py --reverse

test-arm:
	bash tools/portability_gate.sh

test-fuzz:
	FUZZ_RUNS=$(TEST_FUZZ_RUNS) bash tools/fuzz.sh

# pytest in a private network namespace with only loopback up (proves the tests
# need no network; tools/tests/test_netns.py checks the namespace). Where
# `unshare -n` is not allowed (not root), it runs as before, and says so.
PYTEST := $(PY) -m pytest -q hil host_tools tools
test-py:
ifneq ($(NONET),)
	unshare -n sh -c 'ip link set lo up && WALLBOT_NETNS=loopback-only exec $(PYTEST)'
else
	@echo "test-py: unshare -n is not allowed here: pytest runs with the host's network"
	$(PYTEST)
endif

demo: setup
	$(PY) -m hil demo

bench: setup
	$(PY) tools/bench.py

fuzz: setup
	FUZZ_RUNS=$(FUZZ_RUNS) bash tools/fuzz.sh

# Mutation testing (tools/mutate.py; not part of `make test`, it takes long).
# MUTATE_TARGETS="pi_ctrl tension" limits it; MUTATE_MAX=N samples N mutants per C library.
$(VENV)/.mutate-stamp: requirements-mutate.txt $(VENV)/.stamp
	@$(PY) -m pip install -q --disable-pip-version-check -r requirements-mutate.txt
	@touch $@

mutate: setup $(VENV)/.mutate-stamp
	nice -n 19 $(PY) tools/mutate.py

clean:
	rm -rf build .pio/build
