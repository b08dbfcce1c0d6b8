"""An FMU's Model Exchange interface as f(t, x), and classical RK4 on it.

The Co-Simulation tests hold the FMU's own integrators to this reference: the same equations,
integrated by a method whose error is known (fourth order: it falls 16x when the step halves, so
Richardson gives the reference's own error). It shares the FMU's derivative code by design; what
it checks is the integration, the inputs' timing and the solvers' tolerance handling."""

from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi2 import FMU2Model


class MEDerivatives:
    """A Model Exchange instance brought to continuous-time mode; calling it is
    f(t, x) = fmi2GetDerivatives at time t and states x.

    params (value reference -> value) are set after instantiation, start (likewise) in
    initialization mode; before(t), when set, runs before every evaluation (inputs that vary
    with time). callbacks go to fmi2Instantiate (fmpy's defaults when None)."""

    def __init__(self, md, unzipdir, name="rk4", callbacks=None, params=None, start=None):
        m = self.m = FMU2Model(guid=md.guid, unzipDirectory=unzipdir,
                               modelIdentifier=md.modelExchange.modelIdentifier,
                               instanceName=name)
        m.instantiate(callbacks=callbacks)
        if params:
            m.setReal(list(params), list(params.values()))
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        if start:
            m.setReal(list(start), list(start.values()))
        m.exitInitializationMode()
        m.newDiscreteStates()
        m.enterContinuousTimeMode()
        self.nx = len(md.derivatives)
        self.before = None
        self._x = (ctypes.c_double * self.nx)()
        self._dx = (ctypes.c_double * self.nx)()

    def __call__(self, t, y):
        self.m.setTime(t)
        if self.before is not None:
            self.before(t)
        self._x[:] = y
        self.m.setContinuousStates(self._x, self.nx)
        self.m.getDerivatives(self._dx, self.nx)
        return np.array(self._dx)

    def states(self):
        """the instance's continuous states (the start states before any call)"""
        self.m.getContinuousStates(self._x, self.nx)
        return np.array(self._x)

    def free(self):
        self.m.terminate()
        self.m.freeInstance()


def rk4_steps(f, t, x, h, n):
    """x after n classical RK4 steps of h from (t, x)"""
    for j in range(n):
        ts = t + j * h
        k1 = f(ts, x)
        k2 = f(ts + h / 2, x + h / 2 * k1)
        k3 = f(ts + h / 2, x + h / 2 * k2)
        k4 = f(ts + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x
