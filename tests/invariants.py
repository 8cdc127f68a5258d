"""Invariants of docs/numerics.md Secs. 2.2-2.3 evaluated on computed spectra (shared by the solver tests)."""

import numpy as np


def power_balance(spec: np.ndarray, forcing: np.ndarray, mu: float) -> float:
    """``mu <|u|^2> - <|u|^4> + Re <conj(u) F>`` (time averages by Parseval) relative to its largest term;
    zero for an exact periodic state of one oscillator (the time average of d|u|^2/dt / (2 w_j))."""
    K = (spec.size - 1) // 2
    P = np.convolve(spec, np.conj(spec[::-1]))  # spectrum of |u|^2
    u2 = np.sum(np.abs(spec) ** 2)
    u4 = np.sum(np.abs(P) ** 2)
    Fp = np.zeros_like(spec)
    kf = (forcing.size - 1) // 2
    for i, v in enumerate(forcing):
        if abs(i - kf) <= K:
            Fp[i - kf + K] = v
    cross = np.real(np.sum(np.conj(spec) * Fp))
    return abs(mu * u2 - u4 + cross) / max(abs(mu) * u2, u4, abs(cross))
