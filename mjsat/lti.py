"""Algebra of discrete linear time-invariant systems x' = A x + B u,
y = C x: Markov parameters and causal convolution, for the fast paths that
replace a stepped loop by its impulse response (:mod:`mjsat.pulse`,
:mod:`mjsat.collection`)."""

from __future__ import annotations

import numpy as np


def markov_parameters(
    A: np.ndarray, C: np.ndarray, B: np.ndarray, count: int, block: int = 64
) -> np.ndarray:
    """(count, p, m) Markov parameters C Aⁱ B, i = 0..count−1, of the
    (s, s) matrix A, (p, s) outputs C and (s, m) inputs B, in blocks of
    ``block`` lags: one product by the stacked C Aⁱ (i < block) and one by
    A^block per block, instead of a matrix-vector product per lag."""
    C, B = np.atleast_2d(C), np.array(B, dtype=float).reshape(A.shape[0], -1)
    p = C.shape[0]
    rows = np.empty((block, p, A.shape[0]))
    rows[0] = C
    for i in range(1, block):
        rows[i] = rows[i - 1] @ A
    stacked = rows.reshape(block * p, -1)
    jump = np.linalg.matrix_power(A, block)
    out = np.empty((count, p, B.shape[1]))
    for start in range(0, count, block):
        stop = min(count, start + block)
        out[start:stop] = (stacked[: (stop - start) * p] @ B).reshape(stop - start, p, -1)
        B = jump @ B
    return out


def convolve(kernels: np.ndarray, signals: np.ndarray) -> np.ndarray:
    """Causal convolutions of equal-length columns, by FFT: out[k, o] =
    Σ_c Σ_(l ≤ k) kernels[k − l, o, c] · signals[l, c] (length of the inputs)."""
    count = signals.shape[0]
    size = 1 << (2 * count - 1).bit_length()
    spectra = np.einsum(
        "foc,fc->fo", np.fft.rfft(kernels, size, axis=0), np.fft.rfft(signals, size, axis=0)
    )
    return np.fft.irfft(spectra, size, axis=0)[:count]
