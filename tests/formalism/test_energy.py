"""Energy conservation of the generated derivatives, integrated for a long run.

The conservative models (pendulum with zero input, double_pendulum_3d, chain10, top, and the
satellite with zero inputs and zero flexure damping) are integrated with scipy's DOP853 at
rtol = atol = 1e-13 using the generated kf_derivatives; the energy is evaluated by the reference
(kinetic + gravitational, plus kE q_E^2/2 + kF q_F^2/2 for the satellite's flexure springs).
Criterion: max_t |E(t) - E(0)| / max(|E(0)|, max_t T(t)) <= 1e-9, T the kinetic energy.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from formalism_util import ALL, FORMULATIONS, Built, random_state, ref, state_map

CASES = {
    # name: (initial state builder, run time [s], parameter overrides, springs)
    "pendulum": (lambda r: np.array([2.0, 0.0]), 100.0, {}, []),
    "double_pendulum_3d": (lambda r: np.array([1.0, -0.7, 0.5, 2.0]), 50.0, {}, []),
    "chain10": (lambda r: random_state(r, np.random.default_rng(7), 0.8, 1.0), 20.0, {}, []),
    "top": (lambda r: np.array([0.3, 0.2, 0.0, 1.0, -0.5, 50.0]), 20.0, {}, []),
    "satellite": (lambda r: np.array([0.1, -0.2, 0.3, 0.05, -0.1, 0.2, 0.4, -0.3, 0.05, -0.04,
                                      0.01, -0.02, 0.03, 0.02, -0.03, 0.05, 0.8, -0.6, 0.1, 0.2]),
                  50.0, {"cE": 0.0, "cF": 0.0}, [("kE", "E"), ("kF", "F")]),
}


@pytest.fixture(scope="module")
def built(kanefmu, tmp_path_factory):
    return Built(kanefmu, tmp_path_factory)


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("name", list(CASES))
def test_energy_drift(name, formulation, built):
    make_x0, t_end, overrides, springs = CASES[name]
    model = ref.read_file(ALL[name])
    p = ref.param_defaults(model)
    names = [pp.name for pp in model.params]
    for k, v in overrides.items():
        p[names.index(k)] = v
    r = ref.Reference(model, p)
    g = built(name, formulation)
    perm = state_map(g, r)
    inv = np.argsort(perm)
    inp = np.zeros(len(r.input_start))
    x0 = make_x0(r)

    def f(t, xg):
        return g.derivatives(t, xg, p, inp)

    sol = solve_ivp(f, (0.0, t_end), x0[perm], method="DOP853", rtol=1e-13, atol=1e-13,
                    t_eval=np.linspace(0.0, t_end, 201))
    assert sol.success, sol.message

    def energy(x):
        e = r.kinetic_energy(x) + r.gravity_potential(x)
        for kname, dof in springs:
            e += 0.5 * r.pmap[kname] * x[r.dof_index[dof]] ** 2
        return e

    xs = sol.y.T[:, inv]
    E = np.array([energy(x) for x in xs])
    T = np.array([r.kinetic_energy(x) for x in xs])
    drift = np.max(np.abs(E - E[0])) / max(abs(E[0]), T.max())
    print(f"{name}: {sol.nfev} evaluations, relative energy drift {drift:.2e}")
    assert drift <= 1e-9
