"""Shared by the FMU tests of generated models: model discovery, building with kanefmu, a
nontrivial initial state per model, the tests/ref reference trajectory and error measures.

The reference (tests/ref) computes the dynamics of a model file numerically, independently of
the generator; it does not apply <small> truncation, so a model with small variables is
compared to it only through the order of the truncation error (see test_models_fmu.py).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np

TESTS = Path(__file__).resolve().parent.parent
REPO = TESTS.parent
MODELS = REPO / "models"

def fmi2_schema():
    """The FMI 2.0 modelDescription schema fmpy's package ships (schema/fmi2/*.xsd): a declared
    dependency, found through the package, never a path outside the repository."""
    from importlib.resources import files
    return Path(str(files("fmpy") / "schema" / "fmi2" / "fmi2ModelDescription.xsd"))


SCHEMA = fmi2_schema()

if str(TESTS) not in sys.path:  # tests/ref is imported as the package `ref`
    sys.path.insert(0, str(TESTS))

import ref  # noqa: E402
from ref.sampling import random_state  # noqa: E402


def model_files():
    """Every model file in models/ (a new model is covered as soon as it is added)."""
    return sorted(MODELS.glob("*/*.xml"))


def build(kanefmu, model, out):
    """kanefmu build MODEL -o out; the FMU path."""
    r = subprocess.run([str(kanefmu), "build", str(model), "-o", str(out)], capture_output=True,
                       text=True)
    assert r.returncode == 0, f"kanefmu build {model} failed ({r.returncode}):\n{r.stderr}"
    assert out.is_file(), f"kanefmu build {model} returned 0 but wrote no {out}"
    return out


# --- the case simulated per model ---------------------------------------------------------

class Case:
    """A model with an initial state x0 = (q, u), constant inputs and a horizon."""

    def __init__(self, path, x0, inputs, t_end, r=None):
        self.path = Path(path)
        self.r = r if r is not None else ref.load(path)
        self.x0 = np.asarray(x0, float)
        if self.r.euler and len(self.x0) == 2 * self.r.n:  # angles given: Euler parameters
            self.x0 = self.r.from_angles(self.x0)
        self.inputs = np.asarray(inputs, float)
        self.t_end = float(t_end)

    @property
    def state_names(self):
        return self.r.state_names()

    @property
    def input_names(self):
        return [i.name for i in self.r.model.inputs]

    def start_values(self):
        """fmpy start_values: every state (the FMU starts them at 0) and every input."""
        sv = dict(zip(self.state_names, map(float, self.x0)))
        sv.update(zip(self.input_names, map(float, self.inputs)))
        return sv


def _car(path, r):
    """Rolling at 12 m/s, slightly steered and driven, with a little heave, pitch, roll and
    their rates, suspension travel, and wheel spins 2% off rolling (tyre slip forces act)."""
    x = np.zeros(2 * r.n)
    n, dof = r.n, r.dof_index
    q = {"z": -0.005, "yaw": 0.1, "pitch": 0.01, "roll": -0.02,
         "sfl": 0.01, "sfr": -0.005, "srl": 0.008, "srr": 0.002,
         "wfl": 0.3, "wfr": -1.0, "wrl": 2.0, "wrr": 0.0}
    u = {"x": 12.0, "y": 0.3, "z": 0.05, "yaw": 0.05, "pitch": -0.04, "roll": 0.1,
         "sfl": 0.05, "sfr": -0.1, "srl": 0.0, "srr": 0.08}
    for k, v in q.items():
        x[dof[k]] = v
    for k, v in u.items():
        x[n + dof[k]] = v
    roll = 12.0 / r.pmap["Rw"]
    for c, f in (("fl", 1.02), ("fr", 0.98), ("rl", 1.01), ("rr", 0.99)):
        x[n + dof["w" + c]] = f * roll
    return Case(path, x, [0.02, 80.0], 0.5, r)


def _small(path, r, eps):
    """satellite-like model with <small> variables: those coordinates and their speeds at
    eps times an O(1) pattern, everything else moderate."""
    x = random_state(r, np.random.default_rng(7), 0.5, 0.5)
    x = small_scaled(r, x, eps)
    ni = len(r.model.inputs)
    return Case(path, x, np.linspace(0.2, -0.1, ni) if ni > 1 else [0.2] * ni, 1.0, r)


def small_scaled(r, x, eps):
    """x with the small coordinates and their speeds set to eps * (a fixed O(1) pattern)."""
    x = np.array(x, float)
    rng = np.random.default_rng(8)
    pattern = rng.choice([-1.0, 1.0], 2 * r.n) * rng.uniform(0.5, 1.0, 2 * r.n)
    for name in r.model.small:
        i = r.dof_index[name[2:]]
        for j in (i, r.n + i):
            x[j] = eps * pattern[j]
    return x


def case_for(path, eps=0.02):
    """The initial state and inputs used for a model (moderate angles and rates)."""
    path = Path(path)
    r = ref.load(path)
    name = path.stem
    ni = len(r.model.inputs)
    if r.model.small:
        return _small(path, r, eps)
    if name == "car":
        return _car(path, r)
    if name == "pendulum":
        return Case(path, [0.6, 1.5], [0.2], 1.0, r)
    if name == "top":
        # tilted by (0.3, 0.2), tumbling slowly, spinning at 30 rad/s about its axis
        return Case(path, [0.3, 0.2, 0.0, 1.0, -0.5, 30.0], [], 1.0, r)
    scales = {"double_pendulum_3d": (0.8, 1.5), "chain10": (0.5, 1.0), "satellite": (0.4, 0.5)}
    qs, us = scales.get(name, (0.5, 0.5))
    x0 = random_state(r, np.random.default_rng(5), qs, us)
    inputs = np.linspace(0.3, -0.2, ni) if ni > 1 else [0.25] * ni
    return Case(path, x0, inputs, 1.0, r)


# --- reference trajectory and error measures ----------------------------------------------

def reference_trajectory(case, t):
    """States at times t by solve_ivp (DOP853, rtol 1e-10) on tests/ref's derivatives."""
    from scipy.integrate import solve_ivp
    r, inp = case.r, case.inputs
    sol = solve_ivp(lambda tt, x: r.derivatives(tt, x, inp), (float(t[0]), float(t[-1])),
                    case.x0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=np.asarray(t))
    assert sol.success, sol.message
    return sol.y.T


def states(result, names):
    """The recorded columns `names` of an fmpy result as an array (samples x names)."""
    return np.column_stack([result[n] for n in names])


def signal_scale(x):
    """Per column: the larger of its range and its magnitude over the run (a constant signal
    is measured against its size, not against a zero range)."""
    x = np.asarray(x)
    return np.maximum(np.ptp(x, axis=0), np.max(np.abs(x), axis=0))


def rel_diff(a, b, scale):
    """Per column max |a - b| over the samples, divided by the column's scale."""
    return np.max(np.abs(np.asarray(a) - np.asarray(b)), axis=0) / scale
