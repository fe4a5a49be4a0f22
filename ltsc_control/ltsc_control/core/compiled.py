"""The one way ltsc compiles a Python function to machine code: numba, nopython, cached.

:func:`compiled` is numba's ``njit(cache=True, nogil=True)``: the function is compiled on
its first call, and the machine code is cached on disk (in ``__pycache__`` next to the
source, or numba's user cache when that folder is read-only), so later processes load it
in well under a second. ``nogil``: compiled code runs without the GIL, so the control loop
and the sensor loop do not stall each other's threads while they compute.

numba invalidates a cached function when *its own* source file changes, not when a
function it calls in another file does. So a compiled function calls compiled functions of
its own module only; what must change with a law lives in the law's module.

Used by the controller's cycle (``core/cycle_kernel.py``), the learned law
(``core/laws.py``) and the handle simulator's moving median
(``ltsc_ftsensor_sim/sensor/median_filter.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

_F = TypeVar("_F", bound=Callable[..., Any])


def compiled(function: _F) -> _F:
    """numba ``njit`` (nopython, cached on disk, releases the GIL), keeping the Python
    signature for mypy."""
    return cast(_F, numba.njit(cache=True, nogil=True)(function))
