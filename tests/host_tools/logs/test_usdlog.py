"""The uSD-card binary reader: real fixtures (golden values), every type, every damage."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from logs_fixtures import ALL_TYPES, all_type_records, fixture
from host_tools.logs import usdlog
from host_tools.errors import LogFormatError
from host_tools.logs.flightlog import USD_PHASE_EVENT
from host_tools.logs.logio import read_log
from host_tools.logs.usdlog import decode_usd, encode_usd


# -- the real logs ----------------------------------------------------------------
def test_that_log05_imu_is_sampled_at_about_1_khz():
    log = read_log(fixture("log05"))
    for name in ("acc.x", "gyro.z"):
        assert 950 < log.block_of(name).rate_hz() < 1050
    assert log.block_of("acc.x").n == 11457
    assert log.meta["crc"] == "valid" and log.meta["format_version"] == 2


def test_that_log05_stands_still_at_one_g():
    log = read_log(fixture("log05"))
    _, az = log.signal("acc.z")
    assert abs(np.median(az) - 1.0) < 0.02


def test_that_log30_has_its_impact_spike_near_66_99_s_with_about_9_g():
    log = read_log(fixture("log30"))
    t, ax = log.signal("acc.x")
    norm = np.sqrt(ax**2 + log.signal("acc.y")[1] ** 2 + log.signal("acc.z")[1] ** 2)
    k = int(np.argmax(norm))
    t0, _ = log.time_span_s()
    assert abs((t[k] - t0) - 66.99) < 0.05
    assert 8.5 < norm[k] < 9.5
    assert 67.0 < log.duration_s() < 68.0


def test_that_log00_fixed_frequency_block_gives_state_estimate_at_250_hz():
    log = read_log(fixture("log00"))
    block = log.block_of("stateEstimate.pitch")
    assert block.name == "fixedFrequency"
    assert log.meta["event_types"]["fixedFrequency"]["id"] == 0xFFFF
    assert 240 < block.rate_hz() < 260


def test_that_bare_field_names_get_their_event_as_group():
    log = read_log(fixture("log05"))
    assert log.has("estTDOA.idA") and log.has("lhPosition.x") and log.has("acc.x")


@pytest.mark.parametrize("name", ["log05", "log00", "log30"])
def test_that_compiled_and_numpy_scans_find_the_same_records(name):
    data = fixture(name).read_bytes()
    a = decode_usd(data, name, scan=usdlog.SCANS["compiled"])
    b = decode_usd(data, name, scan=usdlog.SCANS["numpy"])
    assert a.meta == b.meta
    for ba, bb in zip(a.blocks, b.blocks):
        assert np.array_equal(ba.t_s, bb.t_s)
        for k in ba.values:
            assert np.array_equal(ba.values[k], bb.values[k], equal_nan=True)


def test_that_the_numpy_grouping_matches_the_compiled_one(monkeypatch):
    data = fixture("log00").read_bytes()
    a = decode_usd(data, "log00")
    gy = a.signal("gyro.y")[1]  # decoded now, while the compiled grouping is there (variables decode lazily)
    monkeypatch.setattr(usdlog, "_COMPILED", None)
    b = decode_usd(data, "log00", scan=usdlog.SCANS["numpy"])
    assert [x.n for x in a.blocks] == [x.n for x in b.blocks]
    assert np.array_equal(gy, b.signal("gyro.y")[1])


# -- synthetic logs: every type, both versions -------------------------------------
@pytest.mark.parametrize("version", [1, 2])
def test_that_every_descriptor_type_decodes_to_the_written_values(version):
    recs = all_type_records(version)
    log = decode_usd(encode_usd(ALL_TYPES, recs, version=version), "synthetic")
    assert log.meta["crc"] == "valid" and log.meta["records"] == len(recs)
    scale = 1e-6 if version == 2 else 1e-3
    mixed = [r for r in recs if r[0] == 300]
    t, _ = log.signal("mixed.u8")
    assert np.allclose(t, [r[1] * scale for r in mixed])
    for i, field in enumerate(("u8", "i8", "u16", "i16", "u32", "i32", "f32", "f16")):
        assert np.array_equal(log.signal(f"mixed.{field}")[1], [r[2][i] for r in mixed]), field
    assert np.array_equal(log.signal("pm.vbat")[1], np.full(40, 3.75))  # half float
    assert np.array_equal(log.signal("motor.m2")[1], 1000 + np.arange(40))
    assert log.block_of("stateEstimate.pitch").name == "fixedFrequency"


def test_that_an_event_type_without_variables_keeps_its_times():
    log = decode_usd(encode_usd(ALL_TYPES, all_type_records()), "synthetic")
    empty = [b for b in log.blocks if b.name == "empty"][0]
    assert empty.n == 4 and not empty.values


def test_that_phase_events_become_log_events():
    log = decode_usd(encode_usd(ALL_TYPES, all_type_records()), "synthetic")
    phases = log.events_named(USD_PHASE_EVENT)
    assert [e.fields["phase"] for e in phases] == [1, 2, 3, 4]
    assert phases[0].t_s == pytest.approx(1000 * 1000e-6 + 3e-6)


def test_that_a_log_with_no_records_reads_as_empty_blocks():
    log = decode_usd(encode_usd(ALL_TYPES, []), "synthetic")
    assert log.meta["records"] == 0 and all(b.n == 0 for b in log.blocks)


# -- damaged input ---------------------------------------------------------------
def _synthetic(version: int = 2, trailer: bool = True) -> bytes:
    return encode_usd(ALL_TYPES, all_type_records(version), version=version, trailer=trailer)


def _error(data: bytes, **kw) -> LogFormatError:
    with pytest.raises(LogFormatError) as info:
        decode_usd(data, "f.bin", **kw)
    return info.value


def test_that_a_bad_magic_byte_is_named_at_offset_0():
    err = _error(b"\xbd" + _synthetic()[1:])
    assert err.offset == 0 and "bad magic byte 0xBD" in str(err)


def test_that_an_unknown_version_is_named_at_offset_1():
    data = bytearray(_synthetic())
    data[1] = 3
    err = _error(bytes(data))
    assert err.offset == 1 and "unknown format version 3" in str(err)


@pytest.mark.parametrize("cut", [1, 2, 4, 7, 20, 60])
def test_that_a_truncated_header_says_so_with_its_offset(cut):
    err = _error(_synthetic()[:cut])
    assert "truncated header" in str(err) and err.offset is not None and err.offset <= cut


def test_that_an_undeclared_event_id_is_named_with_its_offset():
    data = encode_usd(ALL_TYPES, [(3, 10, (0.0, 0.0, 1.0)), (3, 20, (0.0, 0.0, 1.0))])
    start = usdlog.parse_header(data, "x").end
    bad = bytearray(data)
    bad[start + 22] = 0x42  # the second record's id
    bad[-4:] = __import__("zlib").crc32(bytes(bad[:-4])).to_bytes(4, "little")
    err = _error(bytes(bad))
    assert err.offset == start + 22 and "event id 66 (0x0042)" in str(err) and "never declared" in str(err)


def test_that_a_crc_mismatch_is_an_error_naming_both_values():
    data = bytearray(_synthetic())
    data[-20] ^= 0xFF  # a payload byte: the records still parse
    err = _error(bytes(data))
    assert err.offset == len(data) - 4 and "CRC mismatch" in str(err) and "--ignore-crc" in str(err)


def test_that_ignore_crc_reads_a_mismatched_file_with_a_warning():
    data = bytearray(_synthetic())
    data[-20] ^= 0xFF
    with pytest.warns(UserWarning, match="CRC mismatch"):
        log = decode_usd(bytes(data), "f.bin", ignore_crc=True)
    assert log.meta["crc"] == "mismatch (ignored)" and log.meta["records"] == len(all_type_records())
    assert any("CRC mismatch" in w for w in log.warnings)


@pytest.mark.parametrize("version", [1, 2])
def test_that_a_file_cut_mid_record_keeps_every_complete_record_with_a_warning(version):
    recs = all_type_records(version)
    full = _synthetic(version, trailer=False)
    cut = full[:-5]  # the last record loses 5 bytes
    with pytest.warns(UserWarning, match="cut off") as rec:
        log = decode_usd(cut, "f.bin")
    assert log.meta["records"] == len(recs) - 1
    assert log.meta["crc"].startswith("missing")
    assert f"offset {len(full) - _record_size(recs[-1][0], version)}" in str(rec[0].message)


def _record_size(eid: int, version: int) -> int:
    fields = [t for i, _, f in ALL_TYPES if i == eid for _, t in f]
    import struct

    return struct.calcsize("<H" + ("Q" if version == 2 else "I") + "".join(fields))


def test_that_a_file_cut_exactly_after_a_record_keeps_all_of_them():
    with pytest.warns(UserWarning, match="record boundary with no CRC trailer"):
        log = decode_usd(_synthetic(trailer=False), "f.bin")
    assert log.meta["records"] == len(all_type_records())


def test_that_a_file_cut_inside_its_crc_trailer_keeps_all_records():
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        log = decode_usd(_synthetic()[:-2], "f.bin")
    assert log.meta["records"] == len(all_type_records())
    assert any("cut off" in str(w.message) for w in rec)


def test_that_a_bad_type_letter_in_a_descriptor_is_named():
    data = encode_usd(((1, "x", (("a", "f"),)),), []).replace(b"a(f)", b"a(q)")
    err = _error(data)
    assert "descriptor 'a(q)'" in str(err) and err.offset == data.index(b"a(q)")


def test_that_a_duplicate_event_id_in_the_header_is_an_error():
    data = encode_usd(((1, "x", ()), (1, "y", ())), [])
    assert "declared twice" in str(_error(data))


def test_that_without_a_compiler_the_numpy_scan_reads_the_same_log(monkeypatch):
    from host_tools.logs import _usdscan_build

    data = encode_usd(ALL_TYPES, all_type_records())
    expected = decode_usd(data, "x")
    i32 = expected.signal("mixed.i32")[1]  # decoded while the compiled grouping is there

    def no_compiler():
        raise ImportError("no C compiler")

    monkeypatch.setattr(_usdscan_build, "load", no_compiler)
    monkeypatch.setattr(usdlog, "_COMPILED", None)
    monkeypatch.setattr(usdlog, "_COMPILED_FAILED", None)
    with pytest.warns(UserWarning, match="compiled scan unavailable"):
        scan = usdlog.default_scan()
    assert scan is usdlog.SCANS["numpy"]
    got = decode_usd(data, "x", scan=scan)
    assert got.meta == expected.meta
    assert np.array_equal(got.signal("mixed.i32")[1], i32)


def test_that_the_python_stop_reasons_mirror_the_c_ones():
    lib = usdlog._compiled().lib
    assert (lib.FF_USD_SCAN_END, lib.FF_USD_SCAN_PARTIAL, lib.FF_USD_SCAN_UNDECLARED, lib.FF_USD_SCAN_FULL) == (
        usdlog.SCAN_END, usdlog.SCAN_PARTIAL, usdlog.SCAN_UNDECLARED, usdlog.SCAN_FULL)


def test_that_log_info_decodes_no_variable_and_a_read_decodes_only_its_own(tmp_path):
    from host_tools.cli.log import summary
    from host_tools.logs.flightlog import LazyColumns

    log = usdlog.read_usd(fixture("log30"))
    summary("log30", log)  # what `flipflap log info` prints
    lazy = [b.values for b in log.blocks]
    assert all(isinstance(v, LazyColumns) and not v._done for v in lazy)
    t, gy = log.signal("gyro.y")
    assert gy.dtype == np.float64 and gy.shape == t.shape
    assert [sorted(v._done) for v in lazy if v._done] == [["gyro.y"]]


def test_that_a_lazily_decoded_variable_equals_the_plain_per_record_reading():
    import struct

    data = fixture("log05").read_bytes()
    log = usdlog.decode_usd(data, "log05")
    header = usdlog.parse_header(data, "log05")
    acc = next(et for et in header.types if et.name == "estAcceleration")
    fmt = struct.Struct("<HQ" + "".join(t for _, t in acc.fields))
    expect, pos = [], header.end
    sizes = header.size_table()
    while pos < len(data) - 4:
        eid = data[pos] | (data[pos + 1] << 8)
        if eid == acc.id:
            expect.append(fmt.unpack_from(data, pos)[3])  # acc.y
        pos += int(sizes[eid])
    assert np.array_equal(log.signal("acc.y")[1], np.array(expect, dtype=np.float32).astype(np.float64))


def test_that_an_empty_file_is_still_one_clear_error(tmp_path):
    p = tmp_path / "empty.bin"
    p.write_bytes(b"")
    with pytest.raises(LogFormatError, match="empty file"):
        usdlog.read_usd(p)


# -- each header error at its exact offset, in its exact words ---------------------------------
# (found by `make mutants`: the offsets and the path were checked loosely or not at all)

def test_that_an_empty_file_is_named_at_offset_0_and_a_one_byte_file_is_not_called_empty():
    assert str(_error(b"")) == "f.bin: offset 0: truncated header: empty file (a uSD log starts with magic byte 0xBC)"
    one = _error(b"\xbc")
    assert "truncated header" in str(one) and "empty file" not in str(one) and one.offset == 1


def test_that_an_event_type_with_an_empty_name_is_named_at_its_name():
    # magic (1) + version (2) + type count (2), then the type's id (2): its name starts at offset 7
    err = _error(encode_usd(((1, "", ()),), []))
    assert (err.offset, err.detail) == (7, "event type 0 (id 1) has an empty name")


def test_that_an_event_id_declared_twice_is_named_at_the_second_declaration():
    # the first type takes 2 (id) + 2 ("x\0") + 2 (variable count) bytes from offset 5
    err = _error(encode_usd(((1, "x", ()), (1, "y", ())), []))
    assert (err.offset, err.detail) == (11, "event id 1 declared twice ('x' and 'y')")


def test_that_a_variable_declared_twice_is_named_at_its_second_descriptor():
    data = encode_usd(((1, "x", (("a", "f"), ("a", "f"))),), [])
    err = _error(data)
    assert (err.offset, err.detail) == (data.index(b"a(f)", data.index(b"a(f)") + 1),
                                        "event 'x': variable 'a' declared twice")


@pytest.mark.parametrize("bad", [b"a(f]", b"a[f)", b"(f)"])
def test_that_a_descriptor_without_its_name_and_parentheses_is_refused(bad):
    data = encode_usd(((1, "x", (("a", "f"),)),), []).replace(b"a(f)", bad)
    err = _error(data)
    assert f"descriptor {bad.decode()!r}" in str(err) and err.offset == data.index(bad)


def test_that_read_usd_names_the_file_it_cannot_read_and_checks_the_crc_by_default(tmp_path):
    missing = tmp_path / "absent.bin"
    with pytest.raises(LogFormatError) as info:
        usdlog.read_usd(missing)
    assert str(info.value) == f"{missing}: cannot read: No such file or directory"
    bad = bytearray(_synthetic())
    bad[-20] ^= 0xFF
    path = tmp_path / "bad.bin"
    path.write_bytes(bytes(bad))
    with pytest.raises(LogFormatError, match="CRC mismatch") as info:
        usdlog.read_usd(path)
    assert info.value.path == str(path)
    with pytest.warns(UserWarning, match="CRC mismatch"):
        assert usdlog.read_usd(path, ignore_crc=True).meta["records"] == len(all_type_records())


@pytest.mark.parametrize("cut, offset, detail", [
    # ALL_TYPES' header: magic, version at 1, type count at 3, then type 0 (id 0xFFFF) at 5: its
    # name "fixedFrequency\0" at 7, its variable count at 22, its first descriptor at 24
    (2, 1, "truncated header: file ends inside the format version (file is 2 bytes)"),
    (4, 3, "truncated header: file ends inside the number of event types (file is 4 bytes)"),
    (6, 5, "truncated header: file ends inside the id of event type 0 (file is 6 bytes)"),
    (12, 7, "truncated header: the name of event type 0 (id 65535) has no terminating NUL before the end of the file"),
    (23, 22, "truncated header: file ends inside the variable count of event 'fixedFrequency' (file is 23 bytes)"),
    (25, 24, "truncated header: variable 0 of event 'fixedFrequency' has no terminating NUL before the end of the file"),
])
def test_that_a_truncated_header_names_the_field_it_ends_in_at_its_offset(cut, offset, detail):
    err = _error(_synthetic()[:cut])
    assert (err.offset, err.detail) == (offset, detail)


def test_that_an_undeclared_event_id_above_255_is_named_by_both_of_its_bytes():
    data = encode_usd(ALL_TYPES, [(3, 10, (0.0, 0.0, 1.0))], trailer=False)
    start = usdlog.parse_header(data, "x").end
    bad = data[:start] + (0x1234).to_bytes(2, "little") + data[start + 2:]
    assert "event id 4660 (0x1234)" in str(_error(bad))


def test_that_one_magic_byte_already_looks_like_a_usd_log():
    assert usdlog.looks_like_usd(b"\xbc") and not usdlog.looks_like_usd(b"") and not usdlog.looks_like_usd(b"T")


def test_that_signal_names_stay_unique_when_two_events_log_the_same_firmware_variable():
    # acc.x from two event types: the second is named by its event, then suffixed if still taken
    types = ((1, "a", (("acc.x", "f"),)), (2, "b", (("acc.x", "f"),)), (3, "b", (("acc.x", "f"),)))
    log = decode_usd(encode_usd(types, [(1, 10, (1.0,)), (2, 20, (2.0,)), (3, 30, (3.0,))]), "f.bin")
    assert log.signal("acc.x")[1].tolist() == [1.0]
    assert log.signal("b.acc.x")[1].tolist() == [2.0]
    assert log.signal("b.acc.x_")[1].tolist() == [3.0]
