# The flipflap app, built out of tree (OOT) against a crazyflie-firmware
# checkout: `make CRAZYFLIE_BASE=/path/to/crazyflie-firmware` here, or
# `make firmware CRAZYFLIE_BASE=...` from the project root. The image lands in
# build/cf2.bin; the firmware's build also drops objects into src/ (ignored).

CRAZYFLIE_BASE ?= ../../crazyflie-firmware

# $(CURDIR), not $(PWD): PWD is the caller's directory under `make -C`.
OOT := $(CURDIR)
OOT_CONFIG := $(CURDIR)/app-config

ifeq ($(wildcard $(CRAZYFLIE_BASE)/tools/make/oot.mk),)
$(error no crazyflie-firmware checkout at $(CRAZYFLIE_BASE): git clone --recursive https://github.com/bitcraze/crazyflie-firmware ../crazyflie-firmware)
endif

include $(CRAZYFLIE_BASE)/tools/make/oot.mk
