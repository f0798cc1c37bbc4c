"""The matrix inequalities of a certificate, in numpy: what the solver is asked to meet
and what the re-check evaluates, with no solver loaded.

Discrete time is written in delta form (``aff.verify.certificates.lmi`` says why):
with A = I + h F and B = h G each discrete inequality divided by h is the
continuous one in (F, G) plus h [F G]^T P [F G]. The signs of a matrix's
eigenvalues are read after the symmetric diagonal scaling D X D, D =
diag(|X_ii|)^-1/2 (a congruence: no sign changes), so that a margin means
the same whatever the units of the states.
"""

import math

import numpy as np

MARGIN = 1e-9
"""Eigenvalue margin a certificate's inequalities must keep, after unit-diagonal scaling."""


def scaled_eigenvalues(matrix):
    """Eigenvalues of D X D with D = diag(|X_ii|)^-1/2: the signs of X's, units removed.

    ``matrix`` may be a stack (..., k, k): the eigenvalues of each, ascending, (..., k).
    """
    matrix = 0.5 * (matrix + _transposed(matrix))
    diagonal = np.abs(np.diagonal(matrix, axis1=-2, axis2=-1))
    scale = 1.0 / np.sqrt(np.where(diagonal > 0.0, diagonal, 1.0))
    return np.linalg.eigvalsh(matrix * scale[..., :, None] * scale[..., None, :])


def _transposed(matrix):
    return np.swapaxes(matrix, -1, -2)


def _vertex_inputs(vertices, b):
    """B as one matrix per vertex: ``b`` is one matrix shared by all, or a list."""
    return list(b) if isinstance(b, (list, tuple)) else [b] * len(vertices)


def delta_form(vertices, b, sample_time):
    """(F_i, G_i) with A_i = I + h F_i and B_i = h G_i (unchanged for continuous time).

    ``b`` is one input matrix or one per vertex; a list comes back.
    """
    inputs = None if b is None else _vertex_inputs(vertices, b)
    if sample_time is None:
        return vertices, inputs
    identity = np.eye(vertices[0].shape[-1])
    return ([(a - identity) / sample_time for a in vertices],
            None if b is None else [b_i / sample_time for b_i in inputs])


def decay_weight(rate, sample_time):
    """The weight of P in the decay LMI: 2 lambda, or (1 - e^{-2 lambda h}) / h [1/s]."""
    if sample_time is None:
        return 2.0 * rate
    return -math.expm1(-2.0 * rate * sample_time) / sample_time


def lmi_matrix(kind, f, p, sample_time=None, g=None, c=None, rate=None, alpha=None, rho=None,
               gain=None):
    """The matrix that a certificate's LMI requires to be negative definite (numpy).

    In delta form (see the module docstring), F and G for discrete time:
    ``decay``: F^T P + P F + w P + h F^T P F, w = :func:`decay_weight`;
    ``ellipsoid``: [[F^T P + P F + alpha P, P G], [G^T P, -alpha rho I]] + h Y;
    ``l2``: [[F^T P + P F + C^T C, P G], [G^T P, -gain^2 I]] + h Y,
    with Y = [F G]^T P [F G]; h = 0 in continuous time.

    Stacks broadcast: F and G (..., n, n) and (..., n, m), or P (..., n, n), or rho or gain
    (..., 1, 1) give a stack of matrices, as the re-check at many yaw rates and the solver's
    evaluation at a basis of P (``aff.verify.certificates.conic_program``) use it.
    """
    h = 0.0 if sample_time is None else sample_time
    f_t = _transposed(f)
    if kind == "decay":
        return f_t @ p + p @ f + decay_weight(rate, sample_time) * p + h * f_t @ p @ f
    m = g.shape[-1]
    if kind == "ellipsoid":
        corner, weight = alpha * p, -alpha * rho * np.eye(m)
    else:
        corner, weight = c.T @ c, -gain ** 2 * np.eye(m)
    stacked = np.concatenate([f, g], axis=-1)
    blocks = [[f_t @ p + p @ f + corner, p @ g], [_transposed(g) @ p, weight]]
    batch = np.broadcast_shapes(*(np.shape(block)[:-2] for row in blocks for block in row))
    return (np.block([[np.broadcast_to(block, batch + np.shape(block)[-2:]) for block in row]
                      for row in blocks])
            + h * _transposed(stacked) @ p @ stacked)


def spectral_decay(a, sample_time=None):
    """The decay rate of one vertex alone [1/s]: -max Re eig(A), or -ln(max |eig(A)|) / h."""
    eigenvalues = np.linalg.eigvals(a)
    if sample_time is None:
        return -float(np.max(eigenvalues.real))
    radius = float(np.max(np.abs(eigenvalues)))
    return -math.log(radius) / sample_time if radius > 0.0 else math.inf


def lyapunov_decay(vertices, p, sample_time=None):
    """The largest decay rate [1/s] that one P certifies at every vertex (-inf if P > 0 fails).

    With P = L L^T: in continuous time the least eigenvalue of
    L^-1 (-(A^T P + P A)) L^-T / 2 (the largest lambda with
    A^T P + P A + 2 lambda P <= 0); in discrete time -ln(rho) / h, rho^2 the
    largest eigenvalue of L^-1 A^T P A L^-T (A^T P A <= e^{-2 lambda h} P).
    A non-finite P, or a vertex whose rate is NaN, certifies nothing (-inf).
    """
    if not np.isfinite(p).all():
        return -math.inf
    try:
        factor = np.linalg.cholesky(0.5 * (p + p.T))
    except np.linalg.LinAlgError:
        return -math.inf
    rates = []
    for a in vertices:
        if sample_time is None:
            pencil = np.linalg.solve(factor, np.linalg.solve(factor, -(a.T @ p + p @ a)).T)
            rates.append(0.5 * float(np.linalg.eigvalsh(0.5 * (pencil + pencil.T))[0]))
        else:
            pencil = np.linalg.solve(factor, np.linalg.solve(factor, a.T @ p @ a).T)
            squared = float(np.linalg.eigvalsh(0.5 * (pencil + pencil.T))[-1])
            rates.append(-0.5 * math.log(squared) / sample_time if squared > 0.0 else math.inf)
    return -math.inf if any(math.isnan(rate) for rate in rates) else min(rates)
