# cross: the portable core compiled with arm-none-eabi-gcc and the firmware's
# flags (../shared/notes/crazyflie.md) plus -Wextra -std=c11, with per-function
# stack usage (-fstack-usage) and call graphs (-fcallgraph-info=su) for the
# worst-chain figure of tests/bench/bench_core.py. Prints text/data/bss of the
# step path (ff_q + ff_core), the names, the adapter (the only float code) and
# the worst stack frame. core-host: the same sources with the host gcc,
# -pedantic. Included by the top-level Makefile.

CROSS_BUILD := build/cross
HOSTCHK_BUILD := build/host-core
CROSS_CC ?= arm-none-eabi-gcc
CROSS_SIZE ?= arm-none-eabi-size
HOST_CC ?= gcc

CROSS_FIRMWARE_FLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -std=gnu11 -Os \
  -Wall -Wdouble-promotion -ffunction-sections -fdata-sections -fno-strict-aliasing -Werror
CROSS_CFLAGS := $(CROSS_FIRMWARE_FLAGS) -Wextra -std=c11 -fstack-usage -fcallgraph-info=su
HOSTCHK_CFLAGS := -std=c11 -pedantic -Wall -Wextra -Werror -O2

CORE_DIR := firmware_app/src/core
CORE_SRC := $(sort $(wildcard $(CORE_DIR)/*.c))
CORE_HDR := $(sort $(wildcard $(CORE_DIR)/*.h))
# The step path: fixed point only, no floats (checked by tests/core/test_cross.py).
CROSS_STEP_OBJ := $(CROSS_BUILD)/ff_q.o $(CROSS_BUILD)/ff_core.o
CROSS_NAMES_OBJ := $(CROSS_BUILD)/ff_names.o
CROSS_ADAPTER_OBJ := $(CROSS_BUILD)/ff_adapter.o
CROSS_OBJ := $(patsubst $(CORE_DIR)/%.c,$(CROSS_BUILD)/%.o,$(CORE_SRC))
HOSTCHK_OBJ := $(patsubst $(CORE_DIR)/%.c,$(HOSTCHK_BUILD)/%.o,$(CORE_SRC))

.PHONY: cross cross-objects core-host

cross-objects: $(CROSS_OBJ)

cross: $(CROSS_OBJ)
	@echo "== step path (ff_q + ff_core): target text <= 2048 B =="
	@$(CROSS_SIZE) -t $(CROSS_STEP_OBJ)
	@echo "== names (ffPhaseName, ffAbortName, ffErrorName) =="
	@$(CROSS_SIZE) $(CROSS_NAMES_OBJ)
	@echo "== adapter (floats, SI boundary) =="
	@$(CROSS_SIZE) $(CROSS_ADAPTER_OBJ)
	@echo "== worst stack frames (bytes): target <= 256 B =="
	@cat $(CROSS_OBJ:.o=.su) | sort -t '	' -k2,2nr | head -5

$(CROSS_BUILD)/%.o: $(CORE_DIR)/%.c $(CORE_HDR) firmware_app/mk/cross.mk
	@mkdir -p $(CROSS_BUILD)
	$(CROSS_CC) $(CROSS_CFLAGS) -I$(CORE_DIR) -c $< -o $@

core-host: $(HOSTCHK_OBJ)
	@echo "host gcc -pedantic -Werror build of the core: ok ($(words $(HOSTCHK_OBJ)) objects)"

$(HOSTCHK_BUILD)/%.o: $(CORE_DIR)/%.c $(CORE_HDR) firmware_app/mk/cross.mk
	@mkdir -p $(HOSTCHK_BUILD)
	$(HOST_CC) $(HOSTCHK_CFLAGS) -I$(CORE_DIR) -c $< -o $@
