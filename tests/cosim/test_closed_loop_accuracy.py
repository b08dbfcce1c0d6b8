"""The closed loop (the spacecraft and the PD controller FMU, stepped by the master of
cosim_util) against the exact zero-order-hold solution of the same loop: classical RK4 on the
spacecraft's Model Exchange interface (16 substeps per step; fmi2GetDerivatives only, none of the
CS runtime), with the PD law written in the tests (cosim_util.pd_torque) evaluated on the reference's own state at each
communication point and held over the step, as the master's scheme holds it.

The torques change at every 1 ms step, since they follow the state. At rtol 1e-4, 1e-6 and 1e-8
the error must fall with the tolerance and stay within 10x of the error of the spacecraft alone
with torques of the same size held still over the run, at the same rtol (issue 7's acceptance
test for the PD loop).
"""

import ctypes

import numpy as np
import pytest
from fmpy import extract, read_model_description

import cosim_util as cu
from ref.me_rk4 import MEDerivatives, rk4_steps

H = 1e-3
T_END = 1.0
SETPOINTS = (0.5, 0.3)
RTOLS = (1e-4, 1e-6, 1e-8)
# the recorded outputs that are states of the spacecraft (output name -> state name)
STATE_OF = {"clock_angle": "q_C", "camera_angle": "q_D", "phi": "q_phi", "theta": "q_theta",
            "psi": "q_psi", "boom_E": "q_E", "boom_F": "q_F"}


@pytest.fixture(scope="module")
def fmus(kanefmu, build_dir, tmp_path_factory):
    work = tmp_path_factory.mktemp("closed_loop_accuracy")
    plant = cu.build_model(kanefmu, cu.SATELLITE, work / "satellite.fmu")
    ctrl = cu.build_controller(build_dir, work)
    return plant, ctrl, work


def rk4_reference(plant, work, torque, sub):
    """the spacecraft's states at every communication point: RK4 with `sub` substeps per step on
    the ME interface; torque(x) gives (Tclock, Tcamera) from the state at the step's start"""
    md = read_model_description(str(plant))
    d = extract(str(plant), str(work / f"me_{sub}_{id(torque)}"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = [v.name for v in md.modelVariables if v.valueReference < len(md.derivatives)
             and v.causality == "local" and not v.name.startswith("der(")]
    f = MEDerivatives(md, d)
    x = f.states()
    n = int(round(T_END / H))
    out = np.empty((n + 1, f.nx))
    out[0] = x
    col = {nm: i for i, nm in enumerate(names)}
    for k in range(n):
        f.m.setReal([vr["Tclock"], vr["Tcamera"]], list(torque(x, col)))
        x = rk4_steps(f, k * H, x, H / sub, sub)
        out[k + 1] = x
    f.free()
    return {out_name: out[:, col[s]] for out_name, s in STATE_OF.items()}


def pd_loop(x, col):
    return (cu.pd_torque(SETPOINTS[0], x[col["q_C"]], x[col["u_C"]]),
            cu.pd_torque(SETPOINTS[1], x[col["q_D"]], x[col["u_D"]]))


# held still: the loop's torques at t = 0 (the largest it applies), over the whole run
HELD = (cu.pd_torque(SETPOINTS[0], 0.0, 0.0), cu.pd_torque(SETPOINTS[1], 0.0, 0.0))


def held(x, col):
    return HELD


def worst(run, ref):
    """the largest error of any recorded state over the run, relative to its amplitude"""
    return max(float(np.max(np.abs(run[n] - ref[n])) / np.max(np.abs(ref[n]))) for n in ref)


def run_held(plant, rtol):
    """the spacecraft alone in CS with HELD, through the same master loop (no controller)"""
    s = cu.Slave(plant, "held")
    n = int(round(T_END / H))
    out = {name: np.empty(n + 1) for name in STATE_OF}
    try:
        s.fmu.instantiate()
        s.fmu.setupExperiment(tolerance=rtol, startTime=0.0)
        s.fmu.enterInitializationMode()
        s.set(["Tclock", "Tcamera"], HELD)
        s.fmu.exitInitializationMode()
        for k in range(n + 1):
            if k:
                s.fmu.doStep(currentCommunicationPoint=(k - 1) * H, communicationStepSize=H)
            for name, v in zip(STATE_OF, s.get(list(STATE_OF))):
                out[name][k] = v
    finally:
        s.close()
    return out


def test_closed_loop_error_follows_the_tolerance(fmus):
    plant, ctrl, work = fmus
    ref = rk4_reference(plant, work, pd_loop, sub=16)
    # the reference's own error, by Richardson: RK4's error falls 16x when its step halves, so
    # |ref(8 substeps) - ref(16)| is 15x the error of ref(16); it must be far below what is
    # asserted
    ref8 = rk4_reference(plant, work, pd_loop, sub=8)
    ref_err = worst(ref8, ref) / 15
    ref_held = rk4_reference(plant, work, held, sub=16)
    loop, alone = [], []
    for rtol in RTOLS:
        m = cu.run_master(plant, ctrl, T_END, H, SETPOINTS, tolerance=rtol)
        loop.append(worst(m, ref))
        alone.append(worst(run_held(plant, rtol), ref_held))
    print("closed loop", ["%.2e" % e for e in loop], "held", ["%.2e" % e for e in alone],
          "reference's own error %.1e" % ref_err)
    assert ref_err < 0.1 * loop[-1], (ref_err, loop)
    # the loop did move the spacecraft: the clock went most of its way to the set-point
    assert 0.2 < ref["clock_angle"][-1] < 0.8
    assert all(b < a for a, b in zip(loop, loop[1:])) and loop[-1] <= loop[0] / 100, loop
    for rtol, el, eh in zip(RTOLS, loop, alone):
        assert el <= 10 * eh, f"closed loop at rtol {rtol:g}: {el:.2e} > 10x held {eh:.2e}"
