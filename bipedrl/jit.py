"""Compiled kernels for the 1 kHz loop (Numba).

The per-step work on the robot's tiny arrays (8 pad corners, a 6×6 base block, one metrics
row) is dozens of numpy calls of about 1 µs each, most of it call overhead. The kernels
marked with :func:`kernel` compile those loops to machine code once (cached on disk next to
the module, so later processes load them in milliseconds).

The kernel is the code. Where a kernel replaced numpy code that documents the same law more
readably, that numpy form lives with the tests (``tests/reference_kernels.py``), which check
that the two agree (``tests/test_kernels.py`` and the module tests); a kernel's docstring
names its reference. ``NUMBA_DISABLE_JIT=1``
runs the kernels as the Python they are written in (for debugging; about 20× slower).
Results are IEEE double: no ``fastmath``, so a seed still fixes every number.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])


def kernel(fn: F) -> F:
    """``numba.njit(cache=True)``: compiled on first call, cached on disk."""
    import numba

    return cast(F, numba.njit(cache=True, nogil=True)(fn))


def inline_kernel(fn: F) -> F:
    """A helper of kernels, inlined into its callers by Numba (``inline="always"``): a
    call that passes arrays costs their reference counting, ≈ 25 ns, where the helper
    itself takes a few (the recorder's number formatting, called 167 times a row)."""
    import numba

    return cast(F, numba.njit(cache=True, nogil=True, inline="always")(fn))


__all__ = ["inline_kernel", "kernel"]
