"""The energy functions of the model format (kinetic(), gravity_potential(); docs/model-format.md,
"Energy") and the spacecraft's energy output in Co-Simulation.

- kinetic() and gravity_potential() in the generated code against tests/ref (numpy, its own
  kinematics and 1/2 V^T I V with spatial inertias in N) at random states of the shipped
  models without small variables, both formulations of the generator's choice; a model with
  small variables gets a warning, since their truncation drops the second-order terms.
- The undamped spacecraft's `energy` (kinetic() + the flexure springs' potential,
  energy_variant.py) stays constant in a tight CS run, and its drift over 200 s falls with the
  tolerance for BDF, Adams and DIRK (tests/bench/bench_energy_drift.py has the 1000 s figures).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import energy_variant as ev
import fmu_models as fm
from test_fmu_api import CALLBACKS

TESTS = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TESTS / "formalism"))
from formalism_util import ALL, sample, state_map  # noqa: E402

from ref import generated  # noqa: E402

# every shipped model but the 10-link chain (the pendulum's case, ten times) and the small one
MODELS = ["pendulum", "double_pendulum_3d", "top", "satellite", "car"]
EXTRA = ('  <output name="kf_T" value="kinetic()"/>\n'
         '  <output name="kf_V" value="gravity_potential()"/>\n')


def with_energy(src, out):
    text = Path(src).read_text()
    out.write_text(text.replace("</model>", EXTRA + "</model>"))
    return out


@pytest.mark.parametrize("name", MODELS)
def test_kinetic_and_gravity_against_reference(name, kanefmu, tmp_path):
    path = with_energy(ALL[name], tmp_path / f"{name}.xml")
    g = generated.build(path, kanefmu, tmp_path)
    r = fm.ref.load(path)
    perm = state_map(g, r)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x, inp = sample(name, r, rng)
        T, V = g.outputs(0.0, x[perm], None, inp)[-2:]
        Tr, Vr = r.kinetic_energy(x), r.gravity_potential(x)
        scale = abs(Tr) + abs(Vr)
        assert abs(T - Tr) <= 1e-12 * scale, (name, T, Tr)
        assert abs(V - Vr) <= 1e-12 * scale, (name, V, Vr)
        assert Tr > 0.0


def test_small_variables_warn(kanefmu, tmp_path):
    path = with_energy(ALL["satellite_small"], tmp_path / "small.xml")
    r = subprocess.run([str(kanefmu), "stats", str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "kinetic() in a model with small variables" in r.stderr, r.stderr
    assert "gravity_potential() in a model with small variables" in r.stderr, r.stderr


@pytest.fixture(scope="module")
def sat(kanefmu, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("energy")
    fmu = fm.build(kanefmu, ev.write(tmp / "satellite_energy.xml"), tmp / "satellite_energy.fmu")
    return read_model_description(str(fmu)), extract(str(fmu), str(tmp / "x"))


def energy_run(sat, method, rtol, t_end, h, scene="boom"):
    """the energy after every communication step of an undamped CS run"""
    md, d = sat
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="energy")
    s.instantiate(callbacks=CALLBACKS)
    s.setInteger([vr["solver.method"]], [method])
    start = {**ev.UNDAMPED, **ev.SCENES[scene]}
    s.setReal([vr[k] for k in start], list(start.values()))
    s.setupExperiment(tolerance=rtol, startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    e = [s.getReal([vr["energy"]])[0]]
    for k in range(int(round(t_end / h))):
        s.doStep(k * h, h)
        e.append(s.getReal([vr["energy"]])[0])
    s.terminate()
    s.freeInstance()
    return np.array(e)


def drift(e):
    return np.abs(e - e[0]).max() / e[0]


@pytest.mark.parametrize("scene", list(ev.SCENES))
def test_energy_is_conserved(sat, scene):
    """BDF at rtol 1e-11 over 50 s: the energy stays at its start value (2e-5 J of the boom's
    vibration, 0.1155 J tumbling) to within 1e-6 of it"""
    e = energy_run(sat, 0, 1e-11, 50.0, 0.1, scene)
    print(f"{scene}: E0 = {e[0]:.6g} J, drift {drift(e):.2e}")
    assert e[0] > 0.0 and drift(e) < 1e-6


@pytest.mark.parametrize("method", [0, 1, 4])
def test_energy_drift_falls_with_the_tolerance(sat, method):
    """the boom's vibration over 200 s: the energy a run of BDF (0), Adams (1) or DIRK (4) loses
    (numerical damping) or gains shrinks at least tenfold with each hundredfold tighter
    tolerance, from 1e-5 on. (At 1e-4 Adams is not yet in its asymptotic range: 1e-4 and 1e-5
    give nearly the same drift, about 1.5e-2, and at 1e-4 it moves with the rounding of the
    equations: 1.7e-2 or 2.6e-2 for the same equations with their operations in another
    order.)"""
    d = [drift(energy_run(sat, method, rtol, 200.0, 0.1)) for rtol in (1e-5, 1e-7, 1e-9)]
    print(f"solver.method {method}: drift at rtol 1e-5, 1e-7, 1e-9: "
          + ", ".join(f"{x:.2e}" for x in d))
    assert d[0] > 10 * d[1] > 100 * d[2], d


def test_kinetic_in_a_moment(kanefmu, tmp_path):
    """kinetic() in a load (a drag growing with the kinetic energy): the derivatives agree with
    tests/ref's, which evaluates the same expression with its own kinematics"""
    text = ALL["pendulum"].read_text().replace(
        "</model>", '  <moment name="drag" body="arm" vector="-0.1*kinetic()*u_theta*arm.y" '
        'reaction="N"/>\n</model>')
    path = tmp_path / "pendulum_drag.xml"
    path.write_text(text)
    g = generated.build(path, kanefmu, tmp_path)
    r, plain = fm.ref.load(path), fm.ref.load(ALL["pendulum"])
    inp = np.array([0.2])
    for x in (np.array([0.7, 1.3]), np.array([-2.0, 4.0])):
        want = r.derivatives(0.0, x, inp)
        assert np.allclose(g.derivatives(0.0, x, None, inp), want, rtol=1e-13, atol=0)
        assert abs(want[1] - plain.derivatives(0.0, x, inp)[1]) > 0.1  # the drag acts
