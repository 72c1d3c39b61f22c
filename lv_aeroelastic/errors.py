# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The one base exception of lv_aeroelastic, and the errors derived from it.

Every refusal the package makes on purpose (a parameter out of range, a flight that cannot
be read, a bag that cannot be written) is an :class:`LvAeroelasticError`; the command line
catches that base and prints one line, so a programming error still shows its traceback.
"""


class LvAeroelasticError(Exception):
    """Base of every error lv_aeroelastic raises on purpose, with the reason as text."""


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


__all__ = ['LvAeroelasticError', 'ParameterError', 'InputError', 'FlightError',
           'RecordingError', 'SolverError']
