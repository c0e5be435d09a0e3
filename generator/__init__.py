"""kr16-models generator: robot description -> SymPy models -> C kernels, Cython wrappers.

Needs SymPy; the runtime package ``kr16_models`` does not import this package.
"""

import os

__version__ = "0.1.0"

#: Entries per cached function of SymPy's cache in the processes that generate, where SymPy's
#: default (1000) is far below the distinct nodes a robot's models build: a node built again
#: once it has dropped out of the cache runs SymPy's constructor again. It changes the time
#: only: the cache returns equal objects, and the peak memory of a shipped robot's
#: generation stayed the same (the models keep those nodes alive anyway).
SYMPY_CACHE_SIZE = "100000"


def set_sympy_cache_size(environ=os.environ) -> bool:
    """Put ``SYMPY_CACHE_SIZE`` in ``environ`` (this process's environment, which the
    processes it starts inherit) unless it is there: SymPy reads it once, when it is imported,
    so it acts on a SymPy imported after this call, here or in a child process. A value the
    user set is kept. Returns whether ``environ`` was changed."""
    if "SYMPY_CACHE_SIZE" in environ:
        return False
    environ["SYMPY_CACHE_SIZE"] = SYMPY_CACHE_SIZE
    return True
