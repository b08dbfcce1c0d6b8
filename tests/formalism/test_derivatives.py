"""Generated derivatives and outputs against the independent reference (tests/ref/).

For every model in models/ (and chain10), with each formulation of u' (Kane's mass matrix and
the recursive articulated-body algorithm, forced with KANEFMU_FORMULATION), at 50 random states (25 at the file's parameters, 25
with every parameter scaled by a random factor in [0.9, 1.1]) with random inputs and time:

    |gen_i - ref_i| <= 1e-10 * max(1, |ref_i|)     for every component i of dx and of y.

satellite_small declares q_phi q_theta q_psi q_E q_F small, so its equations are a truncation:
it is compared exactly (same criterion) at states where those five coordinates are zero, where
the truncation changes nothing, and separately checked to converge to the full equations as
O(eps^2) when they are of size eps.
"""

import zlib

import numpy as np
import pytest

from formalism_util import ALL, FORMULATIONS, Built, ref, sample, state_map

N_STATES = 50
TOL = 1e-10
SMALL = ["phi", "theta", "psi", "E", "F"]


@pytest.fixture(scope="module")
def built(kanefmu, tmp_path_factory):
    return Built(kanefmu, tmp_path_factory)


def worst(gen, want):
    return float(np.max(np.abs(gen - want) / np.maximum(1.0, np.abs(want)), initial=0.0))


def test_layout(built):
    """Sizes, names and start values agree with the model file."""
    for name, path in ALL.items():
        g, r = built(name), ref.load(path)
        assert (g.nx, g.np, g.ni, g.ny) == (r.nx, len(r.p), len(r.input_start),
                                            len(r.model.outputs)), name
        assert g.param_names == [p.name for p in r.model.params], name
        assert g.input_names == [i.name for i in r.model.inputs], name
        assert g.output_names == [o.name for o in r.model.outputs], name
        assert np.allclose(g.p_start, r.p, rtol=1e-15, atol=0), name
        assert np.array_equal(g.in_start, r.input_start), name
        perm = state_map(g, r)
        assert np.allclose(g.x_start, r.x_start[perm], rtol=1e-15, atol=0), name


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("name", list(ALL))
def test_derivatives_and_outputs(name, formulation, built):
    g = built(name, formulation)
    model = ref.read_file(ALL[name])
    p0 = ref.param_defaults(model)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    r0 = ref.Reference(model, p0)
    perm = state_map(g, r0)
    errs = []
    for k in range(N_STATES):
        p = p0 if k < N_STATES // 2 else p0 * rng.uniform(0.9, 1.1, p0.size)
        r = r0 if k < N_STATES // 2 else ref.Reference(model, p)
        x, inp = sample(name, r, rng)
        if name == "satellite_small":
            for d in SMALL:
                x[r.dof_index[d]] = 0.0
        t = rng.uniform(0.0, 10.0)
        d_ref = r.derivatives(t, x, inp)[perm]
        d_gen = g.derivatives(t, x[perm], p, inp)
        y_ref = r.outputs(t, x, inp)
        y_gen = g.outputs(t, x[perm], p, inp)
        e = worst(d_gen, d_ref)
        ey = worst(y_gen, y_ref)
        errs.append(max(e, ey))
        assert e <= TOL, (f"{name} state {k}: dx differs by {e:.3g} (relative)\n"
                          f"x = {x.tolist()}\ninputs = {inp.tolist()}\n"
                          f"ref = {d_ref.tolist()}\ngen = {d_gen.tolist()}")
        assert ey <= TOL, (f"{name} state {k}: outputs differ by {ey:.3g}\n"
                           f"ref = {y_ref.tolist()}\ngen = {y_gen.tolist()}")
    print(f"{name}: worst relative difference {max(errs):.2e}")


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_small_variables_converge(formulation, built):
    """satellite_small with the small coordinates of size eps: its difference from the full
    equations falls like eps^2 (first-order truncation)."""
    g = built("satellite_small", formulation)
    r = ref.load(ALL["satellite_small"])
    perm = state_map(g, r)
    rng = np.random.default_rng(1234)
    for _ in range(5):
        x, inp = sample("satellite_small", r, rng)
        direction = rng.uniform(-1.0, 1.0, len(SMALL))
        errs = []
        for eps in (1e-3, 1e-4):
            xe = x.copy()
            for d, s in zip(SMALL, direction):
                xe[r.dof_index[d]] = eps * s
            errs.append(worst(g.derivatives(0.0, xe[perm], r.p, inp),
                              r.derivatives(0.0, xe, inp)[perm]))
        assert errs[0] > 1e-13, f"the small declaration changes nothing: {errs}"
        assert errs[0] < 1e-4, errs                        # close to the full equations
        assert errs[1] <= max(errs[0] / 30.0, TOL), errs   # and converging as eps^2
