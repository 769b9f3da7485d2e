"""The flipflap app in the loop: its firmware C on the host at 1 kHz against models of the firmware (`flipflap sitl`)."""
