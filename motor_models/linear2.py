"""Exact solution of 2 x 2 linear systems with inputs held over a step (plain floats).

The drive's electrical-mechanical part and the motor's thermal model are both ``x' = A x + c``
with a 2 x 2 matrix A and an input c held constant over a step. Their exact step needs
``exp(A h)``; the energy account needs the integrals of x and of x x^T over the step. All of it
is closed-form for 2 x 2, in floats, which keeps one drive step at a few microseconds.
"""

from __future__ import annotations

from pupu3_model.scalar_ops import FLOAT_OPS

Matrix2 = tuple[float, float, float, float]  # row-major (a, b, c, d) = [[a, b], [c, d]]


def _real_pair(p, disc, limit, h, ops):  # two real eigenvalues l1 > l2
    q = ops.sqrt(disc)
    l1, l2 = p + q, p - q
    e1, e2 = ops.exp(l1 * h), ops.exp(l2 * h)
    return (l1 * e2 - l2 * e1) / (l1 - l2), (e1 - e2) / (l1 - l2)  # coefficients of I and of A


def _complex_pair(p, disc, limit, h, ops):  # p +- i w
    w = ops.sqrt(-disc)
    ep = ops.exp(p * h)
    k1 = ep * ops.sin(w * h) / w
    return ep * ops.cos(w * h) - p * k1, k1


def _double_pair(p, disc, limit, h, ops):  # a double eigenvalue p: exp = e^{ph} (I + h (A - p I))
    ep = ops.exp(p * h)
    k1 = ep * h
    return ep - p * k1, k1


def _not_real_pair(p, disc, limit, h, ops):
    return ops.branch(disc < -limit, _complex_pair, _double_pair, p, disc, limit, h, ops)


def expm2(a: float, b: float, c: float, d: float, h: float, ops=FLOAT_OPS) -> Matrix2:
    """``exp([[a, b], [c, d]] h)``, by the eigenvalues, stable for stiff decaying systems
    (Sylvester's formula exp(A h) = k0 I + k1 A for 2 x 2). ``ops``: floats, or the native
    build's symbols (pupu3_model.scalar_ops)."""
    p = 0.5 * (a + d)
    half = 0.5 * (a - d)
    disc = half * half + b * c
    scale = ops.fabs(a) + ops.fabs(b) + ops.fabs(c) + ops.fabs(d)
    limit = 1e-12 * scale * scale
    k0, k1 = ops.branch(disc > limit, _real_pair, _not_real_pair, p, disc, limit, h, ops)
    return (k0 + k1 * a, k1 * b, k1 * c, k0 + k1 * d)


def solve2(a: float, b: float, c: float, d: float, x: float, y: float) -> tuple[float, float]:
    """``[[a, b], [c, d]]^-1 (x, y)``."""
    det = a * d - b * c
    return ((d * x - b * y) / det, (a * y - c * x) / det)


def step_affine(a, b, c, d, phi: Matrix2, x0: tuple[float, float], u: tuple[float, float]):
    """Exact step of ``x' = A x + u`` over the h that ``phi = exp(A h)`` belongs to.

    Returns ``(x1, equilibrium, y0, y1)``: the new state, the equilibrium ``-A^-1 u`` and the
    deviations from it at both ends (``y = x - equilibrium`` decays as ``exp(A t) y0``).
    """
    ex, ey = solve2(a, b, c, d, -u[0], -u[1])
    y0 = (x0[0] - ex, x0[1] - ey)
    y1 = (phi[0] * y0[0] + phi[1] * y0[1], phi[2] * y0[0] + phi[3] * y0[1])
    return (y1[0] + ex, y1[1] + ey), (ex, ey), y0, y1


def step_integrals(a, b, c, d, h, equilibrium, y0, y1):
    """Integrals over the step of x and of the products x_i x_j: ``(s, (xx, xy, yy))``.

    With y' = A y: the integral of y is A^-1 (y1 - y0); that of y y^T solves the Lyapunov
    equation A W + W A^T = y1 y1^T - y0 y0^T. Then x = y + equilibrium.
    """
    sy = solve2(a, b, c, d, y1[0] - y0[0], y1[1] - y0[1])
    r11 = y1[0] * y1[0] - y0[0] * y0[0]
    r12 = y1[0] * y1[1] - y0[0] * y0[1]
    r22 = y1[1] * y1[1] - y0[1] * y0[1]
    # [[2a, 2b, 0], [c, a + d, b], [0, 2c, 2d]] (w11, w12, w22) = (r11, r12, r22), by Cramer;
    # its determinant is 4 (a + d)(ad - bc), nonzero for a decaying A
    trace = a + d
    inv = 1.0 / (4.0 * trace * (a * d - b * c))
    w11 = (r11 * (2.0 * trace * d - 2.0 * b * c) - 2.0 * b * (2.0 * d * r12 - b * r22)) * inv
    w12 = (2.0 * a * (2.0 * d * r12 - b * r22) - 2.0 * c * d * r11) * inv
    w22 = (2.0 * a * (trace * r22 - 2.0 * c * r12) - 2.0 * b * c * r22 + 2.0 * c * c * r11) * inv
    ex, ey = equilibrium
    s = (sy[0] + h * ex, sy[1] + h * ey)
    xx = w11 + 2.0 * sy[0] * ex + h * ex * ex
    xy = w12 + sy[0] * ey + sy[1] * ex + h * ex * ey
    yy = w22 + 2.0 * sy[1] * ey + h * ey * ey
    return s, (xx, xy, yy)

