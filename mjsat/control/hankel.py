"""What DeePC needs of its data, and nothing of plants: the data type, the
Hankel matrix, numerical rank and persistency of excitation (paper, Def. 1),
the excitation report of a data set, and the DeePC sample period in control
periods."""

from __future__ import annotations

import dataclasses
from typing import Literal, overload

import numpy as np

from mjsat.errors import DataError, ParameterError

#: Relative singular-value threshold of the numerical rank [-].
RANK_RTOL = 1e-9


@dataclasses.dataclass(frozen=True)
class Dataset:
    """Input/output data for DeePC.

    Attributes:
        u: Inputs (hub torque [N·m]), shape (T,).
        y: Outputs (tip angle [rad]) at the end of each sample, shape (T,).
        sample_period: Length of one sample [s].
        settings: How the data were made (JSON-serializable).
    """

    u: np.ndarray
    y: np.ndarray
    sample_period: float
    settings: dict

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays u and y [B]."""
        return self.u.nbytes + self.y.nbytes


def hold_steps(sample_period: float, control_dt: float) -> int:
    """Control periods per DeePC sample, sample_period / control_dt, or a
    ParameterError unless it is a whole number >= 1."""
    ratio = sample_period / control_dt
    hold = int(round(ratio))
    if hold < 1 or abs(ratio - hold) > 1e-9 * max(ratio, 1.0):
        raise ParameterError(
            f"DeePC sample_period={sample_period!r} s must be a whole "
            f"multiple of control_dt={control_dt!r} s"
        )
    return hold


def hankel(w: np.ndarray, depth: int) -> np.ndarray:
    """The Hankel matrix H_depth(w) of a scalar signal w of length T:
    (depth, T − depth + 1), entry (i, j) = w[i + j]."""
    w = np.asarray(w, dtype=float).ravel()
    if not 1 <= depth <= w.size:
        raise DataError(f"Hankel depth {depth} needs 1 <= depth <= T = {w.size} samples")
    return np.lib.stride_tricks.sliding_window_view(w, w.size - depth + 1)[:depth].copy()


@overload
def left_svd(M: np.ndarray, vectors: Literal[True] = ...) -> tuple[np.ndarray, np.ndarray]: ...
@overload
def left_svd(M: np.ndarray, vectors: Literal[False]) -> tuple[None, np.ndarray]: ...
@overload
def left_svd(M: np.ndarray, vectors: bool) -> tuple[np.ndarray | None, np.ndarray]: ...


def left_svd(M: np.ndarray, vectors: bool = True) -> tuple[np.ndarray | None, np.ndarray]:
    """(W, σ): the left singular vectors (if ``vectors``) and the singular
    values, descending, of M (r × c).  A wide matrix (c > 2r, as Hankel
    matrices of long data are) is first reduced to its r × r triangular
    factor (Mᵀ = QR, so M = RᵀQᵀ has the left singular vectors and values of
    Rᵀ): backward stable like the SVD itself, and ~3× faster than it for
    80 × 3961, since the right vectors are never formed."""
    M = np.asarray(M, dtype=float)
    if M.shape[1] > 2 * M.shape[0]:
        # numpy's stub types every mode's result as QRResult; mode="r" returns R itself
        M = np.linalg.qr(M.T, mode="r").T  # type: ignore[attr-defined]
    if not vectors:
        return None, np.linalg.svd(M, compute_uv=False)
    W, s, _ = np.linalg.svd(M, full_matrices=False)
    return W, s


def numerical_rank(M: np.ndarray, rtol: float = RANK_RTOL) -> int:
    """Number of singular values above ``rtol`` times the largest."""
    s = left_svd(M, vectors=False)[1]
    return int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0


def check_persistent_excitation(u: np.ndarray, order: int, rtol: float = RANK_RTOL) -> int:
    """The rank of H_order(u); a DataError naming the rank found and the
    rank needed unless it is full row rank (u persistently exciting of
    ``order``)."""
    u = np.asarray(u, dtype=float).ravel()
    if u.size < 2 * order - 1:
        raise DataError(
            f"{u.size} samples cannot be persistently exciting of order {order}: "
            f"needs at least {2 * order - 1} (the Hankel matrix must have "
            f"at least as many columns as rows)"
        )
    rank = numerical_rank(hankel(u, order), rtol)
    if rank < order:
        raise DataError(
            f"input is not persistently exciting of order {order}: "
            f"rank H_{order}(u) = {rank}, needed {order} (rtol {rtol:g})"
        )
    return rank


def excitation_report(
    data: Dataset, depth: int, state_dim: int | None = None, rtol: float = RANK_RTOL
) -> dict:
    """Ranks of the data's Hankel matrices for DeePC of depth L = ``depth``.

    Returns rank H_L(u) (needed: L), rank [H_L(u); H_L(y)] against the
    fundamental lemma's m·L + n (capped by the 2L rows) when the state
    dimension n is given, and whether u is exciting of order L + n.
    """
    Hu, Hy = hankel(data.u, depth), hankel(data.y, depth)
    report = {
        "depth": depth,
        "rank_u": numerical_rank(Hu, rtol),
        "rank_u_needed": depth,
        "rank_uy": numerical_rank(np.vstack([Hu, Hy]), rtol),
        "rows": 2 * depth,
        "columns": Hu.shape[1],
        "rtol": rtol,
    }
    if state_dim is not None:
        report["state_dim"] = state_dim
        report["rank_uy_lemma"] = min(depth + state_dim, 2 * depth)
        order = depth + state_dim
        if data.u.size >= 2 * order - 1:
            report["rank_u_order_L_plus_n"] = numerical_rank(hankel(data.u, order), rtol)
            report["order_L_plus_n"] = order
    return report
