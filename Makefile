# flipflap: the two commands a new machine needs are `make run` and `make test`;
# both set up the Python environment first. Part-specific targets (cross,
# firmware, flash, target-test) live in firmware_app/mk/*.mk.

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: all setup run test bench clean help
all: test

help:
	@echo "make run    - set up, then simulate both strategies and plot the comparison"
	@echo "make test   - set up, then run every test"
	@echo "make bench  - print speed and size figures"
	@echo "make cross  - cross-compile the core for the STM32F405, print sizes and stack"
	@echo "make firmware CRAZYFLIE_BASE=../crazyflie-firmware ; make flash [URI=...]"
	@echo "make target-test - run the core on an emulated STM32F405 (QEMU)"

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $@

setup: $(STAMP)

run: setup
	$(VENV)/bin/flipflap demo

test: setup
	$(PY) -m pytest -q

bench: setup
	$(PY) tests/bench/run_all.py

clean: firmware-clean
	rm -rf build $(OUT) .pytest_cache .hypothesis

-include $(sort $(wildcard firmware_app/mk/*.mk))
