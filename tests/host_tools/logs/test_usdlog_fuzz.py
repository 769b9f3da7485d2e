"""Fuzzing the uSD reader: random bytes, mutated and truncated logs give a result or a LogFormatError.

Nothing else may escape: no IndexError, struct.error, numpy error or crash.
Both scans must agree on every input.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from logs_fixtures import ALL_TYPES, all_type_records, fixture
from host_tools.logs import usdlog
from host_tools.errors import LogFormatError
from host_tools.logs.usdlog import decode_usd, encode_usd

RECORDS = {v: all_type_records(v, 12) for v in (1, 2)}
SYNTHETIC = {v: encode_usd(ALL_TYPES, RECORDS[v], version=v) for v in (1, 2)}

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _outcome(data: bytes, scan) -> tuple:
    """What the reader made of it: the records it kept, or the error message."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            log = decode_usd(data, "fuzz", scan=scan, ignore_crc=True)
        except LogFormatError as exc:
            return ("error", str(exc))
    return ("ok", log.meta["records"], tuple(b.n for b in log.blocks), tuple(log.warnings))


def _check(data: bytes) -> None:
    a = _outcome(data, usdlog.SCANS["compiled"])
    b = _outcome(data, usdlog.SCANS["numpy"])
    assert a == b
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            decode_usd(data, "fuzz")
        except LogFormatError as exc:
            assert str(exc).startswith("fuzz")


@FUZZ
@given(st.binary(max_size=400))
def test_that_random_bytes_give_only_log_format_errors(data):
    _check(data)


@FUZZ
@given(st.binary(max_size=300))
def test_that_random_bytes_after_a_valid_magic_give_only_log_format_errors(tail):
    _check(b"\xbc\x02\x00" + tail)


@pytest.fixture(scope="module")
def real_head() -> bytes:
    """The real log's first 3000 bytes: real header, real records, a cut trailer, fast to fuzz."""
    return fixture("log05").read_bytes()[:3000]


def _mutate(base: bytes, data: st.DataObject) -> bytes:
    out = bytearray(base)
    for _ in range(data.draw(st.integers(1, 4))):
        out[data.draw(st.integers(0, len(out) - 1))] = data.draw(st.integers(0, 255))
    return bytes(out)


@FUZZ
@given(st.sampled_from([1, 2]), st.data())
def test_that_mutated_synthetic_logs_give_a_result_or_a_log_format_error(version, data):
    _check(_mutate(SYNTHETIC[version], data))


@FUZZ
@given(data=st.data())
def test_that_a_mutated_real_log_gives_a_result_or_a_log_format_error(real_head, data):
    _check(_mutate(real_head, data))


@FUZZ
@given(st.sampled_from([1, 2]), st.data())
def test_that_any_truncation_of_a_synthetic_log_gives_a_result_or_a_log_format_error(version, data):
    base = SYNTHETIC[version]
    _check(base[: data.draw(st.integers(0, len(base)))])


@FUZZ
@given(data=st.data())
def test_that_any_truncation_of_a_real_log_gives_a_result_or_a_log_format_error(real_head, data):
    _check(real_head[: data.draw(st.integers(0, len(real_head)))])


@pytest.mark.parametrize("version", [1, 2])
def test_that_a_log_cut_anywhere_keeps_exactly_the_whole_records_before_the_cut(version):
    # Where each record ends, from the encoder (struct, record by record, independent of the reader):
    # a cut inside the header is an error; anywhere else the reader keeps exactly the records that
    # end at or before the cut, each unchanged, and none of the one the cut splits.
    data, records = SYNTHETIC[version], RECORDS[version]
    ends = [len(encode_usd(ALL_TYPES, records[:k], version=version, trailer=False)) for k in range(len(records) + 1)]
    full = decode_usd(data, "full")
    assert full.meta["records"] == len(records)
    for cut in range(len(data) + 1):
        if cut < ends[0]:
            with pytest.raises(LogFormatError):
                decode_usd(data[:cut], "cut")
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            log = decode_usd(data[:cut], "cut")
        whole = max(k for k, end in enumerate(ends) if end <= cut)
        assert log.meta["records"] == sum(b.n for b in log.blocks) == whole, cut
        for bc, bf in zip(log.blocks, full.blocks):
            assert np.array_equal(bc.t_s, bf.t_s[: bc.n]), cut
