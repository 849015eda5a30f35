"""Array helpers the task-space and chain kinematics share, for float or
AutoDiffXd (object) arrays alike, and the one layout the compiled kernels take."""

import numpy as np


def element_type(*arrays):
    """object if any of the arrays holds AutoDiffXd, else float (a loop, not
    ``np.asarray`` on each: this runs a dozen times a control tick)."""
    for a in arrays:
        if getattr(a, "dtype", None) == object:
            return object
    return float


def stack_last(parts):
    """np.stack(parts, axis=-1), faster for scalars (a control tick's case)."""
    out = np.array(parts)
    return out if out.ndim == 1 else np.moveaxis(out, 0, -1)


def contiguous(x):
    """x as a contiguous float64 array, the one layout the compiled kernels
    (numba) are compiled for: a list, a strided view or another dtype would
    compile another signature. An array already so is returned as it is."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous:
        return x
    return np.ascontiguousarray(x, dtype=float)
