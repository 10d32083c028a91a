"""The operations pupu3's single-sample formulas take, for plain floats.

A formula written against ``ops`` (``ops.sqrt(x)``, ``ops.where(c, a, b)``, ...) runs on floats
with :data:`FLOAT_OPS`, and on CasADi's symbolic scalars with the native FMUs' build's
``SYMBOLIC_OPS`` (fmu_src/native/models.py), which generates C from it: one formula for the
Python model and the native FMUs. ``where`` takes both values already computed;
``branch(condition, f, g, *args)`` takes two functions of the same arguments and, on floats,
calls only the chosen one (the other may not be defined there: a square root of a negative
number, a division by zero). Module-level functions with their arguments passed keep the float
path free of closures made at every call. On symbols both are built and
the C selects one, masking the other.
"""

from __future__ import annotations

import math
from types import SimpleNamespace


def _where(condition, if_true, if_false):
    return if_true if condition else if_false


def _branch(condition, if_true, if_false, *args):
    return if_true(*args) if condition else if_false(*args)


FLOAT_OPS = SimpleNamespace(
    sqrt=math.sqrt, sin=math.sin, cos=math.cos, tan=math.tan, atan=math.atan, atan2=math.atan2, tanh=math.tanh,
    exp=math.exp, log=math.log, ceil=math.ceil, fabs=abs, fmin=min, fmax=max,
    all_of=lambda *conditions: all(conditions), any_of=lambda *conditions: any(conditions),
    negate=lambda condition: not condition, where=_where, branch=_branch, symbolic=False)
"""The operations on plain floats."""


def _array_branch(condition, if_true, if_false, *args):
    import numpy as np

    with np.errstate(all="ignore"):  # the side not taken may divide by zero: it is masked
        return np.where(condition, if_true(*args), if_false(*args))


def _array_ops():
    import numpy as np

    return SimpleNamespace(
        sqrt=np.sqrt, sin=np.sin, cos=np.cos, tan=np.tan, atan=np.arctan, atan2=np.arctan2, tanh=np.tanh,
        exp=np.exp, log=np.log, ceil=np.ceil, fabs=np.abs, fmin=np.minimum, fmax=np.maximum,
        all_of=lambda *conditions: np.logical_and.reduce(conditions),
        any_of=lambda *conditions: np.logical_or.reduce(conditions),
        negate=np.logical_not, where=np.where, branch=_array_branch, symbolic=False)


ARRAY_OPS = _array_ops()
"""The operations on numpy arrays, element by element (many cases at once: the ensemble's
controllers); ``branch`` computes both sides and selects."""
