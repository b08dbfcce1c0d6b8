"""Shared by tests/formalism: the models compared, their state ranges, building generated code."""

import contextlib
import os
import sys
from pathlib import Path

import numpy as np

TESTS = Path(__file__).resolve().parents[1]
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))

import ref  # noqa: E402
from ref import generated  # noqa: E402
from ref.sampling import random_state  # noqa: E402

MODELS = TESTS.parent / "models"

ALL = {
    "pendulum": MODELS / "pendulum" / "pendulum.xml",
    "double_pendulum_3d": MODELS / "double_pendulum_3d" / "double_pendulum_3d.xml",
    "chain10": MODELS / "chain" / "chain10.xml",
    "top": MODELS / "top" / "top.xml",
    "satellite": MODELS / "satellite" / "satellite.xml",
    "satellite_small": MODELS / "satellite" / "satellite_small.xml",
    "satellite_euler": MODELS / "satellite" / "satellite_euler.xml",
    "car": MODELS / "car" / "car.xml",
}


def sample(name, r, rng):
    """(x, inputs) for model `name`: broad but physically sensible states."""
    if name == "pendulum":
        x = random_state(r, rng, np.pi, 5.0)
    elif name == "double_pendulum_3d":
        x = random_state(r, rng, np.pi, 3.0)
    elif name == "chain10":
        x = random_state(r, rng, 1.5, 2.0)
    elif name == "top":
        x = random_state(r, rng, 1.0, 5.0, u_ranges={"c": (-50.0, 50.0)})
    elif name.startswith("satellite"):
        x = random_state(r, rng, 1.0, 1.0)
    elif name == "car":
        R = r.pmap["Rw"]
        v = rng.uniform(0.0, 30.0)
        q_ranges = {"x": (-10, 10), "y": (-10, 10), "z": (-0.1, 0.1), "yaw": (-np.pi, np.pi),
                    "pitch": (-0.1, 0.1), "roll": (-0.1, 0.1)}
        u_ranges = {"x": (v, v), "y": (-2, 2), "z": (-0.5, 0.5), "yaw": (-0.5, 0.5),
                    "pitch": (-0.5, 0.5), "roll": (-0.5, 0.5)}
        for c in ("fl", "fr", "rl", "rr"):
            q_ranges["s" + c] = (-0.05, 0.05)
            q_ranges["w" + c] = (-np.pi, np.pi)
            u_ranges["s" + c] = (-0.5, 0.5)
            u_ranges["w" + c] = (0.8 * v / R, 1.2 * v / R)
        x = random_state(r, rng, 1.0, 1.0, q_ranges, u_ranges)
    else:
        raise KeyError(name)
    if r.euler:
        # Euler parameters of the sampled angles, scaled off the unit sphere: the equations
        # use e/|e|, as an importer's integrator drifting in |e| needs
        x = r.from_angles(x)
        for ks in r.euler_coords.values():
            x[ks] *= rng.uniform(0.5, 2.0)
    ranges = {"T": 2.0, "Tclock": 5.0, "Tcamera": 5.0, "steer": 0.1, "Tdrive": 300.0}
    inp = np.array([rng.uniform(-ranges[i.name], ranges[i.name]) for i in r.model.inputs])
    return x, inp


# the two formulations of u' (src/mb): KANEFMU_FORMULATION forces one
FORMULATIONS = ("kane", "recursive")


@contextlib.contextmanager
def formulation_env(formulation):
    """KANEFMU_FORMULATION set to `formulation` (None: unset, the generator's choice)."""
    old = os.environ.get("KANEFMU_FORMULATION")
    if formulation is None:
        os.environ.pop("KANEFMU_FORMULATION", None)
    else:
        os.environ["KANEFMU_FORMULATION"] = formulation
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("KANEFMU_FORMULATION", None)
        else:
            os.environ["KANEFMU_FORMULATION"] = old


class Built:
    """Generated code per model (and formulation: None for the generator's choice), built once
    per test module."""

    def __init__(self, kanefmu, tmp_path_factory):
        self.kanefmu, self.tmp, self.cache = kanefmu, tmp_path_factory, {}

    def __call__(self, name, formulation=None):
        key = (name, formulation)
        if key not in self.cache:
            with formulation_env(formulation):
                self.cache[key] = generated.build(ALL[name], self.kanefmu,
                                                  self.tmp.mktemp(f"{name}_{formulation}"))
        return self.cache[key]


def state_map(g, r):
    """x_generated = x_reference[perm] (identity when the generated names are not q_/u_ names)."""
    perm = generated.state_permutation(g.state_names, r.state_names())
    return np.arange(r.nx) if perm is None else perm
