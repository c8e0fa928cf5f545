"""The project's error types: errors meant for the user, as opposed to bugs.

The command line (``grainmech.runtime.cli``) prints a :class:`GrainmechError` (and the
standard ``ValueError`` / ``OSError`` of bad input and unwritable paths) as one line and
exits 1; anything else is a bug and keeps its traceback.  Standard library only, so
``derive/`` uses it too.
"""

from __future__ import annotations


class GrainmechError(Exception):
    """Base of every error grainmech raises on purpose for the user."""


class InputError(GrainmechError, ValueError):
    """Bad input (a file, a value, a text): refused before any work, the message says what and where."""


class RefusedError(InputError):
    """Valid input whose work cannot finish here (too large for the machine's memory, a missing
    optional solver): refused before anything is allocated; ``grainmech run --plan`` says REFUSED."""


class Terminated(KeyboardInterrupt):
    """The process received SIGTERM: it unwinds like an interrupt (outputs swapped in whole or not at
    all, the ensemble's cluster closed, its store left as a rerun expects) and the command exits 143."""


class NonFiniteResultError(GrainmechError, ArithmeticError):
    """A computed tensor has NaN or inf entries: it is never written as data."""
