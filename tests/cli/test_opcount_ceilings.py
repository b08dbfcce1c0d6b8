"""Operation counts of every shipped model's equations (q', u') stay at or below a ceiling:
a change that makes the generated code bigger (say, the mass-matrix solve in the identity order
instead of the minimum-degree one) fails here. The counts are `kanefmu stats`' (the operators
of the printed C, in the paper's Table 11 categories); lower the ceiling when a change earns it.

The spacecraft's bar is the paper's Table 11 (M. W. Sayers, "Symbolic Vector/Dyadic Multibody
Formalism for Tree-Topology Systems", J. Guidance, Control, and Dynamics 14(6), 1991): AUTOSIM's
full nonlinear code has 628 adds and 791 multiplies, divides and calls.
"""

import json
import subprocess
from pathlib import Path

import pytest

MODELS = Path(__file__).resolve().parents[2] / "models"

# model file stem: (adds, multiplies + divides + function calls) as generated today
CEILINGS = {
    "satellite": (449, 651),
    "satellite_small": (379, 501),
    "satellite_euler": (465, 672),
    "car": (373, 465),
    "chain10": (1354, 1696),
    "double_pendulum_3d": (76, 107),
    "pendulum": (1, 4),
    "top": (11, 29),
}
PAPER_AUTOSIM_FULL = (628, 791)  # Table 11, the spacecraft


def stats(kanefmu, model):
    r = subprocess.run([str(kanefmu), "stats", str(model)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_every_model_has_a_ceiling():
    assert sorted(p.stem for p in MODELS.glob("*/*.xml")) == sorted(CEILINGS)


@pytest.mark.parametrize("name", sorted(CEILINGS))
def test_op_counts_at_most_the_ceiling(kanefmu, name):
    (path,) = MODELS.glob(f"*/{name}.xml")
    s = stats(kanefmu, path)
    # the categories add up as the paper counts them
    assert s["muls_divs_funs"] == s["multiplies"] + s["divides"] + s["functions"]
    adds, mdf = CEILINGS[name]
    assert s["adds"] <= adds and s["muls_divs_funs"] <= mdf, \
        f"{name}: {s['adds']} adds / {s['muls_divs_funs']} mul+div+fn, ceiling {adds} / {mdf}"


def test_spacecraft_beats_the_papers_autosim_figures(kanefmu):
    s = stats(kanefmu, MODELS / "satellite" / "satellite.xml")
    assert s["adds"] <= PAPER_AUTOSIM_FULL[0]
    assert s["muls_divs_funs"] <= PAPER_AUTOSIM_FULL[1]


def test_euler_parameter_spacecraft_within_1_3_of_the_angles(kanefmu):
    """issue 11: the spacecraft with the bus attitude in Euler parameters (no singular attitude;
    four coordinates for three speeds, the rotation from e/|e|) costs at most 1.3 times the
    operations of its derivative with angles"""
    ang = stats(kanefmu, MODELS / "satellite" / "satellite.xml")
    eul = stats(kanefmu, MODELS / "satellite" / "satellite_euler.xml")
    total = lambda s: s["adds"] + s["muls_divs_funs"]  # noqa: E731
    assert eul["dof"] == ang["dof"] == 10
    ratio = total(eul) / total(ang)
    print(f"Euler parameters {total(eul)} ops, angles {total(ang)}: {ratio:.3f}x")
    assert ratio <= 1.3


PAPER_AUTOSIM_SMALL = (442, 514)  # Table 11, "AUTOSIM, using small variables for 8 DOF"


def test_small_variable_spacecraft_against_the_papers_figures(kanefmu, tmp_path):
    """The README's comparison with AUTOSIM's small-variable row: the shipped variant (small
    coordinates) is below its adds and its multiplies, divides and calls; with the speeds of the
    small coordinates declared small too (made here, not shipped) further below both."""
    s = stats(kanefmu, MODELS / "satellite" / "satellite_small.xml")
    assert s["adds"] <= PAPER_AUTOSIM_SMALL[0]
    assert s["muls_divs_funs"] <= PAPER_AUTOSIM_SMALL[1]
    text = (MODELS / "satellite" / "satellite_small.xml").read_text()
    small = '<small names="q_phi q_theta q_psi q_E q_F"/>'
    assert text.count(small) == 1
    speeds = tmp_path / "satellite_small_speeds.xml"
    speeds.write_text(text.replace(
        small, '<small names="q_phi q_theta q_psi q_E q_F u_phi u_theta u_psi u_E u_F"/>'))
    v = stats(kanefmu, speeds)
    print(f"small coordinates {s['adds']} / {s['muls_divs_funs']}, and speeds "
          f"{v['adds']} / {v['muls_divs_funs']}; AUTOSIM {PAPER_AUTOSIM_SMALL}")
    assert v["adds"] <= 296 and v["muls_divs_funs"] <= 409
    assert v["adds"] <= PAPER_AUTOSIM_SMALL[0] and v["muls_divs_funs"] <= PAPER_AUTOSIM_SMALL[1]
