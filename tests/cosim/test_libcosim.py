"""The spacecraft and the PD controller co-simulated by libcosim (PyPI libcosimpy, the Open
Simulation Platform's engine, which no one here wrote) beside the master of cosim_util.

libcosim's fixed-step algorithm steps both FMUs, then transfers every connection at once: the
controller's torque over [t_k, t_k + h] is the PD law on the spacecraft's state at t_{k-1} (a
one-step delay in the loop). The master reproduces that scheme by updating controller ->
spacecraft before spacecraft -> controller (the controller is direct feedthrough). libcosim
connects outputs only, so the rates come from the spacecraft's clock_rate / camera_rate outputs
(= its states u_C, u_D, which the master reads). libcosim sets no tolerance: the spacecraft then
integrates at its DefaultExperiment tolerance (1e-8), the one the master gives it.
"""

import numpy as np
import pytest

import cosim_util as cu

H = 1e-3
T_END = 2.0
SETPOINTS = (0.5, 0.3)
PLANT = ("clock_angle", "camera_angle", "phi", "theta", "psi", "boom_E", "boom_F", "wx", "wy",
         "wz")
OUTPUT_FOR = {"u_C": "clock_rate", "u_D": "camera_rate"}
SIMULTANEOUS = cu.CONNECTIONS[4:] + cu.CONNECTIONS[:4]

libcosimpy = pytest.importorskip("libcosimpy")


@pytest.fixture(scope="module")
def fmus(kanefmu, build_dir, tmp_path_factory):
    work = tmp_path_factory.mktemp("libcosim")
    plant = cu.build_model(kanefmu, cu.SATELLITE, work / "satellite.fmu")
    ctrl = cu.build_controller(build_dir, work)
    return plant, ctrl


def run_libcosim(plant, ctrl):
    from fmpy import read_model_description
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    ex = CosimExecution.from_step_size(int(round(H * 1e9)))  # nanoseconds
    idx = {"plant": ex.add_local_slave(CosimLocalSlave(fmu_path=str(plant), instance_name="plant")),
           "ctrl": ex.add_local_slave(CosimLocalSlave(fmu_path=str(ctrl), instance_name="ctrl"))}
    vr = {n: {v.name: v.valueReference for v in read_model_description(str(f)).modelVariables}
          for n, f in (("plant", plant), ("ctrl", ctrl))}
    for src, sv, dst, dv in cu.CONNECTIONS:
        sv = OUTPUT_FOR.get(sv, sv)
        assert ex.connect_real_variables(idx[src], vr[src][sv], idx[dst], vr[dst][dv]) == 0, sv
    ex.real_initial_value(idx["ctrl"], vr["ctrl"]["clock_setpoint"], SETPOINTS[0])
    ex.real_initial_value(idx["ctrl"], vr["ctrl"]["camera_setpoint"], SETPOINTS[1])
    obs = CosimObserver.create_time_series()
    ex.add_observer(obs)
    for name in PLANT:
        obs.start_time_series(idx["plant"], vr["plant"][name], CosimVariableType.REAL)
    assert ex.simulate_until(int(round(T_END * 1e9)))
    n = int(round(T_END / H))
    out = {}
    for name in PLANT:
        times, _, values = obs.time_series_real_samples(idx["plant"], vr["plant"][name],
                                                        from_step=0, sample_count=n + 1)
        out[name] = (np.round(np.array(times) / (H * 1e9)).astype(int), np.array(values))
    return out


def test_libcosim_and_master_agree(fmus):
    """same scheme, same FMUs: the spacecraft's trajectories agree to the tolerance (1e-8 of
    their scale; observed 1.5e-9 at most, not bit for bit: libcosim gives the FMU a stop time
    and its own call sequence); with the master's own scheme (no delay) they are 4e-2 rad
    apart, so the agreement is no accident"""
    plant, ctrl = fmus
    lc = run_libcosim(plant, ctrl)
    same = cu.run_master(plant, ctrl, T_END, H, SETPOINTS, tolerance=1e-8,
                         connections=SIMULTANEOUS)
    other = cu.run_master(plant, ctrl, T_END, H, SETPOINTS, tolerance=1e-8)
    assert len(lc["clock_angle"][0]) >= T_END / H - 1
    for name in PLANT:
        k, v = lc[name]
        scale = max(np.abs(same[name]).max(), 1e-12)
        assert np.abs(v - same[name][k]).max() <= 1e-8 * scale, name
    k, v = lc["clock_angle"]
    assert np.abs(v - other["clock_angle"][k]).max() > 1e-3
