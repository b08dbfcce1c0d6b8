"""Shared by tests/urdf: where example-robot-data's robots are, names as the URDF reader forms them."""

import re
import sysconfig
from pathlib import Path

ROBOTS = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"


def robot(rel):
    p = ROBOTS / rel
    if not p.is_file():
        raise FileNotFoundError(f"{p}: example-robot-data (tests/requirements.txt) is not installed")
    return p


def ident(name):
    """A URDF name as the reader turns it into a model name (docs/urdf.md)."""
    s = re.sub(r"[^A-Za-z0-9]", "_", name)
    return s if re.match(r"[A-Za-z_]", s) else "l_" + s
