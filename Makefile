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

.PHONY: setup test test-native test-order test-portability test-qemu test-qemu-m4f test-qemu-rv32 test-glue \
        test-fuzz test-py demo bench docs-tables docs-tables-quick docs-tables-done-when docs-tables-wire-break fuzz mutate clean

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
	@$(MAKE) --no-print-directory test-portability
	@$(MAKE) --no-print-directory test-qemu
	@$(MAKE) --no-print-directory test-glue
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

# Every results table in docs/planner.md and docs/virtual-rig.md, from one campaign on this tree
# (each table then names the commit it measured). Exit 1 of the campaign (some run failed) is a
# result, not an error: the tables show it.
DOCS_CAMPAIGN := build/campaign-docs
docs-tables: setup
	$(PY) -m hil campaign --scenarios reach_goal,follow_trajectory --rig-configs host_tools/rigs/full_scale.toml \
	    host_tools/rigs/mockup.toml host_tools/tests/rigs/wide_wall.toml --seeds 1-3 --jobs 2 \
	    --out $(DOCS_CAMPAIGN) || test $$? -eq 1
	$(PY) -m hil campaign-table $(DOCS_CAMPAIGN) --docs docs/planner.md docs/virtual-rig.md

# The acceptance campaign of issue 13 (full scale, mock-up and 6 generated rigs, seeds 1-10, the
# four closed-loop scenarios: 320 runs, ~1 h on 2 cores), into the per-rig tables of the blocks
# tied to it (dir=build/campaign-done-when in docs/planner.md).
DONE_WHEN_CAMPAIGN := build/campaign-done-when
docs-tables-done-when: setup
	$(PY) -m hil campaign --scenarios reach_goal,follow_trajectory,wire_break,pose_estimation \
	    --rig-configs host_tools/rigs/full_scale.toml host_tools/rigs/mockup.toml --generate 6 --seeds 1-10 \
	    --jobs 2 --out $(DONE_WHEN_CAMPAIGN) || test $$? -eq 1
	$(PY) -m hil campaign-table $(DONE_WHEN_CAMPAIGN) --docs docs/planner.md

# wire_break (quick) on the shipped rigs and 4 generated ones, seeds 1-10: docs/scenarios.md's table.
WIRE_BREAK_CAMPAIGN := build/campaign-wire-break
docs-tables-wire-break: setup
	$(PY) -m hil campaign --scenarios wire_break --rig-configs host_tools/rigs/full_scale.toml \
	    host_tools/rigs/mockup.toml --generate 4 --seeds 1-10 --quick --jobs 2 --out $(WIRE_BREAK_CAMPAIGN) || test $$? -eq 1
	$(PY) -m hil campaign-table $(WIRE_BREAK_CAMPAIGN) --docs docs/scenarios.md

# The same tables from the quick campaign (the scenarios' --quick versions, full_scale and mockup,
# seeds 1-3, wire_break too): ~10 min on a loaded 2-core machine where the full one takes hours.
DOCS_QUICK_CAMPAIGN := build/campaign-docs-quick
docs-tables-quick: setup
	nice -n 10 $(PY) -m hil campaign --scenarios reach_goal,follow_trajectory,wire_break \
	    --rig-configs host_tools/rigs/full_scale.toml host_tools/rigs/mockup.toml --seeds 1-3 --quick --jobs 2 \
	    --out $(DOCS_QUICK_CAMPAIGN) || test $$? -eq 1
	$(PY) -m hil campaign-table $(DOCS_QUICK_CAMPAIGN) --docs docs/planner.md docs/virtual-rig.md
	$(PY) tools/true_tension_table.py $(DOCS_QUICK_CAMPAIGN) --into docs/planner.md --name session6

fuzz: setup
	FUZZ_RUNS=$(FUZZ_RUNS) bash tools/fuzz.sh

# Mutation testing (tools/mutate.py; not part of `make test`, it takes long).
# MUTATE_TARGETS="pi_ctrl tension" limits it; MUTATE_MAX=N samples N mutants per C library;
# MUTATE_JOBS=N judges N C mutants at a time (default 1; the same counts for any N).
$(VENV)/.mutate-stamp: requirements-mutate.txt $(VENV)/.stamp
	@$(PY) -m pip install -q --disable-pip-version-check -r requirements-mutate.txt
	@touch $@

mutate: setup $(VENV)/.mutate-stamp
	nice -n 19 $(PY) tools/mutate.py

clean:
	rm -rf build .pio/build
