"""scipy's LAPACK wrappers, imported on first use.

Importing ``scipy.linalg`` takes about a fifth of a second (mostly scipy's
array-API layer, not LAPACK itself), so ``import taskqp`` does not pay for it:
the SVD of small levels (:func:`taskqp.linalg.svd`) and the weighted QP's
Cholesky fast path fetch the wrappers here on their first call.
"""

from __future__ import annotations

from types import ModuleType

_module: ModuleType | None = None


def lapack() -> ModuleType:
    """``scipy.linalg.lapack``, imported on the first call and kept."""
    global _module
    if _module is None:
        from scipy.linalg import lapack as module

        _module = module
    return _module
