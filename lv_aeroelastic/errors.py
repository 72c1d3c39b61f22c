# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The one base exception of lv_aeroelastic, and the errors derived from it.

Every refusal the package makes on purpose (a parameter out of range, a flight that cannot
be read, a bag that cannot be written) is an :class:`LvAeroelasticError`; the command line
catches that base and prints one line, so a programming error still shows its traceback.
A message is bounded (:data:`MAX_MESSAGE` characters): a value that comes from a file is
formatted through :func:`brief`, and the base cuts whatever is still longer.
"""

import difflib
import reprlib

MAX_MESSAGE = 1000   # characters of one error line
MAX_VALUE = 200      # characters of one value quoted in it


class LvAeroelasticError(Exception):
    """Base of every error lv_aeroelastic raises on purpose, with the reason as text."""

    def __init__(self, *args):
        if len(args) == 1 and isinstance(args[0], str) and len(args[0]) > MAX_MESSAGE:
            text = args[0]
            args = (f'{text[:MAX_MESSAGE - 80]} ...[{len(text) - MAX_MESSAGE + 80} characters '
                    f'cut]... {text[-60:]}',)
        super().__init__(*args)


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = MAX_VALUE
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 8
_REPR.maxlevel = 3


def brief(value) -> str:
    """
    Return ``repr(value)`` bounded to about :data:`MAX_VALUE` characters.

    Built without walking all of a large value (a list of 10^6 items, a 10 MB string), so a
    message about a value taken from a file costs little whatever the file holds.
    """
    if isinstance(value, BaseException):
        value = str(value)
        return value if len(value) <= MAX_VALUE else f'{value[:MAX_VALUE - 4]} ...'
    text = _REPR.repr(value)
    return text if len(text) <= MAX_VALUE + 10 else f'{text[:MAX_VALUE]}...'


class ParameterError(LvAeroelasticError, ValueError):
    """A parameter value, file or combination that is refused, with the reason."""


class InputError(LvAeroelasticError, ValueError):
    """A Mach or angle-of-attack sample that must not reach the integrator."""


class FlightError(LvAeroelasticError, ValueError):
    """A flight file that cannot be read, with the reason."""


class SolverError(LvAeroelasticError, RuntimeError):
    """The solver cannot make progress in time (a guard against an event loop without end)."""


class RecordingError(LvAeroelasticError, RuntimeError):
    """A bag or run file that cannot be written or read, with the reason."""


TEXT_LIMIT = 100   # characters of a user's text (a name, a frame_id) that a message quotes


def bounded(text, limit: int = TEXT_LIMIT) -> str:
    """
    Return ``str(text)`` cut to ``limit`` characters, with its length noted when cut.

    Every user-provided text that goes into a log line or an error message passes through
    this, so a 1 MB frame_id or a 100 KB name costs a line, not a megabyte of log.
    """
    text = text if isinstance(text, str) else str(text)
    if len(text) <= limit:
        return text
    return f'{text[:limit]}... ({len(text)} characters)'


def did_you_mean(name, known) -> str:
    """Return ``did you mean 'x'? `` for a near miss of one of ``known`` (a typo), else ''."""
    close = difflib.get_close_matches(str(name), [str(k) for k in known], n=1, cutoff=0.75)
    return f'did you mean {close[0]!r}? ' if close else ''


__all__ = ['bounded', 'brief', 'did_you_mean', 'LvAeroelasticError', 'ParameterError',
           'InputError', 'FlightError', 'RecordingError', 'SolverError']
