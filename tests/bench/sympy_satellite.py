"""The paper's spacecraft in sympy.physics.mechanics (KanesMethod + cse), with op counts.

A second, independent derivation of the spacecraft of models/satellite/README.md, to
compare with kanefmu's generated code and the paper's Table 11. Run it:

    .venv/bin/python tests/bench/sympy_satellite.py [--quick]

It prints one JSON line per variant and a table. `satellite_derivatives(q, u, inputs)` is the
numerical reference for tests (ordering below).

State ordering (both q and u, 10 each, index 0..9 = paper's 1..10):
  q1..q3  bus origin (= bus mass center) position along n1, n2, n3
  q4..q6  bus body-fixed 1-2-3 rotation angles
  q7      clock about b3;  q8 camera about -c1;  q9 E about b3;  q10 boom F about e1
  u1..u3  b1, b2, b3 components of the velocity of the bus+clock composite mass center
  u4..u6  b1, b2, b3 components of the bus angular velocity
  u7..u10 = q7'..q10'
inputs = (clock motor torque about b3 on the clock, camera motor torque about -c1 on the camera).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import sys
import time

import numpy as np
import sympy as sp
import sympy.physics.mechanics as me
from sympy.printing.pycode import PythonCodePrinter

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import opcount  # noqa: E402

R = sp.Rational

# Published numbers (models/satellite/README.md), as exact rationals so constant folding is exact.
NUMBERS = {
    "mB": R(410), "mC": R("6.8"), "mD": R("57.5"), "mF": R("10.7"),
    "IB11": R(115), "IB22": R(316), "IB33": R(440),
    "IB12": R(-14), "IB13": R(14), "IB23": R("-34.6"),
    "IC": R("0.35"),  # clock: diag(IC, IC, 0) about its mass center
    "ID11": R("4.85"), "ID22": R("2.2"), "ID33": R("5.5"),
    "ID12": R("0.41"), "ID13": R("-0.07"), "ID23": R("0.54"),
    "IF11": R("27.2"), "IF22": R("0.2"), "IF33": R("27.2"),
    "LC": R("1.5"),  # clock origin at -LC b3 from the bus mass center
    "LCc": R("0.75"),  # clock mass center at +LCc c3 from the clock origin
    "LDy": R("0.1"), "LDz": R("0.75"),  # camera joint at (0, -LDy, -LDz) from clock cm, c axes
    "LDcy": R("0.22"), "LDcz": R("0.2"),  # camera cm at (0, LDcy, -LDcz), d axes
    "LE": R("1.2"),  # E origin at (0, -LE, 0) from the bus mass center
    "LF": R("3.3"),  # boom cm at (0, -LF, 0), f axes
    "kE": R(2000), "cE": R(10), "kF": R(2000), "cF": R(10),  # flexure torque -(k q + c u)
}
PARAM_NAMES = list(NUMBERS)
SMALL = (3, 4, 5, 8, 9)  # q4, q5, q6, q9, q10 (0-based)


def build(symbolic: bool) -> dict:
    """KanesMethod on the spacecraft. Returns plain-symbol q, u, inputs, params, the solved
    kinematic equations qd (list), the mass matrix M and forcing f (dynamic equations only)."""
    t0 = time.perf_counter()
    P = {n: sp.Symbol(n) for n in PARAM_NAMES}
    p = P if symbolic else NUMBERS
    q = me.dynamicsymbols("q1:11")
    u = me.dynamicsymbols("u1:11")
    qd = [qi.diff(me.dynamicsymbols._t) for qi in q]
    TC, TD = sp.symbols("TC TD")

    N = me.ReferenceFrame("N")
    B = me.ReferenceFrame("B")
    C = me.ReferenceFrame("C")
    D = me.ReferenceFrame("D")
    E = me.ReferenceFrame("E")
    F = me.ReferenceFrame("F")
    B.orient_body_fixed(N, (q[3], q[4], q[5]), "123")
    w_q = B.ang_vel_in(N)  # in terms of q4'..q6', for the kinematic equations
    B.set_ang_vel(N, u[3] * B.x + u[4] * B.y + u[5] * B.z)
    C.orient_axis(B, B.z, q[6])
    C.set_ang_vel(B, u[6] * B.z)
    D.orient_axis(C, -C.x, q[7])
    D.set_ang_vel(C, u[7] * -C.x)
    E.orient_axis(B, B.z, q[8])
    E.set_ang_vel(B, u[8] * B.z)
    F.orient_axis(E, E.x, q[9])
    F.set_ang_vel(E, u[9] * E.x)

    # bus + clock composite mass center Bc at -P1 b3 from the bus mass center Bo
    P1 = p["mC"] * (p["LC"] - p["LCc"]) / (p["mB"] + p["mC"])
    Bc = me.Point("Bc")
    Bc.set_vel(N, u[0] * B.x + u[1] * B.y + u[2] * B.z)
    Bo = Bc.locatenew("Bo", P1 * B.z)
    Bo.v2pt_theory(Bc, N, B)
    Co = Bo.locatenew("Co", -p["LC"] * B.z)
    Co.v2pt_theory(Bo, N, B)
    Cc = Co.locatenew("Cc", p["LCc"] * C.z)
    Cc.v2pt_theory(Co, N, C)
    Dj = Cc.locatenew("Dj", -p["LDy"] * C.y - p["LDz"] * C.z)
    Dj.v2pt_theory(Cc, N, C)
    Dc = Dj.locatenew("Dc", p["LDcy"] * D.y - p["LDcz"] * D.z)
    Dc.v2pt_theory(Dj, N, D)
    Eo = Bo.locatenew("Eo", -p["LE"] * B.y)
    Eo.v2pt_theory(Bo, N, B)
    Fc = Eo.locatenew("Fc", -p["LF"] * F.y)
    Fc.v2pt_theory(Eo, N, F)

    # kinematic differential equations for the paper's speeds
    vBo = Bo.vel(N)
    kd = [qd[i] - vBo.dot(n) for i, n in enumerate((N.x, N.y, N.z))]
    kd += [w_q.dot(b) - u[3 + i] for i, b in enumerate((B.x, B.y, B.z))]
    kd += [qd[i] - u[i] for i in range(6, 10)]

    bodies = [
        me.RigidBody("bus", Bo, B, p["mB"],
                     (me.inertia(B, p["IB11"], p["IB22"], p["IB33"],
                                 p["IB12"], p["IB23"], p["IB13"]), Bo)),
        me.RigidBody("clock", Cc, C, p["mC"], (me.inertia(C, p["IC"], p["IC"], 0), Cc)),
        me.RigidBody("camera", Dc, D, p["mD"],
                     (me.inertia(D, p["ID11"], p["ID22"], p["ID33"],
                                 p["ID12"], p["ID23"], p["ID13"]), Dc)),
        me.RigidBody("boom", Fc, F, p["mF"],
                     (me.inertia(F, p["IF11"], p["IF22"], p["IF33"]), Fc)),
    ]
    tE = p["kE"] * q[8] + p["cE"] * u[8]
    tF = p["kF"] * q[9] + p["cF"] * u[9]
    loads = [
        (C, TC * B.z), (B, -TC * B.z),  # clock motor, reaction on the bus
        (D, TD * -C.x), (C, -TD * -C.x),  # camera motor about -c1, reaction on the clock
        (E, -tE * B.z), (B, tE * B.z),  # flexure about b3 (E on the bus)
        (F, -tF * E.x), (E, tF * E.x),  # flexure about e1 (F on E)
    ]
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations(bodies, loads)
    t_kane = time.perf_counter() - t0

    # plain symbols instead of functions of time
    qs = sp.symbols("q1:11")
    us = sp.symbols("u1:11")
    rep = dict(zip(q, qs)) | dict(zip(u, us))
    kdd = km.kindiffdict()
    # KanesMethod leaves the solved kinematics as e.g. u5/(sin(q6)**2/cos(q6) + cos(q6));
    # trigsimp of these ten short expressions is what a user would do before generating code
    qdot = [sp.trigsimp(kdd[qd[i]].xreplace(rep)) for i in range(10)]
    M = km.mass_matrix.xreplace(rep)
    f = km.forcing.xreplace(rep)
    for e in list(M) + list(f) + qdot:
        assert not e.has(sp.Derivative, me.dynamicsymbols._t), "time left in the equations"
    t1 = time.perf_counter()
    return {
        "symbolic": symbolic, "q": qs, "u": us, "inputs": (TC, TD),
        "params": [P[n] for n in PARAM_NAMES] if symbolic else [],
        "qdot": qdot, "M": M, "f": f, "P1": P1,
        "time": {"kane": t_kane, "extract": t1 - t0 - t_kane},
    }


def small_variable(model: dict) -> dict:
    """First-order truncation in q4, q5, q6, q9, q10 (the paper's small variables): each
    expression e becomes e|0 + sum_i q_i (de/dq_i)|0 over the small q_i, i.e. the first-order
    Taylor series in eps after q_i -> eps q_i (sin x -> x, cos x -> 1, products of two small
    angles dropped), written grouped by the small angle. Applied to q', M and f; the solve of
    M u' = f is not truncated again."""
    t0 = time.perf_counter()
    small = [model["q"][i] for i in SMALL]
    zero = {x: 0 for x in small}

    def trunc(e):
        return e.subs(zero) + sum(x * e.diff(x).subs(zero) for x in small)

    out = dict(model)
    out["qdot"] = [trunc(e) for e in model["qdot"]]
    out["M"] = model["M"].applyfunc(trunc)
    out["f"] = model["f"].applyfunc(trunc)
    out["time"] = dict(model["time"], small=time.perf_counter() - t0)
    return out


def hoist_params(exprs, params):
    """Replace the parameter-only parts of every sum and product with new symbols (computed
    once, outside the derivative function). Returns (init assignments, new expressions)."""
    pset = set(params)
    cache: dict = {}
    init: list = []

    @functools.lru_cache(maxsize=None)
    def const(e):  # memoised: free_symbols would walk the LUsolve DAG as a tree
        if e.is_Symbol:
            return e in pset
        if e.is_Atom:
            return True
        return all(const(a) for a in e.args)

    def name(e):
        if e not in cache:
            s = sp.Symbol(f"k{len(cache)}")
            cache[e] = s
            init.append((s, e))
        return cache[e]

    @functools.lru_cache(maxsize=None)
    def walk(e):
        if e.is_Atom:
            return e
        if const(e):
            return name(e)
        if e.is_Add or e.is_Mul:
            c = [a for a in e.args if const(a)]
            v = [walk(a) for a in e.args if not const(a)]
            # a lone number stays a number; any group with a parameter becomes one symbol
            if c and not (len(c) == 1 and c[0].is_Number):
                c = [name(e.func(*c))]
            return e.func(*(c + v))
        return e.func(*[walk(a) for a in e.args])

    return init, [walk(e) for e in exprs]


def _cse(exprs):
    # order="none": the canonical ordering walks the trees (exponential in the DAG of the
    # LUsolve result: minutes instead of a fraction of a second); it left the counts unchanged
    # where both were tried
    return sp.cse(exprs, order="none")


def lu_explicit(model: dict) -> dict:
    """u' = M^-1 f by sympy's symbolic LUsolve."""
    t0 = time.perf_counter()
    udot = list(model["M"].LUsolve(model["f"]))
    return {"udot": udot, "time": time.perf_counter() - t0}


def count_variant(name: str, model: dict, how: str) -> dict:
    """how = 'lu': cse over [q', u' from LUsolve]; 'mf': cse over [q', upper triangle of M, f]
    plus the dense numerical LU solve of 10 x 10 (opcount.dense_lu_solve_ops)."""
    t = dict(model["time"])
    lu = None
    if how == "lu":
        lu = lu_explicit(model)
        t["lusolve"] = lu["time"]
        exprs = list(model["qdot"]) + lu["udot"]
    else:
        n = model["M"].rows
        tri = [model["M"][i, j] for i in range(n) for j in range(i, n)]
        exprs = list(model["qdot"]) + tri + list(model["f"])
    res = {"variant": name}
    hoisted = None
    if model["symbolic"]:
        t0 = time.perf_counter()
        init, hexprs = hoist_params(exprs, model["params"])
        ri, di = _cse([e for _, e in init]) if init else ([], [])
        init_ops = opcount.count_cse(ri, di)
        t0c = time.perf_counter()
        hr, hd = _cse(hexprs)
        t["cse_hoisted"] = time.perf_counter() - t0c
        t["hoist"] = t0c - t0
        hoisted = opcount.count_cse(hr, hd)
    t0 = time.perf_counter()
    repl, red = _cse(exprs)
    t["cse"] = time.perf_counter() - t0
    ops = opcount.count_cse(repl, red)
    if how == "mf":
        lu_ops = opcount.dense_lu_solve_ops(model["M"].rows)
        res["ldlt_instead_of_lu"] = (ops + opcount.dense_ldlt_solve_ops(model["M"].rows)).as_dict()
        res["dense_lu"] = lu_ops.as_dict()
        res["M_f_only"] = ops.as_dict()
        ops = ops + lu_ops
        if hoisted is not None:
            hoisted = hoisted + lu_ops
    res["ops"] = ops.as_dict()
    if hoisted is not None:
        res["ops_params_hoisted"] = hoisted.as_dict()
        res["init_ops_params"] = init_ops.as_dict()
    res["time_s"] = {k: round(v, 3) for k, v in t.items()}
    res["time_s"]["total"] = round(sum(t.values()), 3)
    return res, lu


# ---------------------------------------------------------------------------------------------
# numerical reference


_MODEL_CACHE: dict = {}


def _symbolic_model() -> dict:
    if "full_symbolic" not in _MODEL_CACHE:
        _MODEL_CACHE["full_symbolic"] = build(symbolic=True)
    return _MODEL_CACHE["full_symbolic"]


def _compile(args, exprs):
    """A plain-Python function of args returning the list of exprs, through cse. (lambdify
    walks the LUsolve results as trees, which takes minutes; this walks the cse output.)"""
    repl, red = _cse(list(exprs))
    pr = PythonCodePrinter({"fully_qualified_modules": True, "standard": "python3"})
    lines = [f"def _f({', '.join(str(a) for a in args)}):"]
    lines += [f"    {v} = {pr.doprint(e)}" for v, e in repl]
    lines.append(f"    return [{', '.join(pr.doprint(e) for e in red)}]")
    ns = {"math": math}
    exec("\n".join(lines), ns)  # noqa: S102 - our own generated code
    return ns["_f"]


@functools.lru_cache(maxsize=None)
def _numeric_functions():
    m = _symbolic_model()
    args = list(m["q"]) + list(m["u"]) + list(m["inputs"]) + m["params"]
    return _compile(args, m["qdot"]), _compile(args, list(m["M"])), _compile(args, list(m["f"]))


def satellite_derivatives(q, u, inputs=(0.0, 0.0), params=None):
    """(q', u') of the spacecraft, full nonlinear, u' = numpy.linalg.solve(M, f).
    q, u: 10 values each (ordering in the module docstring); inputs: (clock torque, camera
    torque); params: optional dict overriding NUMBERS by name (e.g. {"kE": 0.0})."""
    fq, fM, ff = _numeric_functions()
    pv = {n: float(v) for n, v in NUMBERS.items()}
    if params:
        unknown = set(params) - set(pv)
        if unknown:
            raise KeyError(f"unknown parameters {sorted(unknown)}")
        pv.update({k: float(v) for k, v in params.items()})
    a = [float(x) for x in q] + [float(x) for x in u] + [float(x) for x in inputs]
    a += [pv[n] for n in PARAM_NAMES]
    qdot = np.array(fq(*a), dtype=float)
    M = np.array(fM(*a), dtype=float).reshape(10, 10)
    f = np.array(ff(*a), dtype=float)
    return qdot, np.linalg.solve(M, f)


def paper_qdot(q, u, P1):
    """Eqs. (24) and (29) of the paper, for checking the speed choice."""
    S = np.sin(q)
    Cq = np.cos(q)
    C4, C5, C6, S4, S5, S6 = Cq[3], Cq[4], Cq[5], S[3], S[4], S[5]
    Z1 = P1 * u[4] + u[0]
    Z2 = P1 * u[3] - u[1]
    q1 = C5 * (Z1 * C6 + Z2 * S6) + u[2] * S5
    q2 = -(Z2 * (C6 * C4 - S6 * S4 * S5) - Z1 * (C6 * S5 * S4 + C4 * S6) + u[2] * C5 * S4)
    q3 = u[2] * C5 * C4 + Z1 * (-C6 * C4 * S5 + S6 * S4) - Z2 * (C4 * S5 * S6 + C6 * S4)
    q4 = (u[3] * C6 - u[4] * S6) / C5
    q5 = u[4] * C6 + u[3] * S6
    q6 = u[5] - q4 * S5
    return np.array([q1, q2, q3, q4, q5, q6, u[6], u[7], u[8], u[9]])


def _lamb(model, exprs):
    """Like _compile, with the model's argument list; the function returns a flat array."""
    args = list(model["q"]) + list(model["u"]) + list(model["inputs"]) + model["params"]
    f = _compile(args, list(exprs))
    return (lambda *a: np.array(f(*[float(x) for x in a]), dtype=float)), args


def checks(models: dict, lu_results: dict, rng) -> list:
    """Numerical sanity checks; each entry (name, max error, tolerance)."""
    out = []
    num = models["full_numeric"]
    q = rng.uniform(-1.0, 1.0, 10)
    u = rng.uniform(-1.0, 1.0, 10)
    inp = rng.uniform(-5.0, 5.0, 2)
    pv = [float(NUMBERS[n]) for n in PARAM_NAMES]
    for key, lu in lu_results.items():
        m = models[key]
        extra = pv if m["symbolic"] else []
        a = list(q) + list(u) + list(inp) + extra
        fM, _ = _lamb(m, m["M"])
        ff, _ = _lamb(m, m["f"])
        fl, _ = _lamb(m, lu["udot"])
        ref = np.linalg.solve(fM(*a).reshape(10, 10), ff(*a))
        got = fl(*a)
        out.append((f"{key}: LUsolve u' vs numpy.linalg.solve(M, f)",
                    float(np.max(np.abs(got - ref)) / max(1.0, np.max(np.abs(ref)))), 1e-10))
    # symbolic parameters with the numbers put in = numeric build
    qd_ref, ud_ref = satellite_derivatives(q, u, inp)
    fq, _ = _lamb(num, num["qdot"])
    fM, _ = _lamb(num, num["M"])
    ff, _ = _lamb(num, num["f"])
    a = list(q) + list(u) + list(inp)
    ud_num = np.linalg.solve(fM(*a).reshape(10, 10), ff(*a))
    out.append(("symbolic-parameter build vs numeric build, u'",
                float(np.max(np.abs(ud_num - ud_ref))), 1e-10))
    out.append(("symbolic-parameter build vs numeric build, q'",
                float(np.max(np.abs(fq(*a) - qd_ref))), 1e-12))
    # speed choice: the kinematic equations are the paper's Eqs. (24), (29)
    P1 = float(num["P1"])
    out.append(("q' vs paper Eqs. (24), (29)",
                float(np.max(np.abs(paper_qdot(q, u, P1) - qd_ref))), 1e-12))
    # small-variable model: agrees with the full model to second order in the small angles
    if "small_numeric" in models:
        sm = models["small_numeric"]
        fMs, _ = _lamb(sm, sm["M"])
        ffs, _ = _lamb(sm, sm["f"])
        errs = []
        for h in (1e-2, 1e-3):
            qq = q.copy()
            qq[list(SMALL)] *= h
            a = list(qq) + list(u) + list(inp)
            us = np.linalg.solve(fMs(*a).reshape(10, 10), ffs(*a))
            _, uf = satellite_derivatives(qq, u, inp)
            errs.append(np.max(np.abs(us - uf)))
        # error ratio for a 10x smaller angle: ~100 if the truncation is first-order exact
        out.append(("small-variable u' error ratio h=1e-2 / h=1e-3 (expect ~100, >= 50)",
                    float(errs[0] / errs[1]), None))
    out.extend(physics_checks(rng))
    return out


def physics_checks(rng) -> list:
    """Without damping, stiffness and inputs the kinetic energy is conserved along an RK4
    trajectory (checks the forcing terms against the mass matrix)."""
    m = _symbolic_model()
    # every velocity is linear in u with no explicit-time part, so T = 1/2 u^T M u
    fM, _ = _lamb(m, m["M"])
    zero = {"kE": 0.0, "cE": 0.0, "kF": 0.0, "cF": 0.0}
    pv = {n: float(v) for n, v in NUMBERS.items()} | zero
    pl = [pv[n] for n in PARAM_NAMES]
    x = np.concatenate([rng.uniform(-0.5, 0.5, 10), rng.uniform(-0.5, 0.5, 10)])

    def rhs(x):
        qd, ud = satellite_derivatives(x[:10], x[10:], (0.0, 0.0), zero)
        return np.concatenate([qd, ud])

    def energy(x):
        M = fM(*(list(x[:10]) + list(x[10:]) + [0.0, 0.0] + pl)).reshape(10, 10)
        return 0.5 * x[10:] @ M @ x[10:]

    e0 = energy(x)
    h = 1e-3
    for _ in range(500):
        k1 = rhs(x)
        k2 = rhs(x + h / 2 * k1)
        k3 = rhs(x + h / 2 * k2)
        k4 = rhs(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return [("kinetic energy drift, 0.5 s RK4 h=1e-3, free motion (relative)",
             float(abs(energy(x) - e0) / e0), 1e-9)]


def fmt_row(name, o):
    return (f"{name:<34} {o['adds']:>7} {o['muls']:>7} {o['divs']:>6} {o['calls']:>6} "
            f"{o['mul_div_call']:>8} {o['assigns']:>7} {o['neg']:>5}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="skip the symbolic-parameter LUsolve")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    t_start = time.perf_counter()

    models = {"full_numeric": build(False), "full_symbolic": _symbolic_model()}
    models["small_numeric"] = small_variable(models["full_numeric"])
    models["small_symbolic"] = small_variable(models["full_symbolic"])

    results = []
    lu_results = {}
    plan = [("full_numeric", "lu"), ("full_numeric", "mf"), ("full_symbolic", "lu"),
            ("full_symbolic", "mf"), ("small_numeric", "lu"), ("small_numeric", "mf"),
            ("small_symbolic", "lu"), ("small_symbolic", "mf")]
    for key, how in plan:
        if args.quick and key.endswith("symbolic") and how == "lu":
            continue
        res, lu = count_variant(f"{key}_{how}", models[key], how)
        results.append(res)
        print(json.dumps(res), flush=True)
        if lu is not None:
            lu_results[key] = lu

    print()
    print("Paper, Table 11: AUTOSIM full 628 adds / 791 mul+div+call; small variables 442 / 514;"
          " SD/FAST 709 / 1094")
    hdr = (f"{'variant':<34} {'adds':>7} {'muls':>7} {'divs':>6} {'calls':>6} "
           f"{'mul+div+':>8} {'assigns':>7} {'neg':>5}")
    print(hdr)
    print(f"{'':<34} {'':>7} {'':>7} {'':>6} {'':>6} {'call':>8}")
    for r in results:
        print(fmt_row(r["variant"], r["ops"]))
        if "ops_params_hoisted" in r:
            print(fmt_row("  params hoisted (per call)", r["ops_params_hoisted"]))
            print(fmt_row("  params hoisted (once, init)", r["init_ops_params"]))
        if "M_f_only" in r:
            print(fmt_row("  of which q', M, f", r["M_f_only"]))
            print(fmt_row("  with dense LDL^T instead of LU", r["ldlt_instead_of_lu"]))
    print()
    cols = ("kane", "extract", "small", "lusolve", "cse", "total")
    print("generation time in sympy, s (kane, extract and small are per model and shared by its"
          " lu/mf rows; cse includes the hoisted run)")
    print(f"{'variant':<34} " + " ".join(f"{k:>8}" for k in cols))
    for r in results:
        ts = dict(r["time_s"])
        ts["cse"] = ts.get("cse", 0.0) + ts.get("cse_hoisted", 0.0) + ts.get("hoist", 0.0)
        print(f"{r['variant']:<34} " + " ".join(f"{ts.get(k, 0.0):>8.2f}" for k in cols))
    print()
    ok = True
    t_chk = time.perf_counter()
    for name, err, tol in checks(models, lu_results, rng):
        if tol is None:
            good = err >= 50.0
            print(f"{'ok ' if good else 'BAD'} {name}: {err:.1f}")
        else:
            good = err <= tol
            print(f"{'ok ' if good else 'BAD'} {name}: {err:.2e} (tol {tol:g})")
        ok &= good
    print(f"checks {time.perf_counter() - t_chk:.1f} s")
    print(f"\nwall time {time.perf_counter() - t_start:.1f} s, CPU time {time.process_time():.1f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
