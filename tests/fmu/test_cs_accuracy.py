"""Co-Simulation of the spacecraft (models/satellite) against the exact zero-order-hold
solution of the same sampled inputs: classical RK4 on the FMU's own Model Exchange interface
(fmi2GetDerivatives only, none of the CS runtime), 2 substeps per 1 ms communication step, the
inputs held over each step as the master holds them. Per state, the largest error over the run
relative to the state's largest magnitude must be within 100x the tolerance at rtol 1e-6, the
boom angles (microradians) included: each state's absolute tolerance is rtol times the nominal
the model gives it (<nominal>, written to modelDescription.xml). Also: the nominals reach
modelDescription.xml and fmi2GetNominalsOfContinuousStates, and a CS instance without a
tolerance from the importer integrates at the model's DefaultExperiment tolerance."""

import ctypes
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave

from fmu_models import MODELS, build
from ref.me_rk4 import MEDerivatives, rk4_steps

H = 1e-3
T_END = 6.0
AMP = (0.0025, 0.0015)  # N.m, clock and camera motor


def profile(name, k, n, rng):
    """the shape of the torques at step k of n"""
    if name == "sine":
        return math.sin(2 * math.pi * k / n)
    if name == "held":
        return 1.0
    s = 1.0 if k < n // 2 else -1.0
    if name == "dither":
        s += 0.2 * (rng.random() - 0.5)
    return s


@pytest.fixture(scope="module")
def sat(kanefmu, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cs_accuracy")
    fmu = build(kanefmu, MODELS / "satellite" / "satellite.xml", tmp / "satellite.fmu")
    md = read_model_description(str(fmu))
    d = extract(str(fmu), str(tmp / "x"))
    return md, d


def new(md, d, cls, name):
    mi = md.coSimulation.modelIdentifier if cls is FMU2Slave else md.modelExchange.modelIdentifier
    f = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=mi, instanceName=name)
    f.instantiate()
    return f


def states(md):
    return [v for v in md.modelVariables if v.valueReference < len(md.derivatives)
            and v.causality == "local" and not v.name.startswith("der(")]


def inputs_per_step(name, n):
    rng = np.random.default_rng(7)
    s = np.array([profile(name, k, n, rng) for k in range(n)])
    return np.column_stack([AMP[0] * s, AMP[1] * s])


def rk4_zoh(md, d, u, sub=2, du=None):
    """states after every step: RK4 on fmi2GetDerivatives, u[k] held over step k; with du
    (per step, the inputs' first and second derivatives at its start), the input over step k is
    the polynomial u[k] + du[k][0] s + du[k][1] s^2 / 2, s the time since the step's start"""
    vin = [md.modelVariables[i].valueReference for i, v in enumerate(md.modelVariables)
           if v.causality == "input"]
    f = MEDerivatives(md, d)
    x = f.states()
    out = np.empty((len(u) + 1, f.nx))
    out[0] = x
    for k in range(len(u)):
        f.m.setReal(vin, list(u[k]))
        if du is not None:
            def polynomial(t, k=k):
                s = t - k * H
                f.m.setReal(vin, list(u[k] + du[k][0] * s + du[k][1] * s * s / 2))
            f.before = polynomial
        x = rk4_steps(f, k * H, x, H / sub, sub)
        out[k + 1] = x
    f.free()
    return out


def cs_run(md, d, u, rtol, du=None):
    """CS over the steps of u, stepped as a master does; with du, each step's input derivatives
    (orders 1 and 2) are given with fmi2SetRealInputDerivatives after its values"""
    s = new(md, d, FMU2Slave, "cs")
    vin = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    vx = [v.valueReference for v in states(md)]
    s.setupExperiment(tolerance=rtol, startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    out = np.empty((len(u) + 1, len(vx)))
    out[0] = s.getReal(vx)
    for k in range(len(u)):
        s.setReal(vin, list(u[k]))
        if du is not None:
            for order in (1, 2):
                s.setRealInputDerivatives(vin, [order] * len(vin), list(du[k][order - 1]))
        s.doStep(k * H, H)
        out[k + 1] = s.getReal(vx)
    s.terminate()
    s.freeInstance()
    return out


@pytest.mark.parametrize("name", ["sine", "dither", "bangbang"])
def test_every_state_within_100_rtol(sat, name):
    """each state's relative error <= 100 rtol at rtol 1e-6: inputs new at every 1 ms step
    (sine, dither: ARKODE) or held but for one switch (bangbang: CVODE)"""
    md, d = sat
    n = int(round(T_END / H))
    u = inputs_per_step(name, n)
    ref = rk4_zoh(md, d, u)
    y = cs_run(md, d, u, 1e-6)
    names = [v.name for v in states(md)]
    rel = np.abs(y - ref).max(axis=0) / np.abs(ref).max(axis=0)
    bad = {nm: f"{r:.1e}" for nm, r in zip(names, rel) if not r <= 100 * 1e-6}
    assert not bad, f"{name}: states off by more than 100 rtol (relative to their amplitude): {bad}"
    # the boom does move, by microradians: the check covers it
    for b in ("q_E", "q_F"):
        assert 1e-8 < np.abs(ref[:, names.index(b)]).max() < 1e-4


def test_nominals_reach_the_fmu(sat):
    """the model's <nominal> in modelDescription.xml and from the ME interface; a state
    without one has the default 1"""
    md, d = sat
    nom = {v.name: float(v.nominal) if v.nominal is not None else None for v in states(md)}
    assert nom["q_E"] == 1e-6 and nom["u_x"] == 1e-4
    assert nom["q_C"] == 1.0  # no <nominal>, start value 0: the default
    m = new(md, d, FMU2Model, "nominals")
    m.setupExperiment(startTime=0.0)
    m.enterInitializationMode()
    m.exitInitializationMode()
    nx = len(md.derivatives)
    x = (ctypes.c_double * nx)()
    m.getNominalsOfContinuousStates(x, nx)
    assert list(x) == [nom[v.name] for v in states(md)]
    m.terminate()
    m.freeInstance()


def test_default_tolerance_is_the_models(sat):
    """no tolerance from the importer: CS integrates at DefaultExperiment's (1e-8 for the
    satellite), so its result is the one with that tolerance given, bit for bit, and not the
    one at 1e-6"""
    md, d = sat
    assert md.defaultExperiment.tolerance == "1e-8" or float(md.defaultExperiment.tolerance) == 1e-8
    n = 500
    u = inputs_per_step("bangbang", n)

    def run(tol):
        s = new(md, d, FMU2Slave, "tol")
        vin = [v.valueReference for v in md.modelVariables if v.causality == "input"]
        vx = [v.valueReference for v in states(md)]
        if tol is None:
            s.setupExperiment(startTime=0.0)
        else:
            s.setupExperiment(tolerance=tol, startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.setReal(vin, list(u[0]))
        for k in range(n):
            s.doStep(k * H, H)
        x = s.getReal(vx)
        s.terminate()
        s.freeInstance()
        return x

    none, at8, at6 = run(None), run(1e-8), run(1e-6)
    assert none == at8
    assert none != at6


def worst_relative(md, d, name, rtol, refs):
    """the largest error over the run of any state, relative to that state's amplitude"""
    n = int(round(T_SWEEP / H))
    u = inputs_per_step(name, n)
    if name not in refs:
        refs[name] = rk4_zoh(md, d, u, sub=4)
    ref = refs[name]
    y = cs_run(md, d, u, rtol)
    return float((np.abs(y - ref).max(axis=0) / np.abs(ref).max(axis=0)).max())


T_SWEEP = 2.0


def falls_with_the_tolerance(e):
    """errors at rtol 1e-4, 1e-6, 1e-8: none above the one at a looser rtol, and down by a factor
    100 at least over the sweep. Not strictly at each rtol: once the explicit method has raised
    its order, one internal step per 1 ms communication step can be more accurate than rtol 1e-6
    asks, and rtol 1e-6 and 1e-8 then take the same steps (the same error to 0.2%)"""
    return all(b <= a * 1.01 for a, b in zip(e, e[1:])) and e[-1] <= e[0] / 100


def test_error_follows_the_tolerance_with_new_inputs_at_every_step(sat):
    """inputs new at every 1 ms step (sine, dither): the worst state error falls with rtol over
    1e-4, 1e-6, 1e-8 and stays within 10x of the error with the inputs held still ('held': the
    torques constant over the whole run) at the same rtol (the issue's acceptance test; a CVODE
    restarted at every step was first order: the same error at every rtol)"""
    md, d = sat
    refs = {}
    rtols = (1e-4, 1e-6, 1e-8)
    held = [worst_relative(md, d, "held", r, refs) for r in rtols]
    for name in ("sine", "dither"):
        e = [worst_relative(md, d, name, r, refs) for r in rtols]
        print(name, ["%.2e" % x for x in e], "held", ["%.2e" % x for x in held])
        assert falls_with_the_tolerance(e), (name, e)
        for r, en, eh in zip(rtols, e, held):
            assert en <= 10 * eh, f"{name} at rtol {r:g}: {en:.2e} > 10x held {eh:.2e}"


def sine_with_derivatives(n):
    """the sine torques of inputs_per_step at each step's start, and their first and second
    time derivatives there (per step: an array [d1, d2] of shape (2, 2))"""
    w = 2 * math.pi / (n * H)
    t = np.arange(n) * H
    amp = np.array(AMP)
    u = np.outer(np.sin(w * t), amp)
    du = np.stack([np.outer(w * np.cos(w * t), amp), np.outer(-w * w * np.sin(w * t), amp)],
                  axis=1)
    return u, du


def test_error_follows_the_tolerance_with_input_derivatives(sat):
    """a master that gives each step's inputs as a quadratic (value, first and second derivative
    by fmi2SetRealInputDerivatives): against RK4 on the ME interface with the same quadratic
    inputs, the worst state error falls over rtol 1e-4, 1e-6, 1e-8 and stays within 10x of the
    held-input error at the same rtol; and it is a different problem from the zero-order hold
    (the derivatives are used, not dropped)"""
    md, d = sat
    n = int(round(T_SWEEP / H))
    u, du = sine_with_derivatives(n)
    ref = rk4_zoh(md, d, u, sub=4, du=du)
    ref_zoh = rk4_zoh(md, d, u, sub=4)
    scale = np.abs(ref).max(axis=0)
    # the derivatives matter at this scale: the quadratic and the held inputs part by far more
    # than the errors asserted below
    gap = float((np.abs(ref - ref_zoh).max(axis=0) / scale).max())
    assert gap > 1e-3, gap
    refs = {}
    rtols = (1e-4, 1e-6, 1e-8)
    held = [worst_relative(md, d, "held", r, refs) for r in rtols]
    e = [float((np.abs(cs_run(md, d, u, r, du=du) - ref).max(axis=0) / scale).max())
         for r in rtols]
    print("with derivatives", ["%.2e" % x for x in e], "held", ["%.2e" % x for x in held],
          "quadratic vs hold %.2e" % gap)
    assert falls_with_the_tolerance(e), e
    for r, en, eh in zip(rtols, e, held):
        assert en <= 10 * eh, f"with derivatives at rtol {r:g}: {en:.2e} > 10x held {eh:.2e}"
