"""The sitl runner's cffi extension: the app's firmware layer, the core and the firmware models (firmware_app/sitl).

The sources are read in place from a checkout (an editable install); a wheel does not carry the firmware
layer, so there load() says in one line that `flipflap sitl` needs a checkout.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

from host_tools import cbuild

ROOT = Path(__file__).resolve().parents[2]
APP = ROOT / "firmware_app"
SRC = APP / "src"
CORE = SRC / "core"
SITL = APP / "sitl"
FW_INCLUDE = SITL / "fw_include"

APP_SOURCES = tuple(SRC / f"flipflap_{name}.c" for name in ("app", "controller", "handoff", "motors", "params"))
CORE_SOURCES = tuple(CORE / f"{name}.c" for name in ("ff_adapter", "ff_core", "ff_names", "ff_q"))

EXTENSION = cbuild.Extension(
    prefix="_ff_sitl",
    what="the sitl runner (the app's firmware layer on the host)",
    cdefs=(SITL / "sitl.cdef",),
    sources=(*APP_SOURCES, *CORE_SOURCES, SITL / "fw_models.c", SITL / "sitl.c"),
    includes=("sitl.h",),
    include_dirs=(FW_INCLUDE, SITL, SRC, CORE),
    depends=(*sorted(FW_INCLUDE.glob("*.h")), *sorted(SRC.glob("*.h")), *sorted(CORE.glob("*.h")),
             SITL / "fw_models.h", SITL / "sitl.h"),
)


#: Said when the firmware layer's C is absent: only a source checkout has firmware_app/, so the
#: cure is a checkout, never the reinstall cbuild's generic message suggests.
NOT_IN_A_WHEEL = ("flipflap sitl compiles the app's firmware layer from a source checkout (firmware_app/), "
                  "which a wheel does not carry: clone the repository and run `make setup` there "
                  "(an editable install)")


def load(extension: cbuild.Extension | None = None) -> ModuleType:
    """The compiled module of extension (default EXTENSION), building it first if needed; ImportError
    if it cannot be built, SourcesMissingError naming the first missing file and saying a checkout is needed."""
    extension = EXTENSION if extension is None else extension
    missing = [p for p in extension.files() if not p.is_file()]
    if missing:
        raise cbuild.SourcesMissingError(f"{NOT_IN_A_WHEEL}; missing: {missing[0]}")
    return cbuild.load(extension)


if __name__ == "__main__":
    print(load().__file__)
