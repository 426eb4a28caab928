"""Import PyBullet without its "pybullet build time" banner.

PyBullet's C module prints the banner to the process's stderr (file descriptor 2, below
Python's ``sys.stderr``) when it is first imported. :func:`import_pybullet` imports it once
with fd 2 pointed at /dev/null, so the console of a run shows bipedrl's lines only; later
``import pybullet`` statements find the module loaded and print nothing. Errors raised by the
import itself still reach the caller as exceptions.
"""

from __future__ import annotations

import os
import sys


def import_pybullet():
    """The ``pybullet`` module, imported (once per process) with its banner discarded."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet
