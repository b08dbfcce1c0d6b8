"""Generated model code, loaded for comparison with the reference.

`build(model, kanefmu, workdir)` runs `kanefmu eqs MODEL -o DIR` (which writes DIR/model.c, the
contract templates/kf_model.h), compiles DIR/model.c into a shared library with
`cc -O1 -shared -fPIC -I templates ... -lm` and loads it with ctypes. `Compiled(lib)` wraps any
library implementing kf_model.h (the tests also use a hand-written one).
"""

import ctypes
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[2]
TEMPLATES = REPO_ROOT / "templates"

_D = ctypes.POINTER(ctypes.c_double)


class GenerateError(RuntimeError):
    pass


def generate(model_path, kanefmu, out_dir):
    """kanefmu eqs MODEL -o DIR; returns DIR/model.c."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cmd = [str(kanefmu), "eqs", str(model_path), "-o", str(out_dir)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise GenerateError(f"{' '.join(cmd)} exited with {r.returncode}:\n{r.stderr}{r.stdout}")
    c = out_dir / "model.c"
    if not c.is_file():
        raise GenerateError(f"{' '.join(cmd)} succeeded but wrote no {c}")
    return c


def compile_model(c_file, out_dir=None, cc=None, extra_flags=()):
    """Shared library from a model.c; returns its path."""
    c_file = Path(c_file)
    out_dir = Path(out_dir) if out_dir is not None else c_file.parent
    cc = cc or os.environ.get("CC") or shutil.which("cc") or "gcc"
    lib = out_dir / (c_file.stem + ".so")
    cmd = [cc, "-O1", "-shared", "-fPIC", "-I", str(TEMPLATES), *extra_flags, "-o", str(lib),
           str(c_file), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise GenerateError(f"{' '.join(cmd)} failed:\n{r.stderr}")
    return lib


def build(model_path, kanefmu, workdir):
    """Generate, compile and load the model at model_path in workdir (a fresh directory per
    model: a library path is loaded once per process)."""
    c = generate(model_path, kanefmu, workdir)
    return Compiled(compile_model(c))


def _arr(x, n):
    """A C double array of length max(n, 1) holding x (the contract never reads past n)."""
    buf = (ctypes.c_double * max(n, 1))()
    if n:
        v = np.ascontiguousarray(x, dtype=float).ravel()
        if v.size != n:
            raise ValueError(f"expected {n} values, got {v.size}")
        ctypes.memmove(buf, v.ctypes.data, 8 * n)
    return buf


def _out(buf, n):
    return np.frombuffer(buf, dtype=float, count=n).copy() if n else np.zeros(0)


class Compiled:
    """A loaded library implementing templates/kf_model.h."""

    def __init__(self, lib_path):
        self.path = Path(lib_path)
        lib = self.lib = ctypes.CDLL(str(self.path))
        size = lambda name: ctypes.c_int.in_dll(lib, name).value  # noqa: E731
        self.nx, self.np, self.ni = size("kf_nx"), size("kf_np"), size("kf_ni")
        self.ny, self.nc, self.nz = size("kf_ny"), size("kf_nc"), size("kf_nz")
        self.guid = self._string("kf_guid")
        self.model_name = self._string("kf_model_name")
        self.x_start = self._doubles("kf_x_start", self.nx)
        self.x_nominal = self._doubles("kf_x_nominal", self.nx)
        self.p_start = self._doubles("kf_p_start", self.np)
        self.in_start = self._doubles("kf_in_start", self.ni)
        nreal = 2 * self.nx + self.np + self.ni + self.ny
        names = (ctypes.c_char_p * nreal).in_dll(lib, "kf_real_names")
        self.real_names = [s.decode() for s in names]
        self.state_names = self.real_names[:self.nx]
        self.derivative_names = self.real_names[self.nx:2 * self.nx]
        self.param_names = self.real_names[2 * self.nx:2 * self.nx + self.np]
        k = 2 * self.nx + self.np
        self.input_names = self.real_names[k:k + self.ni]
        self.output_names = self.real_names[k + self.ni:]

        lib.kf_constants.argtypes = [_D, _D]
        lib.kf_constants.restype = ctypes.c_int
        sig = [ctypes.c_double, _D, _D, _D, _D]
        for fn, extra in (("kf_derivatives", [_D]), ("kf_outputs", [_D]),
                          ("kf_event_indicators", [_D]), ("kf_jac_derivatives", [_D, _D]),
                          ("kf_jac_outputs", [_D, _D])):
            f = getattr(lib, fn)
            f.argtypes = sig + extra
            f.restype = None
        self._c_for = None
        self._c = None

    def _string(self, name):
        return ctypes.cast(ctypes.addressof(ctypes.c_char.in_dll(self.lib, name)),
                           ctypes.c_char_p).value.decode()

    def _doubles(self, name, n):
        if n == 0:
            return np.zeros(0)
        return np.array((ctypes.c_double * n).in_dll(self.lib, name)[:], dtype=float)

    # constants are recomputed only when p changes, as the runtime does
    def constants(self, p=None):
        p = self.p_start if p is None else np.asarray(p, float)
        key = p.tobytes()
        if key != self._c_for:
            pa = _arr(p, self.np)
            c = (ctypes.c_double * max(self.nc, 1))()
            rc = self.lib.kf_constants(pa, c)
            if rc != 0:
                raise ValueError(f"kf_constants refused the parameters (returned {rc})")
            self._c_for, self._c, self._pa = key, c, pa
        return self._pa, self._c

    def _args(self, t, x, p, inp):
        pa, c = self.constants(p)
        inp = self.in_start if inp is None else inp
        return ctypes.c_double(t), _arr(x, self.nx), pa, c, _arr(inp, self.ni)

    def derivatives(self, t, x, p=None, inp=None):
        out = (ctypes.c_double * max(self.nx, 1))()
        self.lib.kf_derivatives(*self._args(t, x, p, inp), out)
        return _out(out, self.nx)

    def outputs(self, t, x, p=None, inp=None):
        out = (ctypes.c_double * max(self.ny, 1))()
        self.lib.kf_outputs(*self._args(t, x, p, inp), out)
        return _out(out, self.ny)

    def event_indicators(self, t, x, p=None, inp=None):
        out = (ctypes.c_double * max(self.nz, 1))()
        self.lib.kf_event_indicators(*self._args(t, x, p, inp), out)
        return _out(out, self.nz)

    def margins(self, x):
        """kf_margins: the distance of each 3-angle joint to its singular attitude"""
        n = ctypes.c_int.in_dll(self.lib, "kf_nm").value
        out = (ctypes.c_double * max(n, 1))()
        self.lib.kf_margins.argtypes = [_D, _D]
        self.lib.kf_margins.restype = None
        self.lib.kf_margins(_arr(x, self.nx), out)
        return _out(out, n)

    def project(self, x, tol):
        """kf_project: (whether it changed x, the projected x)"""
        buf = _arr(x, self.nx)
        self.lib.kf_project.argtypes = [_D, ctypes.c_double]
        self.lib.kf_project.restype = ctypes.c_int
        changed = self.lib.kf_project(buf, tol)
        return changed, _out(buf, self.nx)

    def jac_derivatives(self, t, x, p=None, inp=None):
        """(df/dx, df/din) as (nx, nx) and (nx, ni) arrays."""
        a = (ctypes.c_double * max(self.nx * self.nx, 1))()
        b = (ctypes.c_double * max(self.nx * self.ni, 1))()
        self.lib.kf_jac_derivatives(*self._args(t, x, p, inp), a, b)
        return (_out(a, self.nx * self.nx).reshape(self.nx, self.nx, order="F"),
                _out(b, self.nx * self.ni).reshape(self.nx, self.ni, order="F"))

    def jac_outputs(self, t, x, p=None, inp=None):
        """(dy/dx, dy/din) as (ny, nx) and (ny, ni) arrays."""
        a = (ctypes.c_double * max(self.ny * self.nx, 1))()
        b = (ctypes.c_double * max(self.ny * self.ni, 1))()
        self.lib.kf_jac_outputs(*self._args(t, x, p, inp), a, b)
        return (_out(a, self.ny * self.nx).reshape(self.ny, self.nx, order="F"),
                _out(b, self.ny * self.ni).reshape(self.ny, self.ni, order="F"))


def state_permutation(compiled_names, reference_names):
    """Index array perm with compiled_state[i] = reference_state[perm[i]], when the generated
    code names its states q_<dof>/u_<dof> (in any order); None when its names are something
    else (then position order is assumed, as kf_model.h specifies)."""
    if sorted(compiled_names) != sorted(reference_names):
        return None
    pos = {n: i for i, n in enumerate(reference_names)}
    return np.array([pos[n] for n in compiled_names])
