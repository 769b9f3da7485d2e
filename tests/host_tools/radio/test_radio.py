"""host_tools.radio.link: the link and params, stock cflib over udp:// against the fake Crazyflie."""

from __future__ import annotations

import socket

import pytest
from conftest import TEST_TIMEOUTS

from host_tools import names
from host_tools.radio.link import LinkError, ParamAccess, RadioLink, same_value


def test_that_stock_cflib_connects_and_sees_the_app_param_group(make_fake) -> None:
    fake = make_fake()
    link = RadioLink.connect(fake.uri, TEST_TIMEOUTS.connect_s)
    try:
        assert names.APP_GROUP in link.param_groups()
        assert link.param_ctype("flipflap.thrust") == "float"
        assert link.param_ctype("flipflap.strategy") == "uint8_t"
        assert link.log_ctype("flipflap.phase") == "uint8_t"
    finally:
        link.close()


def test_that_a_written_param_reads_back_as_the_vehicle_holds_it(make_fake) -> None:
    fake = make_fake()
    link = RadioLink.connect(fake.uri, TEST_TIMEOUTS.connect_s)
    try:
        params = ParamAccess(link, TEST_TIMEOUTS.reply_s)
        assert float(params.write_verified("flipflap.kd", 0.3)) == pytest.approx(0.3, rel=1e-7)
        assert params.write_verified("flipflap.strategy", 0) == "0"
        assert fake.params["flipflap.strategy"] == 0
        assert float(params.read("flipflap.kd")) == pytest.approx(0.3, rel=1e-7)
    finally:
        link.close()


def test_that_read_back_compares_floats_as_float32_and_integers_exactly() -> None:
    assert same_value(0.3, "0.30000001192092896", "float")
    assert not same_value(0.3, "0.3001", "float")
    assert same_value(52000, "52000", "uint16_t")
    assert not same_value(52000.5, "52000", "uint16_t")
    assert not same_value(1, "garbage", "uint8_t")


def test_that_no_vehicle_at_the_uri_is_a_link_error_within_the_timeout() -> None:
    # A bound socket that never answers: nothing tells cflib, only our timeout does.
    mute = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mute.bind(("127.0.0.1", 0))
    try:
        uri = f"udp://127.0.0.1:{mute.getsockname()[1]}"
        with pytest.raises(LinkError, match="no answer for 0.5 s while connecting"):
            RadioLink.connect(uri, 0.5)
    finally:
        mute.close()
