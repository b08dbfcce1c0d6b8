"""Where the solvers fail, as tests that assert the boundary (issue 11 item 4, issue 7 item 5):
the spacecraft (models/satellite) with its boom's flexure stiffness kE = kF raised 10^2, 10^4
and 10^6 times (2e5 .. 2e9 N.m/rad: a lightly damped mode at 54 .. 5443 rad/s), the boom
deflected by its nominal (1e-6 rad) and the motors' torques switched at half time, over 0.1 s
of 10 ms communication steps.

The reference shares no code with the CS runtime: scipy's DOP853 on the FMU's Model Exchange
derivatives (fmi2GetDerivatives), the inputs held over each step, at rtol 1e-12, checked
against a run at 1e-10. The error of a run is the largest deviation of each compared state
(the boom angles and the bus's third angle) over the run divided by that state's amplitude,
worst state.

- BDF (solver.method 0) and DIRK (4): the error follows the tolerance at every stiffness.
- Adams (1) on the 2e9 boom at rtol 1e-3: the runtime finds it stiff for Adams, warns, and BDF
  takes the step again (fmi2Warning; the result is BDF's). Without the check it returned fmi2OK
  25x the boom's amplitude off over 1 s (1e5x with the boom 10^8 stiffer; kf_rt_cs.c,
  adams_check). At rtol 1e-7 Adams stays, within its tolerance, and says nothing.
- RK4 (5): stable steps are accurate; a step beyond its stability bound is refused with
  fmi2Discard naming it, the states left at the step's start; solver.maxStep makes it stable.
- The explicit Runge-Kutta method (3): its error control bounds its steps by accuracy on this
  oscillatory mode, so its result keeps the tolerance; where the steps pass the budget
  (10^8) the step is refused with fmi2Discard naming the cause.
"""

import re

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Discard, fmi2OK, fmi2Warning
from scipy.integrate import solve_ivp

import fmu_models as fm
from ref.me_rk4 import MEDerivatives
from test_fmu_api import CALLBACKS, LOG

H = 0.01
T_END = 0.1
K0 = 2000.0  # the model's kE = kF
COMPARED = ["q_E", "q_F", "q_psi"]
X0 = {"q_E": 1e-6, "q_F": -1e-6}


def torques(k):
    return (0.25, 0.15) if k * H < T_END / 2 else (-0.25, -0.15)


@pytest.fixture(scope="module")
def sat(kanefmu, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("stability")
    fmu = fm.build(kanefmu, fm.MODELS / "satellite" / "satellite.xml", tmp / "satellite.fmu")
    md = read_model_description(str(fmu))
    return md, extract(str(fmu), str(tmp / "x")), {v.name: v.valueReference
                                                    for v in md.modelVariables}


def params(scale):
    return {"kE": K0 * scale, "kF": K0 * scale}


_LAMBDA = {}


def lam(sat, scale):
    """the largest eigenvalue modulus of the Jacobian at the start (the boom's faster mode, a
    lightly damped pair near +-5.44 sqrt(scale) i): numpy on central differences of
    fmi2GetDerivatives"""
    if scale not in _LAMBDA:
        f = me(sat, scale)
        x0 = f.states()
        eps = 1e-7 * np.maximum(1e-6, np.abs(x0))
        jac = np.column_stack([(f(0.0, x0 + e) - f(0.0, x0 - e)) / (2 * e[i])
                               for i, e in enumerate(np.diag(eps))])
        f.free()
        _LAMBDA[scale] = float(np.abs(np.linalg.eigvals(jac)).max())
    return _LAMBDA[scale]


def bound(sat, scale, rtol):
    """an error of 100 rtol per period of the boom in the run, each period adding its own"""
    return 100 * max(1.0, T_END * lam(sat, scale) / (2 * np.pi)) * rtol


def me(sat, scale):
    """f(t, x) = fmi2GetDerivatives of a Model Exchange instance at the start state"""
    md, d, vr = sat
    p = params(scale)
    return MEDerivatives(md, d, name="ref", callbacks=CALLBACKS,
                         params={vr[k]: v for k, v in p.items()},
                         start={vr[k]: v for k, v in X0.items()})


def reference(sat, scale, rtol):
    """the compared states after every step: DOP853 on fmi2GetDerivatives"""
    _, _, vr = sat
    f = me(sat, scale)
    x = f.states()
    # the states are the Real value references 0 .. nx-1 in order (kf_model.h)
    idx = [vr[n] for n in COMPARED]
    out = [x[idx]]
    for k in range(int(round(T_END / H))):
        f.m.setReal([vr["Tclock"], vr["Tcamera"]], list(torques(k)))
        sol = solve_ivp(f, (k * H, (k + 1) * H), x, method="DOP853", rtol=rtol, atol=rtol * 1e-8)
        assert sol.success, sol.message
        x = sol.y[:, -1]
        out.append(x[idx])
    f.free()
    return np.array(out)


_REFS = {}


def ref(sat, scale):
    """the reference at rtol 1e-12, and its own error against 1e-10"""
    if scale not in _REFS:
        a, b = reference(sat, scale, 1e-12), reference(sat, scale, 1e-10)
        _REFS[scale] = a, error(b, a)
    return _REFS[scale]


def error(run, ref_states):
    amp = np.abs(ref_states).max(axis=0)
    return float((np.abs(run - ref_states[:len(run)]).max(axis=0) / amp).max())


def cs(sat, scale, method, rtol, max_step=None, h=H, n=None):
    """a CS run: the compared states after each step that passed, the statuses, the messages"""
    md, d, vr = sat
    del LOG[:]
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="stab")
    s.instantiate(callbacks=CALLBACKS)
    s.setInteger([vr["solver.method"]], [method])
    start = {**params(scale), **X0}
    if max_step:
        start["solver.maxStep"] = max_step
    s.setReal([vr[k] for k in start], list(start.values()))
    s.setupExperiment(tolerance=rtol, startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    vx = [vr[k] for k in COMPARED]
    out, status = [s.getReal(vx)], []
    for k in range(n if n is not None else int(round(T_END / h))):
        s.setReal([vr["Tclock"], vr["Tcamera"]], list(torques(k)))
        try:
            status.append(s.fmi2DoStep(s.component, k * h, h, 1))
        except FMICallException as e:
            status.append(e.status)
            break
        out.append(s.getReal(vx))
    after = s.getReal(vx)
    s.terminate()
    s.freeInstance()
    return np.array(out), status, [m for _, _, m in LOG], np.array(after)


@pytest.mark.parametrize("method", [0, 4])
@pytest.mark.parametrize("scale", [1e2, 1e4, 1e6])
def test_implicit_methods_follow_their_tolerance(sat, scale, method):
    """BDF (0) and DIRK (4) at rtol 1e-4, 1e-6, 1e-8: every step fmi2OK, each hundredfold
    tighter tolerance cuts the error at least tenfold, and each is within 100 rtol per period
    of the boom (1 .. 87 periods in 0.1 s); the reference at 1e-12 is better than a run of it
    at 1e-10, whose error is ten times below the tightest run's. (DIRK with ARKODE's default Newton test did not: 0.26 / 3.5e-2 / 4.0e-3 at
    10^6, kf_rt_cs.c, ark_create.)"""
    r, r_err = ref(sat, scale)
    errs = []
    for rtol in (1e-4, 1e-6, 1e-8):
        run, status, _, _ = cs(sat, scale, method, rtol)
        assert status == [fmi2OK] * 10
        errs.append(error(run, r))
    print(f"boom x{scale:g}: solver.method {method} error at rtol 1e-4, 1e-6, 1e-8: "
          + ", ".join(f"{e:.2e}" for e in errs) + f"; reference {r_err:.1e}")
    assert r_err < errs[2] / 10
    assert errs[0] > 10 * errs[1] > 100 * errs[2], errs
    for e, rtol in zip(errs, (1e-4, 1e-6, 1e-8)):
        assert e < bound(sat, scale, rtol), (rtol, e, bound(sat, scale, rtol))


def test_adams_on_the_stiff_boom_switches_to_bdf(sat):
    """the 2e9 boom (10^6) with Adams at rtol 1e-3: the first step finds the model stiff for
    Adams, says so, and returns fmi2Warning with BDF's result; the others are BDF's, fmi2OK"""
    run, status, msgs, _ = cs(sat, 1e6, 1, 1e-3)
    bdf, _, _, _ = cs(sat, 1e6, 0, 1e-3)
    print(f"Adams, 2e9 boom, rtol 1e-3: statuses {status}, error {error(run, ref(sat, 1e6)[0]):.3g}")
    assert status == [fmi2Warning] + [fmi2OK] * 9
    assert sum("stiff for Adams" in m for m in msgs) == 1, msgs
    assert any("bounded by stability" in m and "BDF takes this step again" in m for m in msgs)
    assert np.array_equal(run, bdf)
    assert error(run, ref(sat, 1e6)[0]) < bound(sat, 1e6, 1e-3)


def test_adams_where_it_suits(sat):
    """the same boom at rtol 1e-7, and the 2e5 one (10^2) at 1e-3: Adams keeps the steps
    (fmi2OK, no message) and its error is within the bound BDF's is held to"""
    for scale, rtol in ((1e6, 1e-7), (1e2, 1e-3)):
        run, status, msgs, _ = cs(sat, scale, 1, rtol)
        assert status == [fmi2OK] * 10 and not msgs, msgs
        assert error(run, ref(sat, scale)[0]) < bound(sat, scale, rtol)


def test_rk4_stable_steps_are_fourth_order(sat):
    """RK4 on the 10^4 boom (544 rad/s) with solver.maxStep 1e-3 and 1e-4 (h |lambda| 0.54 and
    0.054): fmi2OK, and a tenth of the step is at least 5000 times better (fourth order)"""
    e = []
    for hmax in (1e-3, 1e-4):
        run, status, msgs, _ = cs(sat, 1e4, 5, 1e-6, max_step=hmax)
        assert status == [fmi2OK] * 10 and not msgs, msgs
        e.append(error(run, ref(sat, 1e4)[0]))
    print(f"RK4, 1e4 boom: error {e[0]:.2e} (maxStep 1e-3), {e[1]:.2e} (1e-4)")
    assert e[0] > 5000 * e[1] and e[1] < 1e-5


@pytest.mark.parametrize("scale, h, max_step", [(1e4, 0.0055, None), (1e4, H, None),
                                                 (1e6, H, 1e-3)])
def test_rk4_beyond_its_stability_bound_is_refused(sat, scale, h, max_step):
    """h |lambda| past 2.78: the first step returns fmi2Discard naming the bound and h |lambda|
    (within 3% of h times lam(), the largest eigenvalue modulus by numpy), and the states stay
    at the step's start. Just
    past the bound (h |lambda| = 2.99: a growth of 1.5 per step) RK4 would return fmi2OK with
    the boom ever further off."""
    run, status, msgs, after = cs(sat, scale, 5, 1e-6, max_step=max_step, h=h, n=18)
    assert status == [fmi2Discard], status
    said = [m for m in msgs if "beyond its stability bound" in m]
    assert len(said) == 1, msgs
    hl = float(re.search(r"h \|lambda\| = ([0-9.e+-]+) >", said[0]).group(1))
    assert hl == pytest.approx((max_step or h) * lam(sat, scale), rel=0.03)
    assert np.array_equal(after, run[0])


def test_erk_keeps_the_tolerance_or_refuses(sat):
    """the explicit Runge-Kutta method on the 2e9 boom at rtol 1e-6: its steps are bounded by
    its accuracy on the fast mode, fmi2OK within the bound; on a boom 100 times stiffer still
    (10^8) the step passes the step budget and is refused with fmi2Discard saying why"""
    run, status, msgs, _ = cs(sat, 1e6, 3, 1e-6)
    assert status == [fmi2OK] * 10 and not msgs, msgs
    assert error(run, ref(sat, 1e6)[0]) < bound(sat, 1e6, 1e-6)
    run, status, msgs, after = cs(sat, 1e8, 3, 1e-5, n=1)
    assert status == [fmi2Discard]
    assert any("step budget" in m and "too fast or stiff" in m for m in msgs), msgs
    assert np.array_equal(after, run[0])


def test_no_failure_message_beside_a_passing_step(sat):
    """the boom 10^8 stiffer with BDF at rtol 1e-7: CVODE's own bound of internal steps per
    call is passed and the step goes on to its end, fmi2OK; no message with the status of a
    failure may reach the importer beside it (a Discard message once did)"""
    _, status, _, _ = cs(sat, 1e8, 0, 1e-7, n=1)
    assert status == [fmi2OK]
    assert not [m for _, s, m in LOG if s > fmi2Warning], LOG
