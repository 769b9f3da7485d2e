"""The sitl runner's cffi extension: the app's firmware layer, the core and the firmware models (firmware_app/sitl).

The sources are read in place from a checkout (an editable install); a wheel does not carry the firmware
layer, so there cbuild reports the sources missing in one line.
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


def load() -> ModuleType:
    """The compiled module (building it first if needed); ImportError if it cannot be built."""
    return cbuild.load(EXTENSION)


if __name__ == "__main__":
    print(load().__file__)
