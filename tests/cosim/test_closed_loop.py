"""The spacecraft FMU (kanefmu, models/satellite/satellite.xml) in a larger system: closed
loop with the PD pointing controller FMU, co-simulated by fmpy's container FMU and by the small
master of cosim_util, which follow the same scheme (see cosim_util's docstring). OMSimulator
cannot run on this machine: README.md says why.

A slew of the clock to 0.5 rad and the camera to 0.3 rad from rest, 10 s, communication step
1 ms, CVODE rtol 1e-8 in both FMUs.
"""

import numpy as np
import pytest

import cosim_util as cu

H = 1e-3
T_END = 10.0
SETPOINTS = (0.5, 0.3)
TOL = 1e-8
TRAJECTORIES = ("clock_angle", "camera_angle", "phi", "theta", "psi", "boom_E", "boom_F",
                "Tclock", "Tcamera")


@pytest.fixture(scope="module")
def fmus(kanefmu, build_dir, tmp_path_factory):
    work = tmp_path_factory.mktemp("closed_loop")
    plant = cu.build_model(kanefmu, cu.SATELLITE, work / "satellite.fmu")
    ctrl = cu.build_controller(build_dir, work)
    return plant, ctrl, work


@pytest.fixture(scope="module")
def master(fmus):
    plant, ctrl, _ = fmus
    return cu.run_master(plant, ctrl, T_END, H, SETPOINTS, tolerance=TOL)


@pytest.fixture(scope="module")
def container(fmus):
    plant, ctrl, work = fmus
    fmu = cu.build_container(plant, ctrl, work / "satellite_pointing.fmu", H, SETPOINTS,
                             work / "container")
    return fmu, cu.run_container(fmu, T_END, H, tolerance=TOL)


def test_the_container_fmu_is_valid(container):
    from fmpy.validation import validate_fmu
    fmu, _ = container
    assert validate_fmu(str(fmu)) == []


def test_container_and_master_agree(master, container):
    """Same FMU binaries, same calls with the same arguments in the same order: the same
    floating-point operations, so the runs agree to the last bit (asserted exactly); a different
    scheme is no rounding away (next test)."""
    _, c = container
    assert len(c["time"]) == len(master["time"]) == int(round(T_END / H)) + 1
    assert np.allclose(c["time"], master["time"], rtol=0, atol=1e-9)
    for name in TRAJECTORIES:
        diff = np.max(np.abs(c[name] - master[name]))
        print(f"container - master, {name}: {diff:.3g}")
        assert np.array_equal(c[name], master[name]), \
            f"{name}: container and master differ by {diff:.3g}"


def test_the_comparison_sees_the_coupling_order(fmus, container):
    """The master with the controller -> spacecraft connections updated first (the torque then
    lags the measurement by one step) is far from the container, so the agreement above is
    evidence that the container runs the scheme described, not an accident."""
    plant, ctrl, _ = fmus
    _, c = container
    rev = cu.CONNECTIONS[4:] + cu.CONNECTIONS[:4]
    m = cu.run_master(plant, ctrl, 2.0, H, SETPOINTS, tolerance=TOL, connections=rev)
    n = len(m["time"])
    diff = np.max(np.abs(c["clock_angle"][:n] - m["clock_angle"]))
    print(f"container - master with the reverse order, clock_angle over 2 s: {diff:.3g}")
    assert diff > 1e-3


def test_the_slew_reaches_the_set_points(master):
    """A lightly damped loop (clock: Kd / (2 I) ~ 1/s) that overshoots, then settles: over the
    last 2 s the clock and camera angles stay within 2% of their set-points."""
    t = master["time"]
    late = t >= T_END - 2.0
    for name, sp in zip(("clock_angle", "camera_angle"), SETPOINTS):
        x = master[name]
        overshoot = (np.max(x) - sp) / sp
        err = np.max(np.abs(x[late] - sp)) / sp
        print(f"{name}: overshoot {overshoot:.1%}, largest error over the last 2 s {err:.2%}")
        assert overshoot > 0.1  # it did move, and past the set-point: no trivially settled run
        assert err < 0.02
    # the torques die out with the errors: the PD law leaves no steady torque at the set-point
    for name in ("Tclock", "Tcamera"):
        assert np.max(np.abs(master[name][late])) < 0.02 * np.max(np.abs(master[name]))


def test_the_bus_reacts_against_the_clock(master):
    """No external torque: the clock's slew about b3 turns the bus the other way about b3."""
    assert master["clock_angle"][-1] > 0.4
    assert master["psi"][-1] < 0.0
    # the bus is ~40 times the clock + camera's inertia about b3: its turn is a small fraction
    assert abs(master["psi"][-1]) < 0.1 * master["clock_angle"][-1]
