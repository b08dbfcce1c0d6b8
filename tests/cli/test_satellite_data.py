"""models/satellite/README.md states the spacecraft's published data; both model files use
exactly those numbers (read here from the README's table and text, not restated)."""

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parents[2] / "models" / "satellite"
README = (HERE / "README.md").read_text()


def numbers(text):
    return [float(x.replace("−", "-")) for x in re.findall(r"[−-]?\d+(?:\.\d+)?", text)]


def row(body):
    """The cells of the data table's row for `body`."""
    for line in README.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0].startswith(body):
            return cells
    raise AssertionError(f"no row for {body} in the README's data table")


def readme_values():
    """parameter name -> the README's number, by where the README states it"""
    v = {}
    bus, clock, camera, e, boom = (row(b) for b in ("bus [B]", "clock [C]", "camera [D]",
                                                     "[E]", "boom [F]"))
    v["mB"] = numbers(bus[4])[0]
    v.update(zip(["IBxx", "IByy", "IBzz", "IBxy", "IBxz", "IByz"], numbers(bus[6])))
    v["LCz"] = -numbers(clock[3])[2]          # (0, 0, -1.5) from the bus mass center
    v["mC"] = numbers(clock[4])[0]
    v["hC"] = numbers(clock[5])[2]            # (0, 0, 0.75)
    ict, _, ica = numbers(clock[6])           # diag(0.35, 0.35, 0)
    v["ICt"], v["ICa"] = ict, ica
    _, v["LDy"], v["LDz"] = numbers(camera[3])
    v["mD"] = numbers(camera[4])[0]
    _, v["hDy"], v["hDz"] = numbers(camera[5])
    v.update(zip(["IDxx", "IDyy", "IDzz", "IDxy", "IDxz", "IDyz"], numbers(camera[6])))
    v["LEy"] = numbers(e[3])[1]
    v["mF"] = numbers(boom[4])[0]
    v["hFy"] = numbers(boom[5])[1]
    ift, ifa, ift2 = numbers(boom[6])
    assert ift == ift2
    v["IFt"], v["IFa"] = ift, ifa
    k, c = numbers(re.search(r"`−\(2000 q_F \+ 10 u_F\)`", README).group(0))
    v.update(kE=k, kF=k, cE=c, cF=c)
    return v


@pytest.mark.parametrize("model", ["satellite.xml", "satellite_small.xml"])
def test_model_uses_the_readmes_numbers(model):
    params = {p.get("name"): float(p.get("value"))
              for p in ET.parse(HERE / model).getroot().iter("parameter")}
    want = readme_values()
    assert len(want) == 32
    assert {k: params.get(k) for k in want} == want
    assert sorted(params) == sorted(want)  # and no number the README does not state
