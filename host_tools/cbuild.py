"""Every C extension of the project (cffi, API mode, out of line), compiled at first use into a per-user cache.

An `Extension` names its cdef files (declarations for cffi; constants declared `...` and structs ending
in `...;`, so the numbers and layouts live only in C and the compiler checks them), the C files it
compiles, the headers the module includes and any other file it depends on. `load(ext, variant)`
returns the compiled module (`.ffi`, `.lib`), building it first when needed:

- the module's name carries a hash of every cdef, source, header, flag, the interpreter and cffi, so an
  edited source is rebuilt and a stale module is never loaded, and a tag of where the sources are,
  so several checkouts share the cache without removing each other's modules;
- a file lock serializes builds of one extension and variant across processes; each compiles in its
  own temporary folder and moves the result into place; older builds from the same place are then
  removed;
- variants: "release" (-O3) and "asan" (AddressSanitizer + UndefinedBehaviorSanitizer,
  -fno-sanitize-recover=all; importable only in a process started with
  LD_PRELOAD=$(gcc -print-file-name=libasan.so)); both -Wall -Wextra -Werror;
- the modules live in `$FLIPFLAP_CACHE_DIR`, else `$XDG_CACHE_HOME/flipflap/cffi`, else
  `~/.cache/flipflap/cffi` (never inside the installed package).

No C compiler and missing sources are two different one-line errors (`CompilerMissingError`,
`SourcesMissingError`: the CLI prints them and exits 2); so is a compiler that cannot build a one-line
file including Python.h (`CompilerFailedError`: a broken CC, no python3-dev), tried before the real
build and named with its command and the missing header. A compiler that fails on present sources
after that is a bug and raises `CompileError` with the compiler's message. All three are ImportErrors, so a caller
with a pure-Python fallback catches ImportError.
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib.machinery
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import cffi

from host_tools.errors import UsageError

CACHE_ENV = "FLIPFLAP_CACHE_DIR"

VARIANT_FLAGS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # (compile args, link args). -O3, not -O2: the plant's small dense loops (the 8 x 8 mass matrix,
    # Cholesky) vectorise, a quarter faster, and with no -ffast-math (and ISO C's fp-contract=off)
    # the arithmetic is the same to the bit.
    "release": (("-std=c11", "-O3", "-Wall", "-Wextra", "-Werror"), ()),
    "asan": (
        ("-std=c11", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-fno-omit-frame-pointer",
         "-fsanitize=address,undefined", "-fno-sanitize-recover=all"),
        ("-fsanitize=address,undefined",),
    ),
}
_SUFFIX = {"release": "", "asan": "_asan"}


class BuildError(ImportError):
    """The extension cannot be built or loaded."""


class CompilerMissingError(BuildError, UsageError):
    """No C compiler on this machine."""


class SourcesMissingError(BuildError, UsageError):
    """The installed package lacks a C file it compiles (a broken install)."""


class CacheDirError(BuildError, UsageError):
    """The cache folder cannot be made or written (a bad FLIPFLAP_CACHE_DIR, a read-only home)."""


class CompilerFailedError(BuildError, UsageError):
    """The compiler cannot build a one-line file including Python.h: this machine's setup, not our C."""


class CompileError(BuildError):
    """The compiler failed on sources that are present (a bug: the message carries its output)."""


@dataclass(frozen=True)
class Extension:
    """One cffi extension: what it is called and what goes into it."""

    prefix: str  # module name before the hash and variant, e.g. "_ff_core"
    what: str  # for messages, e.g. "the flipflap core"
    cdefs: tuple[Path, ...]
    sources: tuple[Path, ...]  # compiled and linked in
    includes: tuple[str, ...]  # headers the module's own C includes, in order
    include_dirs: tuple[Path, ...]
    depends: tuple[Path, ...] = ()  # further files (headers) whose edits must rebuild it

    def files(self) -> tuple[Path, ...]:
        return tuple(dict.fromkeys((*self.cdefs, *self.sources, *self.depends)))


def cache_dir() -> Path:
    """Where compiled modules live (see the module docstring)."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "flipflap" / "cffi"


def _check_variant(variant: str) -> None:
    if variant not in VARIANT_FLAGS:
        raise ValueError(f"unknown build variant {variant!r}: one of {sorted(VARIANT_FLAGS)}")


def _check_sources(ext: Extension) -> None:
    missing = [p for p in ext.files() if not p.is_file()]
    if missing:
        raise SourcesMissingError(
            f"the C sources of {ext.what} are missing ({missing[0]}{f' and {len(missing) - 1} more' if len(missing) > 1 else ''}): "
            "reinstall flipflap from a wheel or a source checkout")


def _compiler() -> str | None:
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    words = shlex.split(cc)
    for cand in (words[0] if words else "cc", "cc", "gcc"):
        if shutil.which(cand):
            return cand
    return None


def check_compiler(include_dir: str | None = None) -> None:
    """Compile a file holding only `#include <Python.h>` with the compiler the build will run ($CC,
    else Python's own CC); CompilerFailedError (one line: the compiler, the command, the missing
    header) when that fails."""
    include = include_dir if include_dir is not None else sysconfig.get_paths()["include"]
    words = shlex.split(os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc")
    with tempfile.TemporaryDirectory(prefix="flipflap-cc-") as d:
        src = Path(d) / "probe.c"
        src.write_text("#include <Python.h>\nint ffProbe(void) { return 0; }\n")
        cmd = [*words, "-I", include, "-c", str(src), "-o", str(Path(d) / "probe.o")]
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise CompilerFailedError(f"the C compiler {words[0]!r} cannot run ({exc}): set CC to a working compiler") from None
    if r.returncode == 0:
        return
    shown = shlex.join([*words, "-I", include, "-c", "probe.c"])  # the temporary paths say nothing
    header = re.search(r"fatal error: ([^:\s]+): No such file", r.stderr)
    if header:
        raise CompilerFailedError(
            f"the C compiler {words[0]!r} cannot find {header.group(1)} in {include} (command: {shown}): "
            "install the Python development headers (Debian/Ubuntu: apt install python3-dev)")
    first = next((ln.strip() for ln in r.stderr.splitlines() if ln.strip()), "no message")
    raise CompilerFailedError(
        f"the C compiler {words[0]!r} failed (exit {r.returncode}, {first}) on a file holding only "
        f"#include <Python.h> (command: {shown}): set CC to a working compiler")


def cdef_text(ext: Extension) -> str:
    _check_sources(ext)
    return "\n".join(f"/* {p.name} */\n{p.read_text()}" for p in ext.cdefs)


def _preamble(ext: Extension) -> str:
    return "".join(f'#include "{h}"\n' for h in ext.includes)


def module_name(ext: Extension, variant: str = "release") -> str:
    """The module's name: its variant and a hash of everything that goes into it."""
    _check_variant(variant)
    _check_sources(ext)
    h = hashlib.sha256()
    h.update(repr(VARIANT_FLAGS[variant]).encode())
    h.update(_preamble(ext).encode())
    h.update(f"{sys.implementation.cache_tag} {sys.platform} {sys.version} cffi {cffi.__version__}".encode())
    for p in ext.files():
        h.update(p.name.encode() + b"\0")
        h.update(p.read_bytes())
    return f"{_stem(ext, variant)}_{h.hexdigest()[:12]}"


def _stem(ext: Extension, variant: str) -> str:
    """The name before the content hash: extension, variant and a tag of the sources' folders."""
    where = "\0".join(sorted({str(p.resolve().parent) for p in ext.files()}))
    return f"{ext.prefix}{_SUFFIX[variant]}_{hashlib.sha256(where.encode()).hexdigest()[:6]}"


def so_path(ext: Extension, variant: str = "release") -> Path:
    return cache_dir() / (module_name(ext, variant) + importlib.machinery.EXTENSION_SUFFIXES[0])


def _builder(ext: Extension, name: str, variant: str) -> cffi.FFI:
    cflags, ldflags = VARIANT_FLAGS[variant]
    ffi = cffi.FFI()
    ffi.cdef(cdef_text(ext))
    ffi.set_source(
        name, _preamble(ext),
        sources=[str(p) for p in ext.sources],
        include_dirs=[str(p) for p in ext.include_dirs],
        extra_compile_args=list(cflags), extra_link_args=list(ldflags),
    )
    return ffi


def build(ext: Extension, variant: str = "release") -> Path:
    """Compile the variant unless an up-to-date module exists; returns its .so path."""
    name = module_name(ext, variant)
    final = so_path(ext, variant)
    if final.exists():
        return final
    if _compiler() is None:
        raise CompilerMissingError(
            f"no C compiler found (set CC or install gcc): {ext.what} is compiled at first use")
    check_compiler()
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lock = open(folder / f"{_stem(ext, variant)}.lock", "w")
    except OSError as exc:
        raise CacheDirError(
            f"cannot use the cache folder {folder} ({exc.strerror}): set {CACHE_ENV} to a writable folder"
        ) from exc
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if final.exists():  # another process built it while we waited
                return final
            tmp = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=folder))
            try:
                try:
                    so = Path(_builder(ext, name, variant).compile(tmpdir=str(tmp), verbose=False))
                except Exception as exc:  # distutils raises its own CompileError/LinkError types
                    raise CompileError(f"cannot compile {ext.what}: {exc}") from exc
                os.replace(so, final)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            _remove_stale(ext, variant, keep=final)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return final


def _remove_stale(ext: Extension, variant: str, keep: Path) -> None:
    """Drop modules of this extension and variant built from older sources (best effort; loaded
    copies stay valid)."""
    own = re.compile(re.escape(_stem(ext, variant)) + r"_[0-9a-f]{12}\.")
    for p in cache_dir().iterdir():
        if p != keep and p.is_file() and own.match(p.name):
            p.unlink(missing_ok=True)


def load(ext: Extension, variant: str = "release") -> ModuleType:
    """The compiled module (built first if needed), with `.ffi` and `.lib`."""
    name = module_name(ext, variant)
    if name in sys.modules:
        return sys.modules[name]
    for attempt in range(2):
        path = build(ext, variant)
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise BuildError(f"cannot load {path}")
        mod = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(mod)
        except ImportError:
            # another process may have removed it as stale between build() and here
            if attempt == 0 and not path.exists():
                continue
            raise
        sys.modules[name] = mod
        return mod
    raise BuildError(f"cannot load {name}")
