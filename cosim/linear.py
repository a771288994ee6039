"""Small-signal linearization of a Model Exchange FMU and the frequency response of the result.

``linearize`` perturbs the FMU's states and inputs about an operating point (central differences through
fmi2SetContinuousStates / fmi2GetDerivatives) and returns the state-space matrices of the active states.
States whose derivative and whose influence are identically zero (the unused states of a fixed-size FMU)
are dropped.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model

from .fmu_block import logging_callbacks


@dataclass
class StateSpace:
    """dx/dt = A dx + B du, dy = C dx + D du about an operating point (SI units of the FMU variables)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: list[str]
    outputs: list[str]

    def frequency_response(self, frequency_hz) -> np.ndarray:
        """Complex transfer matrices G(j 2 pi f), shape (len(frequency_hz), n_outputs, n_inputs).

        Through the eigendecomposition A = V diag(lam) V^-1 (one O(n^3) step, then O(n) per frequency), checked
        once against a direct solve; a defective or ill-conditioned A falls back to direct solves."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        s = 2j * np.pi * f
        modal = self._modal()
        if modal is None:
            return np.array([self._direct(sk) for sk in s])
        lam, CV, WB = modal
        return np.einsum("oi,fi,ij->foj", CV, 1.0 / (s[:, None] - lam[None, :]), WB) + self.D

    def _direct(self, s):
        return self.C @ np.linalg.solve(s * np.eye(self.A.shape[0]) - self.A, self.B) + self.D

    def _modal(self):
        """(eigenvalues, C V, V^-1 B), computed once and checked at s = j (1 + |lam|_median) against a direct solve;
        None if V is singular or the check fails."""
        if not hasattr(self, "_modal_form"):
            self._modal_form = None
            lam, V = np.linalg.eig(self.A)
            try:
                modal = (lam, self.C @ V, np.linalg.solve(V, self.B))
            except np.linalg.LinAlgError:
                return None
            s = 1j * (1.0 + float(np.median(np.abs(lam))))
            check = self._direct(s)
            got = np.einsum("oi,i,ij->oj", modal[1], 1.0 / (s - lam), modal[2]) + self.D
            if np.allclose(got, check, rtol=1e-8, atol=1e-12 * np.max(np.abs(check))):
                self._modal_form = modal
        return self._modal_form


def set_parameters(fmu, model_description, parameters: dict) -> None:
    """Set start values by name (Real or Integer by the declared type); unknown names raise ValueError."""
    variables = {v.name: v for v in model_description.modelVariables}
    for name, value in parameters.items():
        if name not in variables:
            import difflib

            close = difflib.get_close_matches(name, variables, n=3)
            raise ValueError(f"{model_description.modelName} has no variable {name!r}"
                             + (f"; did you mean {', '.join(close)}?" if close else ""))
        v = variables[name]
        if v.type == "Integer":
            if float(value) != int(value):
                raise ValueError(f"{name} is an Integer, got {value!r}")
            fmu.setInteger([v.valueReference], [int(value)])
        else:
            fmu.setReal([v.valueReference], [float(value)])


def linearize(fmu_path, inputs: list[str], outputs: list[str], parameters: dict | None = None,
              input_values: dict | None = None, relative_step: float = 1e-6) -> StateSpace:
    """Linearize the FMU at its initial state with the given input values.

    fmu_path: path of an FMI 2.0 FMU with Model Exchange; inputs/outputs: variable names;
    parameters: start values set before initialization; input_values: operating-point values of any inputs
    (those not linearized stay fixed).
    relative_step: finite-difference step relative to each state's nominal value.
    """
    md = read_model_description(fmu_path)
    if md.modelExchange is None:
        raise ValueError(f"{fmu_path} does not support Model Exchange")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for name in list(inputs) + list(outputs):
        if name not in vr:
            raise ValueError(f"{md.modelName} has no variable {name!r}")
    unzipdir = extract(fmu_path)
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="linearize")
    messages = []
    callbacks = logging_callbacks(lambda env, name, status, category, message: messages.append(message.decode()))
    try:
        fmu.instantiate(callbacks=callbacks)
        fmu.setupExperiment(startTime=0.0)
        u_vr = [vr[n] for n in inputs]
        y_vr = [vr[n] for n in outputs]
        input_values = dict(input_values or {})
        for name in input_values:
            if name not in vr:
                raise ValueError(f"{md.modelName} has no variable {name!r}")
        u0 = np.array([float(input_values.get(n, _start(md, n))) for n in inputs])
        try:  # the FMU checks each parameter's range where it is set, the relations at initialization
            set_parameters(fmu, md, parameters or {})
            fmu.setReal([vr[n] for n in input_values], [float(v) for v in input_values.values()])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        except FMICallException:
            raise ValueError(f"{md.modelName}: " + "; ".join(messages or ["initialization failed"])) from None
        fmu.enterContinuousTimeMode()
        nx = md.numberOfContinuousStates
        buf = (ctypes.c_double * nx)()
        fmu.getContinuousStates(buf, nx)
        x0 = np.array(buf[:])
        fmu.getNominalsOfContinuousStates(buf, nx)
        nominal = np.array(buf[:])

        def evaluate(x, u):
            fmu.setContinuousStates((ctypes.c_double * nx)(*x), nx)
            fmu.setReal(u_vr, list(u))
            fmu.getDerivatives(buf, nx)
            return np.array(buf[:]), np.array(fmu.getReal(y_vr))

        A = np.zeros((nx, nx))
        C = np.zeros((len(outputs), nx))
        for i in range(nx):
            h = relative_step * max(abs(x0[i]), nominal[i])
            xp, xm = x0.copy(), x0.copy()
            xp[i] += h
            xm[i] -= h
            (fp, yp), (fm, ym) = evaluate(xp, u0), evaluate(xm, u0)
            A[:, i], C[:, i] = (fp - fm) / (2 * h), (yp - ym) / (2 * h)
        B = np.zeros((nx, len(inputs)))
        D = np.zeros((len(outputs), len(inputs)))
        for j in range(len(inputs)):
            h = relative_step * max(abs(u0[j]), 1e-3 * _scale(md, inputs[j]))
            up, um = u0.copy(), u0.copy()
            up[j] += h
            um[j] -= h
            (fp, yp), (fm, ym) = evaluate(x0, up), evaluate(x0, um)
            B[:, j], D[:, j] = (fp - fm) / (2 * h), (yp - ym) / (2 * h)
    finally:
        if fmu.component is not None:
            fmu.freeInstance()
        import shutil

        shutil.rmtree(unzipdir, ignore_errors=True)

    active = np.flatnonzero(np.any(A != 0, axis=0) | np.any(A != 0, axis=1) | np.any(B != 0, axis=1))
    return StateSpace(A[np.ix_(active, active)], B[active], C[:, active], D, list(inputs), list(outputs))


def _start(md, name):
    v = next(v for v in md.modelVariables if v.name == name)
    return v.start if v.start is not None else 0.0


def _scale(md, name):
    """A magnitude for an input's finite-difference step: its start value, or 1 in its unit."""
    start = abs(float(_start(md, name)))
    return start if start > 0 else 1.0
