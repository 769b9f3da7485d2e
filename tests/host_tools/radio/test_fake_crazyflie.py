"""The fake Crazyflie itself, byte by byte, where stock cflib does not exercise it."""

from __future__ import annotations

import socket


def exchange(uri: str, datagram: bytes) -> bytes:
    port = int(uri.rsplit(":", 1)[1])
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(1.0)
        s.connect(("127.0.0.1", port))
        s.send(datagram)
        return s.recv(64)


def test_that_the_fake_answers_the_null_packet_probe_of_cflibs_udp_scan(make_fake) -> None:
    fake = make_fake()
    assert exchange(fake.uri, b"\xff") == b"\xff"  # port 15, channel 3, no payload
    assert exchange(fake.uri, b"\xf3") == b"\xff"


def test_that_the_fake_reports_the_platform_protocol_version(make_fake) -> None:
    fake = make_fake()
    assert exchange(fake.uri, bytes([0xDD, 0x00])) == bytes([0xDD, 0x00, 12])  # port 13, channel 1: crazyflie-firmware 2a18fc29


def test_that_the_fake_echoes_the_app_channel(make_fake) -> None:
    fake = make_fake()
    assert exchange(fake.uri, bytes([0xDE]) + b"hello") == bytes([0xDE]) + b"hello"  # port 13, channel 2


def test_that_the_fake_has_no_memories(make_fake) -> None:
    fake = make_fake()
    assert exchange(fake.uri, bytes([0x4C, 0x01])) == bytes([0x4C, 0x01, 0x00])  # port 4, CMD_INFO_NBR


def test_that_the_fakes_starting_params_are_values_the_core_accepts() -> None:
    """A fake app holding values the real one would refuse would test the host against the impossible."""
    from sim_harness.vehicle.crtp import APP_PARAM_DEFAULTS
    from host_tools import names
    from sim_harness.core.binding import CoreParams, config_from_params

    fields = {p.name: p.field for p in names.APP_PARAMS if p.field}
    kw = {fields[k]: v for k, v in APP_PARAM_DEFAULTS.items() if k in fields}
    kw["strategy"] = names.STRATEGIES[int(kw["strategy"])]
    config_from_params(CoreParams(**kw))  # raises UsageError naming a refused field


def test_that_a_create_that_fails_midway_keeps_a_half_filled_block_that_a_recreate_finds_existing(make_fake) -> None:
    import errno
    import struct

    from sim_harness.vehicle.crtp import LOG_CREATE_V2, LOG_TYPE_ID

    fake = make_fake(log_ops_pool=2)
    items = b"".join(bytes([LOG_TYPE_ID["FLOAT"]]) + struct.pack("<H", i) for i in range(3))
    assert fake._block_add(0, items, create=True) == errno.ENOMEM  # log.c:430, the third variable
    assert len(fake._blocks[0].variables) == 2  # log.c:376 claimed the id, :458 kept two
    assert fake._block_add(0, items, create=True) == errno.EEXIST  # log.c:368
    assert LOG_CREATE_V2 == 6
