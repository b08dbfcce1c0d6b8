"""The dependencies each shipped model's modelDescription.xml declares (ModelStructure:
Derivatives and Outputs on states and inputs) against the Jacobian pattern observed on the FMU:
its Model Exchange derivatives and outputs evaluated at random states and inputs, each state
and input moved in turn. The derivatives are a pure function of (t, x, in), so an entry that
does not depend on the moved variable gives the same bits; one that changes is a dependency.

Declared must cover observed (an importer trusting the declaration would otherwise use a wrong
sparse Jacobian), at three random points with large moves so no true dependency hides in
rounding. The kinematical equations der(q) declare exactly what is observed. Elsewhere the
declaration is the structure of the expression DAG and may hold a term that cancels
numerically (the spacecraft's translational speeds reach its rotational equations and cancel;
a tyre force's dependencies vanish while the wheel is off the ground), which FMI allows.
"""

from ctypes import c_double
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model

import fmu_models as fm

MODEL_FILES = fm.model_files()
IDS = [p.stem for p in MODEL_FILES]


def declared(unknowns):
    """{unknown name: set of (state or input) names it depends on} from ModelStructure."""
    out = {}
    for u in unknowns:
        assert u.dependencies is not None, f"{u.variable.name} declares no dependencies"
        out[u.variable.name] = {d.name for d in u.dependencies}
    return out


class MEModel:
    def __init__(self, fmu, unzip):
        self.md = read_model_description(str(fmu))
        self.m = FMU2Model(guid=self.md.guid, unzipDirectory=str(unzip),
                           modelIdentifier=self.md.modelExchange.modelIdentifier,
                           instanceName="structure")
        self.m.instantiate()
        self.m.setupExperiment(startTime=0.0)
        self.m.enterInitializationMode()
        self.m.exitInitializationMode()
        self.m.enterContinuousTimeMode()
        vars_ = self.md.modelVariables
        self.vr = {v.name: v.valueReference for v in vars_}
        self.states = [d.variable.derivative.name for d in self.md.derivatives]
        self.ders = [d.variable.name for d in self.md.derivatives]
        self.inputs = [v.name for v in vars_ if v.causality == "input"]
        self.outputs = [o.variable.name for o in self.md.outputs]

    def evaluate(self, x, u):
        """(derivatives, outputs) at states x and inputs u."""
        n = len(x)
        self.m.setContinuousStates((c_double * n)(*map(float, x)), n)
        if self.inputs:
            self.m.setReal([self.vr[n] for n in self.inputs], list(map(float, u)))
        buf = (c_double * n)()
        self.m.getDerivatives(buf, n)
        dx = np.array(buf[:])
        y = np.array(self.m.getReal([self.vr[n] for n in self.outputs])) if self.outputs \
            else np.zeros(0)
        return dx, y

    def free(self):
        self.m.terminate()
        self.m.freeInstance()


def observed(me, rng, points=3):
    """{unknown name: set of state/input names whose move changed it}, over random points."""
    nx, ni = len(me.states), len(me.inputs)
    names = me.states + me.inputs
    hit = {n: set() for n in me.ders + me.outputs}
    for _ in range(points):
        x = rng.uniform(-0.6, 0.6, nx)
        u = rng.uniform(-0.5, 0.5, ni)
        d0, y0 = me.evaluate(x, u)
        assert np.all(np.isfinite(d0)) and np.all(np.isfinite(y0))
        for j, name in enumerate(names):
            x1, u1 = x.copy(), u.copy()
            if j < nx:
                x1[j] += 0.1 + 0.2 * abs(x1[j])
            else:
                u1[j - nx] += 0.1 + 0.2 * abs(u1[j - nx])
            d1, y1 = me.evaluate(x1, u1)
            for k in np.flatnonzero(d1 != d0):
                hit[me.ders[k]].add(name)
            for k in np.flatnonzero(y1 != y0):
                hit[me.outputs[k]].add(name)
    return hit


@pytest.mark.parametrize("path", MODEL_FILES, ids=IDS)
def test_declared_dependencies_are_the_observed_ones(path, kanefmu, tmp_path):
    fmu = fm.build(kanefmu, path, tmp_path / f"{path.stem}.fmu")
    me = MEModel(fmu, Path(extract(str(fmu), str(tmp_path / "x"))))
    try:
        decl = declared(me.md.derivatives)
        decl.update(declared(me.md.outputs))
        seen = observed(me, np.random.default_rng(sum(map(ord, path.stem))))
    finally:
        me.free()
    assert sorted(decl) == sorted(seen)
    # every der(q) depends on some speed (a der(u) may be 0: the symmetric top's spin rate)
    assert [d for d in me.ders if d.startswith("der(q_") and not seen[d]] == []
    missing = {k: sorted(seen[k] - decl[k]) for k in seen if seen[k] - decl[k]}
    extra = {k: sorted(decl[k] - seen[k]) for k in seen if decl[k] - seen[k]}
    assert missing == {}, f"dependencies not declared: {missing}"
    extra_q = {k: v for k, v in extra.items() if k.startswith("der(q_")}
    assert extra_q == {}, f"kinematical equations declare dependencies not observed: {extra_q}"
