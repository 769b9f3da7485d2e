"""Survivors of `make mutants` that no test can tell from the original, each with the argument why.

Keyed as the driver names a survivor (tests/mutation/run.py, mutant_key): "C:<name>" for the C
set, "<module path>:<function>: <old line> -> <new line>" for mutmut's. A key that no longer
occurs is harmless; a survivor missing here fails the run.
"""

from __future__ import annotations

EQUIVALENT: dict[str, str] = {
    "C:add-sat-boundary": (
        "ffQ16AddSat with `a >= INT32_MAX - b` saturates also when a + b == INT32_MAX exactly, and "
        "then returns INT32_MAX, which is a + b: the same value for every input."),
    'host_tools/logs/usdlog.py:_records_by_type: ffi.cast("int64_t *", ffi.from_buffer(byte, require_writable=True)), -> ffi.cast("int64_t *", ffi.from_buffer(byte, )),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_records_by_type: ffi.cast("int64_t *", ffi.from_buffer(byte, require_writable=True)), -> ffi.cast("int64_t *", ffi.from_buffer(byte, require_writable=False)),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_records_by_type: ffi.cast("uint8_t *", ffi.from_buffer(out, require_writable=True)), -> ffi.cast("uint8_t *", ffi.from_buffer(out, )),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_records_by_type: ffi.cast("uint8_t *", ffi.from_buffer(out, require_writable=True)), -> ffi.cast("uint8_t *", ffi.from_buffer(out, require_writable=False)),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_records_by_type: ffi.cast("int64_t *", ffi.from_buffer(count, require_writable=True)), -> ffi.cast("int64_t *", ffi.from_buffer(count, )),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_records_by_type: ffi.cast("int64_t *", ffi.from_buffer(count, require_writable=True)), -> ffi.cast("int64_t *", ffi.from_buffer(count, require_writable=False)),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_scan_compiled: ffi.cast("int64_t *", ffi.from_buffer(offsets, require_writable=True)), -> ffi.cast("int64_t *", ffi.from_buffer(offsets, )),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_scan_compiled: ffi.cast("int64_t *", ffi.from_buffer(offsets, require_writable=True)), -> ffi.cast("int64_t *", ffi.from_buffer(offsets, require_writable=False)),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_scan_compiled: ffi.cast("uint16_t *", ffi.from_buffer(ids, require_writable=True)), -> ffi.cast("uint16_t *", ffi.from_buffer(ids, )),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_scan_compiled: ffi.cast("uint16_t *", ffi.from_buffer(ids, require_writable=True)), -> ffi.cast("uint16_t *", ffi.from_buffer(ids, require_writable=False)),': (
        "cffi's from_buffer only checks, with require_writable=True, that the buffer is writable; the buffers here are numpy arrays this function just allocated (always writable), so the pointer and what the C scan writes through it are the same either way."),
    'host_tools/logs/usdlog.py:_records_by_type: slot = np.zeros(65536, dtype=np.int32) -> slot = np.zeros(65537, dtype=np.int32)': (
        'the table is indexed by a uint16 event id (0..65535): the one extra entry is never read.'),
    'host_tools/logs/usdlog.py:Header.size_table: sizes = np.zeros(65536, dtype=np.uint32) -> sizes = np.zeros(65537, dtype=np.uint32)': (
        'the table is indexed by a uint16 event id (0..65535): the one extra entry is never read.'),
    'host_tools/logs/usdlog.py:_records_by_type: byte = np.empty(len(dtypes) + 1, dtype=np.int64) -> byte = np.empty(len(dtypes) + 2, dtype=np.int64)': (
        'ffUsdPack fills slotByte for the declared slots and the slices read byte[0..len(dtypes)]: one more scratch entry is never read.'),
    'host_tools/logs/usdlog.py:_records_by_type: ffi.from_buffer("uint8_t[]", data), -> ffi.from_buffer(data),': (
        'without a type cffi views the same bytes as char[]; the argument is declared const uint8_t *, so the C scan reads the very same memory.'),
    'host_tools/logs/usdlog.py:_scan_compiled: ffi.from_buffer("uint8_t[]", buf), -> ffi.from_buffer(buf),': (
        'without a type cffi views the same bytes as char[]; the argument is declared const uint8_t *, so the C scan reads the very same memory.'),
    'host_tools/logs/usdlog.py:_scan_compiled: cap = max(0, (end - start) // min_size) + 1 -> cap = max(1, (end - start) // min_size) + 1': (
        'cap only bounds how many records the scan may write; the arrays are cut to the count it returns, so a larger bound (one more, or at least 2) changes nothing read.'),
    'host_tools/logs/usdlog.py:_scan_compiled: cap = max(0, (end - start) // min_size) + 1 -> cap = max(0, (end + start) // min_size) + 1': (
        'cap only bounds how many records the scan may write; the arrays are cut to the count it returns, so a larger bound (one more, or at least 2) changes nothing read.'),
    'host_tools/logs/usdlog.py:_scan_compiled: cap = max(0, (end - start) // min_size) + 1 -> cap = max(0, (end - start) // min_size) + 2': (
        'cap only bounds how many records the scan may write; the arrays are cut to the count it returns, so a larger bound (one more, or at least 2) changes nothing read.'),
    'host_tools/logs/usdlog.py:decode_usd: warnings.warn(w, stacklevel=2) -> warnings.warn(w, )': (
        "stacklevel only chooses which caller's line a warning is attributed to; its text, category and the FlightLog's own list of warnings are the same."),
    'host_tools/logs/usdlog.py:decode_usd: warnings.warn(w, stacklevel=2) -> warnings.warn(w, stacklevel=3)': (
        "stacklevel only chooses which caller's line a warning is attributed to; its text, category and the FlightLog's own list of warnings are the same."),
    'host_tools/logs/usdlog.py:default_scan: warnings.warn(f"uSD reader: compiled scan unavailable, using numpy ({exc})", stacklevel=2) -> warnings.warn(f"uSD reader: compiled scan unavailable, using numpy ({exc})", )': (
        "stacklevel only chooses which caller's line a warning is attributed to; its text, category and the FlightLog's own list of warnings are the same."),
    'host_tools/logs/usdlog.py:default_scan: warnings.warn(f"uSD reader: compiled scan unavailable, using numpy ({exc})", stacklevel=2) -> warnings.warn(f"uSD reader: compiled scan unavailable, using numpy ({exc})", stacklevel=3)': (
        "stacklevel only chooses which caller's line a warning is attributed to; its text, category and the FlightLog's own list of warnings are the same."),
}
