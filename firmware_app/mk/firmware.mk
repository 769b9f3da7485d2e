# firmware, flash: the real Crazyflie app (firmware_app/), built out of tree
# against a crazyflie-firmware checkout, and flashed over the radio with
# cfloader through `flipflap flash`. Included by the top-level Makefile.
#
#   make firmware CRAZYFLIE_BASE=../crazyflie-firmware
#   make flash [CRAZYFLIE_BASE=...] [URI=radio://0/80/2M/E7E7E7E7E7]
#
# URI: warm boot over that link; without it cfloader waits for a Crazyflie
# started in bootloader mode. Without a checkout both stop with one line.

CRAZYFLIE_BASE ?= ../crazyflie-firmware
FIRMWARE_IMAGE := firmware_app/build/cf2.bin
URI ?=

ifneq ($(filter firmware flash,$(MAKECMDGOALS)),)
ifeq ($(wildcard $(CRAZYFLIE_BASE)/tools/make/oot.mk),)
$(error no crazyflie-firmware checkout at $(CRAZYFLIE_BASE): git clone --recursive https://github.com/bitcraze/crazyflie-firmware $(CRAZYFLIE_BASE))
endif
endif

.PHONY: firmware flash firmware-clean

# The firmware's oot.mk merges app-config into the .config it keeps in
# firmware_app/build/ and never starts that .config afresh, so an option deleted
# from app-config (or set back to its default) would stay as the last build had
# it. The build keeps the app-config it was made from and cleans when it differs.
FIRMWARE_CONFIG_BUILT := firmware_app/build/app-config.built

firmware:
	@if [ -e firmware_app/build ] && ! cmp -s firmware_app/app-config $(FIRMWARE_CONFIG_BUILT); then \
	  echo "firmware_app/app-config changed since the last build: make firmware-clean first"; \
	  $(MAKE) --no-print-directory firmware-clean; \
	fi
	$(MAKE) -C firmware_app CRAZYFLIE_BASE=$(abspath $(CRAZYFLIE_BASE))
	cp firmware_app/app-config $(FIRMWARE_CONFIG_BUILT)

flash: firmware setup
	$(VENV)/bin/flipflap flash $(FIRMWARE_IMAGE) $(if $(URI),--uri $(URI))

firmware-clean:
	rm -rf firmware_app/build
	rm -f firmware_app/built-in.o firmware_app/.built-in.o.cmd
	find firmware_app/src \( -name '*.o' -o -name '.*.cmd' -o -name '*.su' \) -type f -delete
