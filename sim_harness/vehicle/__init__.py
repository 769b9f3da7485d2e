"""The rehearsal vehicle: a Crazyflie with the flipflap app served over cflib's udp:// link on loopback."""
