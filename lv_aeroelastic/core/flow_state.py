# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Flow state at the payload-fairing cone/cylinder junction (the paper's Fig. 2 and Fig. 3).

Pure logic, no integration: which side of the fairing has changed flow, what force each side
is ramping toward, and whether the vehicle is in the Mach / angle-of-attack regime where flow
alternations exist (Introduction, Eq. 48). docs/model.md sections 2 and 3 fix the reading.

A side's threshold is expressed like a ``scipy.integrate.solve_ivp`` event: a level of z and a
direction of crossing. The solver finds the crossing and calls :meth:`FairingFlow.toggle`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterator

from ..errors import InputError

MACH_LIMITS = (0.0, 50.0)
AOA_LIMIT_RAD = math.pi


def check_mach(mach: float) -> None:
    """Raise InputError unless Mach is finite and physical."""
    if not math.isfinite(mach) or not MACH_LIMITS[0] <= mach <= MACH_LIMITS[1]:
        raise InputError(f'mach={mach!r} is not a Mach number in {list(MACH_LIMITS)}')


def check_aoa(aoa_rad: float) -> None:
    """Raise InputError unless the angle of attack is finite and within [-pi, pi] rad."""
    if not math.isfinite(aoa_rad) or abs(aoa_rad) > AOA_LIMIT_RAD:
        raise InputError(f'angle_of_attack={aoa_rad!r} rad is not within [-pi, pi]')


def check_inputs(mach: float, aoa_rad: float) -> None:
    """Raise InputError unless Mach and angle of attack are finite and physical."""
    check_mach(mach)
    check_aoa(aoa_rad)


@dataclasses.dataclass
class Regime:
    """
    Mach / angle-of-attack gate of the coupling, with hysteresis on every edge.

    The regime is entered only with ``mach_min <= M <= mach_max`` and ``|alpha| <= aoa_max``,
    and left only once an input is past an edge by more than its hysteresis band, so a noisy
    Mach signal does not chatter the coupling on and off.
    """

    mach_min: float
    mach_max: float
    mach_hysteresis: float
    aoa_max_deg: float
    aoa_hysteresis_deg: float
    active: bool = False

    @classmethod
    def from_parameters(cls, params, active: bool = False) -> 'Regime':
        """Build from a :class:`lv_aeroelastic.core.params.Parameters`."""
        return cls(params.mach_min, params.mach_max, params.mach_hysteresis,
                   params.aoa_max_deg, params.aoa_hysteresis_deg, active)

    def update(self, mach: float, aoa_rad: float) -> bool:
        """Apply one input sample; return whether the regime is active afterwards."""
        aoa = abs(math.degrees(aoa_rad))
        if self.active:
            band = self.mach_hysteresis
            self.active = (self.mach_min - band <= mach <= self.mach_max + band
                           and aoa <= self.aoa_max_deg + self.aoa_hysteresis_deg)
        else:
            self.active = (self.mach_min <= mach <= self.mach_max and aoa <= self.aoa_max_deg)
        return self.active


@dataclasses.dataclass
class Side:
    """
    One side of the fairing.

    ``sign`` is +1 for side A (changes when z rises through its threshold, force -1) and -1
    for side B (changes when z falls through its threshold, force +1).
    """

    sign: int
    changed: bool = False
    force: float = 0.0
    target: float = 0.0

    @property
    def name(self) -> str:
        """Side name: ``A`` or ``B``."""
        return 'A' if self.sign > 0 else 'B'

    def beyond(self, z: float, level: float) -> bool:
        """
        Whether z is on the changed side of ``level`` (z >= level for A, z < level for B).

        The asymmetric equality is the z_cr = 0 tie-break of docs/model.md: z = 0 counts as
        side A changed, so exactly one side is changed at any z.
        """
        return z >= level if self.sign > 0 else z < level


@dataclasses.dataclass(frozen=True)
class Crossing:
    """A threshold event: z crossing ``level`` in ``direction`` (+1 rising, -1 falling)."""

    side: int
    level: float
    direction: int


class FairingFlow:
    """
    Both sides of the fairing: thresholds with hysteresis, linear force ramps, gating.

    The force on each side moves linearly toward its target at rate ``1/dt`` (docs/model.md
    section 2); the total ``xi = xi_A + xi_B`` (Eq. 1) is therefore continuous and piecewise
    linear, which is what lets the solver march exactly from event to event.
    """

    def __init__(self, critical_deflection: float, hysteresis: float, flow_lag_s: float,
                 aoa_per_unit_z_deg: float = 0.0):
        self.sides = (Side(+1), Side(-1))
        self.active = False
        self.aoa_deg = 0.0
        self.fault = 'none'
        self.configure(critical_deflection, hysteresis, flow_lag_s, aoa_per_unit_z_deg)

    def configure(self, critical_deflection: float, hysteresis: float, flow_lag_s: float,
                  aoa_per_unit_z_deg: float) -> None:
        """Change the flow parameters; the side states are kept (call reconcile after)."""
        self.z_cr = critical_deflection
        self.hysteresis = hysteresis
        self.lag = flow_lag_s
        self.aoa_per_z = aoa_per_unit_z_deg

    # thresholds ---------------------------------------------------------------------------
    @property
    def bias(self) -> float:
        """Shift of both thresholds by the angle-of-attack bias, -alpha/k (docs/model.md 3)."""
        return -self.aoa_deg / self.aoa_per_z if self.aoa_per_z > 0.0 else 0.0

    def change_level(self, side: Side) -> float:
        """Level of z at which ``side`` changes state: +z_cr (A) or -z_cr (B), biased."""
        return side.sign * self.z_cr + self.bias

    def revert_level(self, side: Side) -> float:
        """Level at which a changed ``side`` reverts: the change level, back by h."""
        return self.change_level(side) - side.sign * self.hysteresis

    def crossings(self) -> Iterator[Crossing]:
        """
        Return the threshold events that would toggle a side next.

        None outside the regime, and none while a fault freezes the sides or turns the
        flow-state force off.
        """
        if not self.active or self.fault != 'none':
            return
        for index, side in enumerate(self.sides):
            if side.changed:
                yield Crossing(index, self.revert_level(side), -side.sign)
            else:
                yield Crossing(index, self.change_level(side), side.sign)

    # state changes ------------------------------------------------------------------------
    def _retarget(self) -> None:
        on = self.active and self.fault != 'off'
        for side in self.sides:
            side.target = -float(side.sign) if (on and side.changed) else 0.0

    def set_fault(self, fault: str, z: float) -> bool:
        """
        Inject a flow-state fault: ``none``, ``frozen`` or ``off``.

        ``frozen``: the sides keep their state whatever z does; ``off``: no flow-state force
        (every target 0, the force ramps out over dt).

        Back to ``none`` the sides are set from the current z again. Returns whether the
        trajectory's inputs changed.
        """
        if fault == self.fault:
            return False
        self.fault = fault
        if fault == 'none':
            self.reconcile(z)
        else:
            self._retarget()
        return True

    def toggle(self, index: int) -> None:
        """Flip a side's flow state (its crossing was found); the ramp turns around."""
        side = self.sides[index]
        side.changed = not side.changed
        self._retarget()

    def reconcile(self, z: float) -> bool:
        """Set each side's state from the current z, honouring hysteresis; report a change."""
        changed = False
        for side in self.sides:
            if not self.active or self.fault == 'frozen':
                state = side.changed
            elif side.changed:
                state = side.beyond(z, self.revert_level(side))
            else:
                state = side.beyond(z, self.change_level(side))
            changed |= state != side.changed
            side.changed = state
        before = [s.target for s in self.sides]
        self._retarget()
        return changed or before != [s.target for s in self.sides]

    def degenerate_rest(self, z: float, v: float) -> bool:
        """
        Whether (z, z') is the degenerate point of docs/model.md sec. 2: z_cr = 0, exact rest.

        Both change levels coincide with z (z_cr = 0, biased alike), z' = 0 and no force acts:
        the tie-break changes side A, whose force ramping from zero would make z leave rest
        downwards and toggle A back at once, without end.
        """
        a, b = self.sides
        return (self.z_cr == 0.0 and v == 0.0 and self.force == 0.0
                and z == self.change_level(a) == self.change_level(b))

    def _develop_tie_break(self, z: float, v: float) -> None:
        """
        Resolve the degenerate rest state as the project does (docs/model.md section 2).

        The tie-break side starts with its force fully developed, as a side beyond its
        threshold does; the mode then leaves rest downwards, so at that same instant side A
        reverts and side B changes, and the response grows to the limit cycle (Eq. 46a: rest
        is unstable; the paper's Fig. 10 starts from z_ic = 0).
        """
        if self.active and self.fault == 'none' and self.degenerate_rest(z, v):
            for side in self.sides:
                if side.changed:
                    side.force = side.target

    def start(self, z: float, v: float = 0.0) -> None:
        """
        Set the initial condition inside the regime (docs/model.md section 2).

        Sides whose threshold z already exceeds start changed with the force fully developed;
        a side changed only by the tie-break (z exactly at the level) ramps from zero, except
        at the degenerate rest state (:meth:`_develop_tie_break`).
        """
        for side in self.sides:
            side.changed = False
            side.force = 0.0
        self.reconcile(z)
        for side in self.sides:
            if side.changed and z != self.change_level(side):
                side.force = side.target
        self._develop_tie_break(z, v)

    def set_inputs(self, active: bool, aoa_deg: float, z: float, v: float = 1.0) -> bool:
        """
        Apply the regime flag and angle of attack at displacement z; report a change.

        On entry the sides are set from z and their forces ramp in from where they are
        (degenerate rest excepted, :meth:`_develop_tie_break`); on exit every target
        becomes 0, so the force ramps out over dt and the mode rings down.
        """
        entering = active and not self.active
        moved = active != self.active or (self.aoa_per_z > 0.0 and aoa_deg != self.aoa_deg)
        self.active = active
        self.aoa_deg = aoa_deg
        if not active:
            for side in self.sides:
                side.changed = False
        changed = self.reconcile(z) or moved
        if entering:
            self._develop_tie_break(z, v)
        return changed

    # forces -------------------------------------------------------------------------------
    @property
    def force(self) -> float:
        """Total normalized force xi of Eq. (1)."""
        return self.sides[0].force + self.sides[1].force

    def slopes(self) -> tuple[float, float]:
        """d(xi_side)/dt of each side now: +-1/dt while ramping, else 0."""
        return tuple(0.0 if s.force == s.target
                     else math.copysign(1.0 / self.lag, s.target - s.force)
                     for s in self.sides)

    def time_to_ramp_end(self) -> float:
        """Time until the next ramp reaches its target (inf if nothing ramps)."""
        times = [abs(s.target - s.force) * self.lag for s in self.sides if s.force != s.target]
        return min(times, default=math.inf)

    def advance(self, dtau: float, ramp_end: bool = False) -> None:
        """Move the forces along their ramps by ``dtau``; snap ramps that end there."""
        for side, slope in zip(self.sides, self.slopes()):
            if slope:
                side.force += slope * dtau
                over = (side.force - side.target) * math.copysign(1.0, slope)
                if over >= 0.0 or (ramp_end and abs(side.force - side.target) < 1e-9):
                    side.force = side.target

    def describe(self) -> str:
        """Short text for logs and diagnostics, e.g. ``A:changed B:nominal``."""
        return ' '.join(f'{s.name}:{"changed" if s.changed else "nominal"}' for s in self.sides)
