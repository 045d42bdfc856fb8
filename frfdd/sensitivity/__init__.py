"""Derivatives of eigenvalues, mode shapes and antiresonances from dK/dθ and dM/dθ.

Knows nothing of how θ builds a model: every function takes the matrix derivatives
as :class:`MatrixDerivative` values.
"""

from frfdd.sensitivity.antiresonance import antiresonance_sensitivities
from frfdd.sensitivity.eigen import (
    MatrixDerivative,
    close_eigenvalue_groups,
    eigenvalue_sensitivities,
    mode_shape_sensitivities,
    mode_shape_sensitivity,
)

__all__ = [
    "MatrixDerivative",
    "eigenvalue_sensitivities",
    "mode_shape_sensitivity",
    "mode_shape_sensitivities",
    "antiresonance_sensitivities",
    "close_eigenvalue_groups",
]
