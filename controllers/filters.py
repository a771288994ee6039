"""Discrete filtered differentiator.

The controllers need time derivatives of measured or computed signals (piston position, desired force, desired
valve force).  Turkseven & Ueda take them "by numerical differentiation with a first-order filter at 50 Hz": the
continuous prototype is

    H(s) = s * wc / (s + wc),      wc = 2 pi f_c,

a differentiator at low frequency (H ~ s for w << wc) rolled off to the constant gain wc above the cut-off.

Two exact discretizations at the sample time T are offered (exact: the difference equations below are the
z-transfer functions of the named mappings, no further approximation):

* ``"bilinear"`` (Tustin, default), s -> (2/T)(z - 1)/(z + 1):
      H(z) = 2 wc (1 - z^-1) / ((2 + wc T) - (2 - wc T) z^-1)
      y_k = a y_{k-1} + g (x_k - x_{k-1}),   a = (2 - wc T)/(2 + wc T),   g = 2 wc/(2 + wc T)
  Keeps the filter's phase and its -3 dB point close to the continuous one (f_c = 50 Hz << 500 Hz Nyquist at
  1 kHz) and the DC gain of d/dt exact: a ramp of slope r gives y -> r.
* ``"backward_euler"``, s -> (1 - z^-1)/T:
      y_k = y_{k-1} / (1 + wc T) + wc (x_k - x_{k-1}) / (1 + wc T)
  Never rings (a >= 0 for every T) but adds about T/2 of delay more than Tustin.

The first sample initializes the filter at rest (y = 0, x_{-1} = x_0), so a constant offset in the signal does
not produce a spurious kick.
"""

from __future__ import annotations

import math

__all__ = ["FilteredDerivative", "DerivativeChain"]

_METHODS = ("bilinear", "backward_euler")


class FilteredDerivative:
    """First-order filtered differentiator ``s wc/(s + wc)``, discretized exactly by ``method``.

    Args:
        cutoff_hz: cut-off frequency f_c in Hz (> 0).
        sample_time: T in s (> 0); the filter must be updated once per T.
        method: ``"bilinear"`` (Tustin, default) or ``"backward_euler"``.
    """

    def __init__(self, cutoff_hz: float, sample_time: float, method: str = "bilinear"):
        if not (isinstance(cutoff_hz, (int, float)) and math.isfinite(cutoff_hz) and cutoff_hz > 0):
            raise ValueError(f"cutoff_hz = {cutoff_hz!r} Hz must be a finite number > 0")
        if not (isinstance(sample_time, (int, float)) and math.isfinite(sample_time) and sample_time > 0):
            raise ValueError(f"sample_time = {sample_time!r} s must be a finite number > 0")
        if method not in _METHODS:
            raise ValueError(f"method = {method!r} must be one of {_METHODS}")
        self.cutoff_hz = float(cutoff_hz)
        self.sample_time = float(sample_time)
        self.method = method
        wc, T = 2.0 * math.pi * self.cutoff_hz, self.sample_time
        if method == "bilinear":
            self.a = (2.0 - wc * T) / (2.0 + wc * T)
            self.g = 2.0 * wc / (2.0 + wc * T)
        else:
            self.a = 1.0 / (1.0 + wc * T)
            self.g = wc / (1.0 + wc * T)
        self.reset()

    def reset(self) -> None:
        self._x = None
        self.y = 0.0

    def update(self, x: float) -> float:
        """Feed the sample x_k; return the derivative estimate y_k (units of x per s)."""
        x = float(x)
        if self._x is None:
            self._x = x
            self.y = 0.0
            return 0.0
        self.y = self.a * self.y + self.g * (x - self._x)
        self._x = x
        return self.y

    def frequency_response(self, frequency_hz: float) -> complex:
        """The discrete filter's exact response H(e^{j w T}) at ``frequency_hz`` (for tests and reports)."""
        zi = complex(math.cos(2 * math.pi * frequency_hz * self.sample_time),
                     -math.sin(2 * math.pi * frequency_hz * self.sample_time))  # z^-1
        return self.g * (1 - zi) / (1 - self.a * zi)


class DerivativeChain:
    """Successive filtered derivatives of one signal: ``update(x)`` returns ``[x', x'', ...]`` (``order`` of them),
    each the filtered derivative of the previous one (same cut-off and method)."""

    def __init__(self, order: int, cutoff_hz: float, sample_time: float, method: str = "bilinear"):
        if order < 1:
            raise ValueError(f"order = {order!r} must be >= 1")
        self.stages = [FilteredDerivative(cutoff_hz, sample_time, method) for _ in range(order)]

    def reset(self) -> None:
        for s in self.stages:
            s.reset()

    def update(self, x: float) -> list[float]:
        out = []
        for s in self.stages:
            x = s.update(x)
            out.append(x)
        return out
