"""A 3-rotation joint with Euler parameters (coordinates="euler", docs/model-format.md) against an
independent integration, and the singularity warning of the same joint with angles.

The scene: a tumbling bus (one free rigid body, principal inertias 115, 316, 400 kg m2, no
loads) whose attitude passes exactly through the singular attitude of its 1-2-3 angles (second
angle 90 deg) at t = T_SING: its state there is chosen, and the initial state is that state
integrated back to t = 0. The reference integrates quaternion kinematics e' = e (x) (0, w) / 2
and Euler's equations I w' = -w x I w with scipy's DOP853 at rtol 1e-13, written here: it shares
no code with the generator or tests/ref.
"""

import ctypes
import shutil
import subprocess
import warnings
import zipfile

import numpy as np
import pytest
from fmpy import calloc, free, read_model_description, simulate_fmu
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                       fmi2Warning)
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

INERTIA = np.array([115.0, 316.0, 400.0])
T_SING, T_END, DT = 1.0, 3.0, 0.05
# the state at T_SING: angles (0.3, pi/2, -0.4) and a rate mostly about the intermediate axis
Q_SING, W_SING = (0.3, np.pi / 2, -0.4), np.array([0.08, 0.8, 0.05])
TOL = 1e-8


def bus_model(coordinates):
    extra = ' coordinates="euler"' if coordinates == "euler" else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<model name="bus_{coordinates}" description="a tumbling bus">
  <parameter name="Ixx" value="{INERTIA[0]}" unit="kg.m2"/>
  <parameter name="Iyy" value="{INERTIA[1]}" unit="kg.m2"/>
  <parameter name="Izz" value="{INERTIA[2]}" unit="kg.m2"/>
  <body name="bus" parent="N" mass="410" inertia="Ixx, Iyy, Izz, 0, 0, 0">
    <rotation dofs="x y z" axes="1 2 3"{extra}/>
  </body>
  <output name="ax" unit="rad" value="q_x"/>
  <output name="ay" unit="rad" value="q_y"/>
  <output name="az" unit="rad" value="q_z"/>
  <experiment start="0" stop="{T_END}" tolerance="1e-10"/>
</model>
"""


def rhs(t, y):
    e, w = y[:4], y[4:]
    de = 0.5 * np.concatenate([[-e[1:] @ w], e[0] * w + np.cross(e[1:], w)])
    dw = -np.cross(w, INERTIA * w) / INERTIA
    return np.concatenate([de, dw])


def quat(q):
    """scalar-first quaternion of the 1-2-3 body-fixed angles q"""
    x, y, z, w = Rotation.from_euler("XYZ", q).as_quat()
    return np.array([w, x, y, z])


def angles(R):
    """1-2-3 angles of rotation matrices (scipy's; at the singular attitude, where the first
    and third are not defined, it warns and sets the third to 0)"""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(R).as_euler("XYZ")


def matrix(e):
    """rotation matrix (columns: body axes in N) of e/|e|, e scalar first"""
    e = np.asarray(e, float)
    return Rotation.from_quat(np.concatenate([e[..., 1:], e[..., :1]], axis=-1)).as_matrix()


@pytest.fixture(scope="module")
def reference():
    y_sing = np.concatenate([quat(Q_SING), W_SING])
    back = solve_ivp(rhs, (T_SING, 0.0), y_sing, method="DOP853", rtol=1e-13, atol=1e-14)
    y0 = back.y[:, -1]
    t = np.round(np.arange(0.0, T_END + DT / 2, DT), 12)
    fwd = solve_ivp(rhs, (0.0, T_END), y0, method="DOP853", rtol=1e-13, atol=1e-14, t_eval=t,
                    dense_output=True)
    return {"y0": y0, "t": t, "y": fwd.y.T, "sol": fwd.sol}


@pytest.fixture(scope="module")
def fmus(kanefmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("euler")
    out = {}
    for c in ("euler", "angles"):
        (d / f"bus_{c}.xml").write_text(bus_model(c))
        fmu = d / f"bus_{c}.fmu"
        r = subprocess.run([str(kanefmu), "build", str(d / f"bus_{c}.xml"), "-o", str(fmu)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        unzip = d / f"bus_{c}"
        with zipfile.ZipFile(fmu) as z:
            z.extractall(unzip)
        out[c] = (fmu, unzip)
    yield out
    shutil.rmtree(d, ignore_errors=True)


def test_the_scene_passes_the_singular_attitude(reference):
    """the reference goes through q2 = 90 deg at T_SING (to its tolerance), tumbling about the
    unstable intermediate axis"""
    t = np.linspace(0.0, T_END, 30001)
    ang = angles(matrix(reference["sol"](t)[:4].T))
    margin = np.abs(np.cos(ang[:, 1]))
    assert margin.min() < 1e-6 and abs(t[margin.argmin()] - T_SING) < 1e-3
    assert np.abs(np.cos(ang[0, 1])) > 0.2 and np.abs(np.cos(ang[-1, 1])) > 0.2


def start_values(y0, scale=1.0):
    sv = {f"q_bus_e{k}": float(scale * y0[k]) for k in range(4)}
    sv.update({f"u_{a}": float(y0[4 + k]) for k, a in enumerate("xyz")})
    return sv


def run(fmu, kind, sv, **kw):
    names = [f"q_bus_e{k}" for k in range(4)] + ["u_x", "u_y", "u_z", "ax", "ay", "az"]
    res = simulate_fmu(str(fmu), fmi_type=kind, stop_time=T_END, output_interval=DT,
                       relative_tolerance=1e-10, start_values=sv, output=names, **kw)
    return res, np.array([res[n] for n in names]).T


def check_against_reference(reference, res, x):
    assert np.allclose(res["time"], reference["t"], rtol=0, atol=1e-12)
    y = reference["y"]
    e = x[:, :4]
    # attitude: rotation matrices of e/|e| (e and -e are one attitude); angular velocity
    err_R = np.abs(matrix(e) - matrix(y[:, :4])).max()
    err_w = np.abs(x[:, 4:7] - y[:, 4:]).max()
    # the outputs q_x q_y q_z: the 1-2-3 angles of the same attitude (scipy's, away from the
    # singular instant where the first and third are not defined)
    ang = angles(matrix(y[:, :4]))
    away = np.abs(np.cos(ang[:, 1])) > 1e-3
    err_a = np.abs(x[away, 7:] - ang[away]).max()
    assert np.all(np.isfinite(x))
    return err_R, err_w, err_a


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_euler_parameters_through_the_singularity(fmus, reference, kind):
    """CS (the FMU's CVODE) and ME (fmpy's CVODE) at rtol 1e-10 follow the reference to 1e-8
    in the attitude and the angular velocity, through the attitude where the angles fail"""
    res, x = run(fmus["euler"][0], kind, start_values(reference["y0"]))
    err_R, err_w, err_a = check_against_reference(reference, res, x)
    print(f"{kind}: attitude {err_R:.2e}, angular velocity {err_w:.2e}, angles {err_a:.2e}")
    assert err_R < TOL and err_w < TOL and err_a < 1e-6


def test_model_exchange_is_indifferent_to_the_norm(fmus, reference):
    """ME started with e scaled by 2 (an importer's integrator drifting off the unit sphere, in
    the extreme): the equations use e/|e|, so the attitude, its angles (the outputs) and the
    rates are the same; |e| stays 2"""
    res, x = run(fmus["euler"][0], "ModelExchange", start_values(reference["y0"], 2.0))
    err_R, err_w, err_a = check_against_reference(reference, res, x)
    assert err_R < TOL and err_w < TOL and err_a < 1e-6
    assert np.abs(np.linalg.norm(x[:, :4], axis=1) - 2.0).max() < 1e-7


def test_co_simulation_projects_onto_the_unit_sphere(fmus, reference):
    """CS started with e scaled by 2: after the first step the runtime's projection
    (kf_project) has normalised e, CVODE restarted from it, and the motion is the reference's"""
    res, x = run(fmus["euler"][0], "CoSimulation", start_values(reference["y0"], 2.0))
    n = np.linalg.norm(x[:, :4], axis=1)
    assert n[0] == pytest.approx(2.0, rel=1e-12)
    assert np.abs(n[1:] - 1.0).max() < 1e-8  # the integration's drift since, at rtol 1e-10
    err_R, err_w, _ = check_against_reference(reference, res, x)
    assert err_R < TOL and err_w < TOL


def recording_callbacks(messages):
    """FMI callbacks whose logger appends (status, message) to `messages`. The runtime hands
    the logger a formatted message, so no native proxy is needed: fmpy's simulate_fmu(logger=)
    installs one that keeps the Python logger in a process-wide slot, which dangles once the
    run is over and crashed a later test's FMU when it logged (test_sweep)."""
    def logger(env, name, status, category, message):
        messages.append((status, message.decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def instance(fmu, unzip, kind, cb, name):
    md = read_model_description(str(fmu))
    cls, ident = ((FMU2Slave, md.coSimulation.modelIdentifier) if kind == "CoSimulation"
                  else (FMU2Model, md.modelExchange.modelIdentifier))
    f = cls(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier=ident, instanceName=name)
    f.instantiate(callbacks=cb, loggingOn=True)
    return md, f


def angle_start(y0):
    q = Rotation.from_matrix(matrix(y0[:4])).as_euler("XYZ")
    sv = {f"q_{a}": float(q[k]) for k, a in enumerate("xyz")}
    sv.update({f"u_{a}": float(y0[4 + k]) for k, a in enumerate("xyz")})
    return sv


def singular_warnings(messages):
    return [m for st, m in messages if st == fmi2Warning and "singular attitude" in m]


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_angles_warn_once_per_crossing(fmus, reference, kind):
    """the angle version through the same scene: one warning through the logger when the
    second angle comes within 5 deg of 90 deg (once per entry), and no NaN"""
    messages = []
    cb = recording_callbacks(messages)
    md, f = instance(*fmus["angles"], kind, cb, "warn")
    names = ["q_x", "q_y", "q_z", "u_x", "u_y", "u_z", "ax", "ay", "az"]
    try:
        res = simulate_fmu(str(fmus["angles"][1]), fmi_type=kind, stop_time=T_END,
                           output_interval=DT, relative_tolerance=1e-10,
                           start_values=angle_start(reference["y0"]), output=names,
                           model_description=md, fmu_instance=f, terminate=False)
    except RuntimeError as exc:
        # ME: fmpy's CVODE cannot integrate the angles through the exact singular attitude
        # (q_x' and q_z' are 0/0 there); the importer gives up, the FMU warned before
        assert kind == "ModelExchange" and "mxstep" in str(exc), exc
        res = None
    f.freeInstance()
    if res is not None:
        x = np.array([res[n] for n in names]).T
        assert np.all(np.isfinite(x))
        # within the margin for several output points, yet warned once
        assert np.sum(np.abs(np.cos(x[:, 1])) < np.sin(np.radians(5))) >= 2
    assert not [m for _, m in messages if "not finite" in m], messages
    warned = singular_warnings(messages)
    assert len(warned) == 1, messages
    assert "q_y = +-90 deg" in warned[0] and "body 'bus'" in warned[0]
    t_warn = float(warned[0].split("at t = ")[1].split()[0])
    assert abs(t_warn - T_SING) < 0.2


def test_exactly_at_ninety_degrees_never_nan(fmus):
    """the angle version at q_y = pi/2 exactly (cos q_y = 6e-17): ME derivatives are finite or
    refused with a status; a CS step from there is finite or discarded, never NaN"""
    messages = []
    cb = recording_callbacks(messages)
    state = {"q_x": 0.3, "q_y": np.pi / 2, "q_z": -0.4, "u_x": 0.08, "u_y": 0.8, "u_z": 0.05}

    md, me = instance(*fmus["angles"], "ModelExchange", cb, "me90")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ders = [vr[f"der(q_{a})"] for a in "xyz"] + [vr[f"der(u_{a})"] for a in "xyz"]
    me.setupExperiment(startTime=0.0)
    me.enterInitializationMode()
    me.setReal([vr[k] for k in state], list(state.values()))
    me.exitInitializationMode()
    me.enterContinuousTimeMode()
    try:
        d = np.array(me.getReal(ders))
        assert np.all(np.isfinite(d)), d
    except Exception as exc:  # a refusal is a status, logged
        assert getattr(exc, "status", None) is not None, exc
    me.terminate()
    me.freeInstance()

    _, cs = instance(*fmus["angles"], "CoSimulation", cb, "cs90")
    cs.setupExperiment(tolerance=1e-10, startTime=0.0)
    cs.enterInitializationMode()
    cs.setReal([vr[k] for k in state], list(state.values()))
    cs.exitInitializationMode()
    names = ["q_x", "q_y", "q_z", "u_x", "u_y", "u_z", "ax", "ay", "az"]
    t = 0.0
    for _ in range(4):
        try:
            cs.doStep(t, DT)
        except Exception as exc:
            assert getattr(exc, "status", None) is not None, exc
            break
        t += DT
        v = np.array(cs.getReal([vr[n] for n in names]))
        assert np.all(np.isfinite(v)), v
    assert len(singular_warnings(messages)) == 1, messages
    cs.terminate()
    cs.freeInstance()


def test_warning_is_rearmed_when_the_state_leaves_the_margin(fmus):
    """ME, states set directly: into the margin (warns), deeper in (no second warning), out to
    1.2 times the margin and in again (not re-armed: no chatter at its edge), out past 1.5
    times it (re-armed), in again (warns again): one warning per entry"""
    messages = []
    cb = recording_callbacks(messages)
    md, me = instance(*fmus["angles"], "ModelExchange", cb, "rearm")
    me.setupExperiment(startTime=0.0)
    me.enterInitializationMode()
    me.exitInitializationMode()
    me.enterContinuousTimeMode()
    low = np.sin(np.radians(5))
    counts = []
    for q2 in (1.0, np.pi / 2 - 0.8 * low, np.pi / 2 - 0.1 * low, -np.pi / 2 + 1.2 * low,
               np.pi / 2 - 0.5 * low, 1.0, -np.pi / 2 + 0.5 * low):
        me.setContinuousStates((ctypes.c_double * 6)(0.3, q2, -0.4, 0.0, 0.8, 0.0), 6)
        me.completedIntegratorStep()
        counts.append(len(singular_warnings(messages)))
    assert counts == [0, 1, 1, 1, 1, 1, 2], counts
    me.terminate()
    me.freeInstance()
