"""The spacecraft with its mechanical energy as an output, for the energy tests
(test_energy_output.py) and the drift benchmark (tests/bench/bench_energy_drift.py).

`energy` = kinetic() (every body, docs/model-format.md "Energy") + the two flexure springs'
potential, which the model states (the generator cannot derive a potential from an arbitrary
moment expression); no gravity. Undamped (cE = cF = 0, set as parameters) it is constant.
"""

from pathlib import Path

SATELLITE = Path(__file__).resolve().parents[2] / "models" / "satellite" / "satellite.xml"
ENERGY = "kinetic() + 0.5*kE*q_E^2 + 0.5*kF*q_F^2"
UNDAMPED = {"cE": 0.0, "cF": 0.0}
# initial states: the boom's vibration alone (its springs deflected by 1e-4 rad: 2e-5 J, the
# energy a BDF run loses to numerical damping), and a tumbling bus with the clock and camera
# turning and the boom deflected the same (0.1155 J, the springs' 2e-5 J of it)
SCENES = {
    "boom": {"q_E": 1e-4, "q_F": -1e-4},
    "tumble": {"u_phi": 0.01, "u_theta": -0.008, "u_psi": 0.012, "u_C": 0.05, "u_D": -0.03,
               "q_E": 1e-4, "q_F": -1e-4},
}


def write(out: Path) -> Path:
    """satellite.xml with the output `energy`, written to out"""
    text = SATELLITE.read_text()
    line = (f'  <output name="energy" unit="J" value="{ENERGY}"\n'
            '          description="kinetic energy of all bodies + the flexure springs\' potential"/>\n')
    assert text.count("</model>") == 1
    out.write_text(text.replace("</model>", line + "</model>"))
    return out
