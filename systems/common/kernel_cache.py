"""numba's on-disk cache of a kernel that calls the kernels of other modules.

A kernel compiled with ``cache=True`` is stored beside its module and loaded
again while that module's source file is unchanged (numba compares its time
and size). The kernels it calls from other modules are compiled into it, and
numba does not look at their files: after one of them changes, the caller
would keep running their old code (numba's documentation says so; measured
here: the compiled law kept a reference kernel's planted bug after the bug was
removed). ``follow_dependencies`` closes that gap: a module whose kernels call
others' names them, and its cached kernels are dropped, to be compiled again
on first use, whenever one of those modules' source files is newer than the
cache.
"""

import os
from pathlib import Path


def follow_dependencies(kernels, dependencies):
    """Drops the cached machine code of ``kernels`` (numba dispatchers made
    with ``cache=True``) when the source of a module in ``dependencies``
    changed after it was cached. Call it where the kernels are defined,
    before their first call."""
    newest = max(os.stat(module.__file__).st_mtime for module in dependencies)
    for kernel in kernels:
        # numba's FunctionCache of the dispatcher, and its index of the
        # compiled signatures (private names: tests/test_kernel_cache.py runs
        # the whole round trip, so a numba that renames them fails there).
        cache = kernel._cache
        index = Path(cache._cache_file._index_path)
        if index.exists() and index.stat().st_mtime < newest:
            cache.flush()
