"""A URDF robot as an FMU, end to end: UR5 built by kanefmu, simulated by fmpy (Model Exchange
with fmpy's CVODE, and Co-Simulation with the FMU's own) with constant joint torques, against
Pinocchio's aba integrated by scipy from the same start."""

import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.integrate import solve_ivp

pin = pytest.importorskip("pinocchio")

from urdf_util import robot  # noqa: E402

TAU = [1.0, -2.0, 0.5, 0.2, -0.1, 0.05]
Q0 = [0.3, -1.0, 1.2, -0.5, 0.4, 0.1]


@pytest.fixture(scope="module")
def ur5(kanefmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("ur5") / "ur5.fmu"
    r = subprocess.run([str(kanefmu), "build", str(robot("ur_description/urdf/ur5_robot.urdf")), "-o",
                        str(out), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_ur5_fmu_follows_pinocchio(ur5, fmi_type):
    model = pin.buildModelFromUrdf(str(robot("ur_description/urdf/ur5_robot.urdf")))
    data = model.createData()
    names = list(model.names)[1:]
    start = {f"q_{n}": q for n, q in zip(names, Q0)}
    start.update({f"tau_{n}": t for n, t in zip(names, TAU)})
    res = simulate_fmu(str(ur5), fmi_type=fmi_type, stop_time=0.5, output_interval=0.05,
                       start_values=start, relative_tolerance=1e-10,
                       output=[f"pos_{n}" for n in names])

    def f(t, x):
        q, v = x[:6], x[6:]
        return np.concatenate([v, pin.aba(model, data, q, v, np.array(TAU))])

    ref = solve_ivp(f, (0, 0.5), np.concatenate([Q0, np.zeros(6)]), t_eval=res["time"], rtol=1e-11,
                    atol=1e-12, method="DOP853")
    got = np.column_stack([res[f"pos_{n}"] for n in names])
    err = np.max(np.abs(got - ref.y[:6].T))
    moved = np.max(np.abs(ref.y[:6, -1] - np.array(Q0)))
    print(f"{fmi_type}: max joint angle difference {err:.2e} rad over a motion of {moved:.2f} rad")
    assert moved > 0.1
    assert err < 1e-5
