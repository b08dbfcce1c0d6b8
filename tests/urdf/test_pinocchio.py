"""URDF robots of example-robot-data, read by kanefmu, against Pinocchio's forward dynamics (aba).

Pinocchio (PyPI `pin`) reads the same URDF file on its own (its own parser, its own recursive
algorithm): the two share nothing but the file. At 20 random states per robot the state
derivatives of the generated code must match Pinocchio's within a relative error of 1e-10
(infinity norm of the difference over that of Pinocchio's derivative). Joint damping and friction
enter as kanefmu documents them (docs/urdf.md); Pinocchio's aba leaves them out, so the test
adds them to its torque. Floating bases (--floating-base) are mapped explicitly: see float_map.
"""

import subprocess

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from ref import generated  # noqa: E402
from urdf_util import ident, robot  # noqa: E402

FRICTION_SPEED = 1e-2  # the reader's default (docs/urdf.md)
NSTATES = 20
TOL = 1e-10

ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", False),
    "panda": ("panda_description/urdf/panda.urdf", False),
    "solo12": ("solo_description/robots/solo12.urdf", True),
    "a1": ("a1_description/urdf/a1.urdf", True),
}


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def euler123_rates(angles, w):
    """Rates of body-fixed x-y-z angles (R = Rx(a) Ry(b) Rz(c)) for body-axis angular velocity w."""
    a, b, c = angles
    cols = np.column_stack([rz(c).T @ ry(b).T @ [1, 0, 0], rz(c).T @ [0, 1, 0], [0, 0, 1]])
    return np.linalg.solve(cols, w)


def composite_cm(model, data, q):
    """Mass center of the base link (the floating body of the generated model), base axes. The
    reader lumps fixed-joint children into their body; Pinocchio keeps the root joint's inertia
    as the sum of all links attached to it rigidly, which is the same body."""
    return model.inertias[1].lever.copy()


@pytest.fixture(scope="module")
def built(kanefmu, tmp_path_factory):
    cache = {}

    def get(name):
        if name not in cache:
            rel, floating = ROBOTS[name]
            path = robot(rel)
            out = tmp_path_factory.mktemp(name)
            args = ["--floating-base"] if floating else []
            cmd = [str(kanefmu), "eqs", str(path), "-o", str(out), "-q", *args]
            r = subprocess.run(cmd, capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
            g = generated.Compiled(generated.compile_model(out / "model.c"))
            m = (pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer()) if floating
                 else pin.buildModelFromUrdf(str(path)))
            cache[name] = (g, m, floating)
        return cache[name]

    return get


def compare(g, model, floating, rng):
    data = model.createData()
    names = list(model.names)[1:]
    joints = [n for n in names if not (floating and n == "root_joint")]
    sidx = {n: i for i, n in enumerate(g.state_names)}
    iidx = {n: i for i, n in enumerate(g.input_names)}
    q = pin.neutral(model)
    v = np.zeros(model.nv)
    tau = np.zeros(model.nv)
    x = np.zeros(g.nx)
    inp = np.zeros(g.ni)
    for n in joints:
        jid = model.getJointId(n)
        iq, iv = model.joints[jid].idx_q, model.joints[jid].idx_v
        d = ident(n)
        q[iq] = rng.uniform(-np.pi, np.pi)
        v[iv] = rng.uniform(-2, 2)
        tau[iv] = rng.uniform(-5, 5)
        x[sidx["q_" + d]], x[sidx["u_" + d]] = q[iq], v[iv]
        inp[iidx["tau_" + d]] = tau[iv]
    if floating:
        ang = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-1.2, 1.2), rng.uniform(-np.pi, np.pi)])
        R = rx(ang[0]) @ ry(ang[1]) @ rz(ang[2])
        p = rng.uniform(-1, 1, 3)
        q[:3] = p
        q[3:7] = pin.Quaternion(R).coeffs()
        v[:6] = rng.uniform(-1, 1, 6)
        c = composite_cm(model, data, q)
        ut = v[:3] + np.cross(v[3:6], c)  # the formalism's speeds: the mass center's velocity
        for k, ax in enumerate("xyz"):
            x[sidx[f"q_base_{ax}"]] = p[k]
            x[sidx[f"u_base_{ax}"]] = ut[k]
            x[sidx[f"q_base_r{ax}"]] = ang[k]
            x[sidx[f"u_base_r{ax}"]] = v[3 + k]
    # joint damping and smoothed Coulomb friction, as the reader adds them
    tau_eff = tau - model.damping * v - model.friction * v / np.sqrt(v**2 + FRICTION_SPEED**2)
    if floating:
        tau_eff[:6] = 0
    a = pin.aba(model, data, q, v, tau_eff)
    xd = g.derivatives(0.0, x, inp=inp)
    want = np.zeros(g.nx)  # derivative k is that of state k (templates/kf_model.h)
    for n in joints:
        jid = model.getJointId(n)
        iv = model.joints[jid].idx_v
        d = ident(n)
        want[sidx["q_" + d]] = v[iv]
        want[sidx["u_" + d]] = a[iv]
    if floating:
        c = composite_cm(model, data, q)
        pdot = R @ v[:3]
        rates = euler123_rates(ang, v[3:6])
        udot_t = a[:3] + np.cross(a[3:6], c)
        for k, ax in enumerate("xyz"):
            want[sidx[f"q_base_{ax}"]] = pdot[k]
            want[sidx[f"u_base_{ax}"]] = udot_t[k]
            want[sidx[f"q_base_r{ax}"]] = rates[k]
            want[sidx[f"u_base_r{ax}"]] = a[3 + k]
    return np.max(np.abs(xd - want)) / np.max(np.abs(want))


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_forward_dynamics_match_pinocchio(built, name):
    g, model, floating = built(name)
    n_moving = model.nv - (6 if floating else 0)
    assert g.nx == 2 * model.nv, (g.state_names, model.nv)
    assert g.ni == n_moving
    rng = np.random.default_rng(20261217)
    errs = [compare(g, model, floating, rng) for _ in range(NSTATES)]
    print(f"{name}: nv={model.nv} max relative error {max(errs):.2e} over {NSTATES} states")
    assert max(errs) <= TOL, errs
