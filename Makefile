# flipflap: the two commands a new machine needs are `make run` and `make test`;
# both set up the Python environment first. Part-specific targets (cross,
# firmware, flash, target-test) live in firmware_app/mk/*.mk.

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: all setup run test bench mutants fixtures clean help
all: test

help:
	@echo "make run    - set up, then simulate both strategies and plot the comparison"
	@echo "make test   - set up, then run every test"
	@echo "make bench  - print speed and size figures"
	@echo "make mutants - mutate the code, run each mutant's tests, report survivors (docs/testing.md)"
	@echo "make fixtures - download the real uSD logs the tests read (sha256-checked, not committed)"
	@echo "make cross  - cross-compile the core for the STM32F405, print sizes and stack"
	@echo "make firmware CRAZYFLIE_BASE=../crazyflie-firmware ; make flash [URI=...]"
	@echo "make target-test - run the core on an emulated STM32F405 (QEMU)"

# Not quiet: the first install takes about a minute, and pip's own lines (Collecting ...,
# Installing ...) are the progress a new user sees instead of silence.
$(STAMP): pyproject.toml
	@echo "setup: creating $(VENV) and installing flipflap with its test tools (first time: about a minute)"
	$(PYTHON) -m venv $(VENV)
	@echo "setup: [1/2] upgrading pip"
	$(PY) -m pip install --upgrade --progress-bar on pip
	@echo "setup: [2/2] installing flipflap and its dependencies"
	$(PY) -m pip install --progress-bar on -e '.[test,xcheck,dask]'
	touch $@
	@echo "setup: done"

setup: $(STAMP)

# The main job: both strategies at 2 m/s into a vertical wall, the multilink
# model with the C core in the loop; recordings and plots under $(OUT)/run.
run: setup
	$(VENV)/bin/flipflap sim --strategy both --v0 2.0 --wall 0 -o $(OUT)/run --force
	@echo "plots: $(OUT)/run/comparison.png, $(OUT)/run/flip.png, $(OUT)/run/flip-and-flap.png,"
	@echo "       $(OUT)/run/flip-poses.png, $(OUT)/run/flip-and-flap-poses.png (the chain at the key moments)"

test: setup
	$(PY) -m pytest -q

bench: setup
	$(PY) tests/bench/run_all.py

# Not in `make test`: about 8 min for the C set alone on two cores (docs/testing.md).
# The real uSD logs from their public source into fixtures/usdlog (or $$FLIPFLAP_FIXTURES).
fixtures: setup
	$(PY) tests/support/fetch_fixtures.py

$(VENV)/.mutants-stamp: $(STAMP)
	$(PY) -m pip install --progress-bar off -e '.[test,xcheck,dask,mutants]'
	touch $@

mutants: $(VENV)/.mutants-stamp
	$(PY) tests/mutation/run.py $(MUTANTS_ARGS)

clean: firmware-clean
	rm -rf build $(OUT) .pytest_cache .hypothesis

-include $(sort $(wildcard firmware_app/mk/*.mk))
