"""The supervisor's transition function: one element's phases move, approach, hold, retract.

Plain Python (no Drake system): :func:`supervisor_step` maps (state, time, measured force,
commanded position) to the next state; ``SupportSupervisor`` calls it at 1 kHz (Sect. 7).

For each visit (a support point):

1. MOVE: a smooth (quintic time scaling, slerped orientation) Cartesian move of the pad from
   where it is to the standoff pose, ``standoff`` before the support point along n;
2. APPROACH: f_d = 0, the reference x_r moves along n at ``approach_speed`` from -standoff
   towards the estimated surface x̂_e = x_e + ``surface_position_error`` (x_e = 0 on the
   undeflected panel). If x_r reaches x̂_e without contact (an estimate short of the
   surface), f_d := hold force and the impedance law searches forward (its speed is bounded
   by ``ImpedanceParams.max_velocity``);
3. HOLD: on contact (measured force > ``contact_threshold``) f_d := ``hold_force`` and the
   hold timer starts; x_r keeps moving to x̂_e and stops there. Contact lost for longer than
   ``contact_loss_time`` -> REAPPROACH (f_d stays, the law drives the pad forward), and on
   contact again the hold restarts;
4. RETRACT: after ``hold_duration``, f_d := 0 and x_r moves back at ``retract_speed`` until
   the commanded position is back at the standoff; then the next visit, or home.

Safety: a desired or measured force above ``safety_force_limit``, or a forward search that
passes ``reach_depth`` without contact -> SAFETY_RETRACT (f_d = 0, retract, home) and the
element's remaining visits are dropped; the event is reported.

The controller is the unchanged ``MakeForceController`` diagram. Its impedance state e_x is
not reset between visits; instead, at the start of each approach the supervisor offsets
the reference it feeds, x_r,fed = x_r - e_x(t_0), so that x_c = x_r,fed + e_x starts on the
nominal reference. With k_d = 0 the law depends only on e_x's changes, so this is exactly a
reset of e_x, and both IC and AVIC follow the same nominal reference x_r (logged as
``reference_position``).
"""

import copy
import dataclasses
import enum
import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform

from avic_drake.bounds import FORCE_WHY, MAX_FORCE
from avic_drake.environment import Event, HoldRecord
from avic_drake.validation import POSITIVE, Rule, check_fields


class Phase(enum.IntEnum):
    """The ``phase`` column."""

    WAIT = 0
    MOVE = 1
    APPROACH = 2
    HOLD = 3
    REAPPROACH = 4
    RETRACT = 5
    SAFETY_RETRACT = 6
    DONE = 7


#: Phases in which the pad is commanded along the approach axis by the force controller.
AXIS_PHASES = (Phase.APPROACH, Phase.HOLD, Phase.REAPPROACH, Phase.RETRACT, Phase.SAFETY_RETRACT)


@dataclasses.dataclass(kw_only=True)
class SupervisorParams:
    """Motion and force limits of the support sequence (units in each comment)."""

    # Standoff before the support point along n at the end of a move [m]; in (0, 1].
    standoff: float = 0.030
    # Approach speed of the reference along n [m/s]; > 0.
    approach_speed: float = 0.020
    # Retract speed of the reference along n [m/s]; > 0.
    retract_speed: float = 0.050
    # Mean Cartesian speed of free moves [m/s]; > 0.
    move_speed: float = 0.20
    # Shortest free move [s]; > 0.
    min_move_duration: float = 0.5
    # Measured force above which the pad is in contact [N]; in (0, MAX_FORCE = 1e5].
    contact_threshold: float = 1.0
    # Force held on each support point [N]; > contact_threshold, <= MAX_FORCE.
    hold_force: float = 15.0
    # Contact counts as lost after the force stays below the threshold this long [s]; > 0.
    contact_loss_time: float = 0.050
    # Safety limit on desired and measured force [N]; 0 = 3 x hold_force; <= MAX_FORCE.
    safety_force_limit: float = 0.0
    # Deepest reference/command along n that is checked for reachability at build [m];
    # in (0, 1].
    reach_depth: float = 0.040

    @property
    def force_limit(self) -> float:
        return self.safety_force_limit if self.safety_force_limit > 0 else 3.0 * self.hold_force

    def validate(self, prefix: str = "supervisor") -> None:
        positive = (
            "standoff",
            "approach_speed",
            "retract_speed",
            "move_speed",
            "min_move_duration",
            "contact_threshold",
            "contact_loss_time",
            "reach_depth",
        )
        rules = dict.fromkeys(positive, POSITIVE)
        # Forces [N]: at most MAX_FORCE (avic_drake.bounds), as every force input.
        force = Rule(lo=0.0, hi=MAX_FORCE, lo_open=True, unit="N", why=FORCE_WHY)
        rules.update(contact_threshold=force, hold_force=force)
        # Lengths along n [m]: at most 1 m (the cell is about 2 m across; 1e300 overflowed
        # the reachability message).
        length = Rule(lo=0.0, hi=1.0, lo_open=True, unit="m", why="the cell's scale")
        rules.update(standoff=length, reach_depth=length)
        rules["safety_force_limit"] = Rule(lo=0.0, hi=MAX_FORCE, unit="N", why=FORCE_WHY)
        check_fields(self, prefix, rules)
        if not self.hold_force > self.contact_threshold:
            raise ValueError(
                f"{prefix}.hold_force must be > contact_threshold = {self.contact_threshold} N, "
                f"got {self.hold_force}"
            )
        if not (self.safety_force_limit == 0 or self.safety_force_limit > self.hold_force):
            raise ValueError(
                f"{prefix}.safety_force_limit must be 0 (= 3 x hold_force) or above "
                f"hold_force = {self.hold_force} N, got {self.safety_force_limit}"
            )


@dataclasses.dataclass
class VisitPlan:
    """A visit as the supervisor executes it (poses resolved at build time)."""

    support_point: str
    # Index of the support point in the probe's list (the ``support_point`` output).
    point_index: int
    # Approach axis frame A: origin on the nominal support point, +z = n, pad orientation.
    X_WA: RigidTransform
    # x̂_e along n [m].
    surface_estimate: float
    hold_duration: float
    start_time: float


@dataclasses.dataclass
class SupervisorState:
    phase: Phase = Phase.WAIT
    visit: int = 0
    phase_start: float = 0.0
    move_from: RigidTransform = dataclasses.field(default_factory=RigidTransform)
    move_to: RigidTransform = dataclasses.field(default_factory=RigidTransform)
    move_duration: float = 1.0
    axis: RigidTransform = dataclasses.field(default_factory=RigidTransform)
    nominal_reference: float = 0.0
    offset: float = 0.0
    desired_force: float = 0.0
    contact_time: float = math.nan
    below_since: float = math.nan
    events: tuple = ()
    holds: tuple = ()

    def __copy__(self) -> "SupervisorState":
        # A field-by-field copy, without copy.copy's reduce protocol (Drake copies the
        # abstract state twice per step).
        clone = object.__new__(SupervisorState)
        clone.__dict__.update(self.__dict__)
        return clone

    def __deepcopy__(self, memo) -> "SupervisorState":
        # RigidTransform is immutable here (always replaced, never mutated): copy shallowly.
        return self.__copy__()


def smooth_step(fraction: float) -> float:
    """Quintic time scaling 10 s³ - 15 s⁴ + 6 s⁵ on [0, 1] (zero end velocity, acceleration)."""
    s = min(max(fraction, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def interpolate_pose(X_from: RigidTransform, X_to: RigidTransform, s: float) -> RigidTransform:
    """Straight-line position and slerped orientation at fraction s."""
    q_from = X_from.rotation().ToQuaternion()
    q_to = X_to.rotation().ToQuaternion()
    q = q_from.slerp(s, q_to)
    return RigidTransform(
        Quaternion(q.wxyz() / np.linalg.norm(q.wxyz())),
        (1.0 - s) * X_from.translation() + s * X_to.translation(),
    )


@dataclasses.dataclass
class SupportSequence:
    """What one element's transition function is fixed on: limits, visits, home, rate."""

    params: SupervisorParams
    visits: list[VisitPlan]
    # Pad pose at HOME (the start and the end of the sequence).
    X_W_home: RigidTransform
    # Robot name, the source of its events and holds.
    name: str = "support_robot"
    # Update period [s].
    period: float = 1e-3

    def initial_state(self) -> SupervisorState:
        """WAIT at home (DONE if there is nothing to visit)."""
        return SupervisorState(
            phase=Phase.WAIT if self.visits else Phase.DONE,
            move_from=self.X_W_home,
            move_to=self.X_W_home,
            axis=self.X_W_home,
            nominal_reference=-self.params.standoff,
        )


def supervisor_step(
    seq: SupportSequence, state: SupervisorState, time: float, force: float, x_c: float
) -> SupervisorState:
    """The state after one update at ``time`` with measured force ``force`` [N] and the
    controller's commanded position ``x_c`` [m] along n (module docstring); ``state`` is
    left as it was."""
    state = copy.copy(state)
    _Advance(seq, state, time, force, x_c)
    return state


def _Event(seq: SupportSequence, state: SupervisorState, time: float, text: str) -> None:
    state.events = (*state.events, Event(time, seq.name, text))


def _Enter(state: SupervisorState, phase: Phase, time: float) -> None:
    state.phase = phase
    state.phase_start = time


def _StartMove(
    seq: SupportSequence, state: SupervisorState, time: float, X_from: RigidTransform
) -> None:
    if state.visit < len(seq.visits):
        visit = seq.visits[state.visit]
        target = visit.X_WA @ RigidTransform([0.0, 0.0, -seq.params.standoff])
        if time + 1e-9 < visit.start_time:
            state.move_from = state.move_to = X_from
            _Enter(state, Phase.WAIT, time)
            return
    else:
        target = seq.X_W_home
    distance = float(np.linalg.norm(target.translation() - X_from.translation()))
    state.move_from, state.move_to = X_from, target
    state.move_duration = max(seq.params.min_move_duration, distance / seq.params.move_speed)
    _Enter(state, Phase.MOVE, time)


def _Advance(
    seq: SupportSequence, state: SupervisorState, time: float, force: float, x_c: float
) -> None:
    p = seq.params
    dt = seq.period
    phase = state.phase
    if phase == Phase.DONE:
        return
    if phase == Phase.WAIT:
        if state.visit >= len(seq.visits) or time + 1e-9 >= seq.visits[state.visit].start_time:
            _StartMove(seq, state, time, state.move_to)
        return
    if phase == Phase.MOVE:
        if time - state.phase_start >= state.move_duration - 1e-9:
            if state.visit >= len(seq.visits):
                state.move_from = state.move_to
                _Enter(state, Phase.DONE, time)
                _Event(seq, state, time, "home, done")
                return
            visit = seq.visits[state.visit]
            # Re-zero the controller on the nominal reference (module docstring).
            position_error = x_c - (state.nominal_reference + state.offset)
            state.axis = visit.X_WA
            state.nominal_reference = -p.standoff
            state.offset = -position_error
            state.desired_force = 0.0
            state.contact_time = math.nan
            state.below_since = math.nan
            _Enter(state, Phase.APPROACH, time)
        return

    visit = seq.visits[state.visit]
    in_contact = force > p.contact_threshold
    if phase in (Phase.APPROACH, Phase.HOLD, Phase.REAPPROACH) and (
        state.desired_force > p.force_limit or force > p.force_limit
    ):
        which = "desired" if state.desired_force > p.force_limit else "measured"
        value = state.desired_force if which == "desired" else force
        _Event(
            seq,
            state,
            time,
            f"safety limit: {which} force {value:.2f} N > {p.force_limit:.2f} N at "
            f"{visit.support_point}, retracting",
        )
        if phase == Phase.HOLD:
            _RecordHold(seq, state, time, complete=False)
        state.desired_force = 0.0
        _Enter(state, Phase.SAFETY_RETRACT, time)
        return

    if phase in (Phase.APPROACH, Phase.REAPPROACH) and x_c > p.reach_depth:
        # Searching forward found nothing within the depth checked for reachability.
        _Event(
            seq,
            state,
            time,
            f"no contact within reach_depth = {p.reach_depth * 1e3:.0f} mm past "
            f"{visit.support_point}, retracting",
        )
        state.desired_force = 0.0
        _Enter(state, Phase.SAFETY_RETRACT, time)
        return

    if phase in (Phase.APPROACH, Phase.HOLD):
        state.nominal_reference = min(
            state.nominal_reference + p.approach_speed * dt, visit.surface_estimate
        )
    if phase == Phase.APPROACH:
        if in_contact:
            state.desired_force = p.hold_force
            state.contact_time = time
            state.below_since = math.nan
            _Event(
                seq, state, time, f"contact at {visit.support_point}, holding {p.hold_force:g} N"
            )
            _Enter(state, Phase.HOLD, time)
        elif (
            state.nominal_reference >= visit.surface_estimate - 1e-12 and state.desired_force == 0.0
        ):
            state.desired_force = p.hold_force
            _Event(
                seq,
                state,
                time,
                f"no contact at the estimated surface of {visit.support_point}, "
                "searching forward under force control",
            )
    elif phase == Phase.HOLD:
        if in_contact:
            state.below_since = math.nan
        elif math.isnan(state.below_since):
            state.below_since = time
        if not math.isnan(state.below_since) and time - state.below_since > p.contact_loss_time:
            _RecordHold(seq, state, state.below_since, complete=False)
            _Event(seq, state, time, f"contact lost at {visit.support_point}, re-approaching")
            _Enter(state, Phase.REAPPROACH, time)
        elif time - state.contact_time >= visit.hold_duration - 1e-9:
            _RecordHold(seq, state, time, complete=True)
            state.desired_force = 0.0
            _Enter(state, Phase.RETRACT, time)
    elif phase == Phase.REAPPROACH:
        if in_contact:
            state.contact_time = time
            state.below_since = math.nan
            _Event(seq, state, time, f"contact regained at {visit.support_point}, holding")
            _Enter(state, Phase.HOLD, time)
    elif phase in (Phase.RETRACT, Phase.SAFETY_RETRACT):
        state.nominal_reference -= p.retract_speed * dt
        if x_c <= -p.standoff:
            X_from = state.axis @ RigidTransform([0.0, 0.0, x_c])
            if phase == Phase.SAFETY_RETRACT:
                state.visit = len(seq.visits)
            else:
                state.visit += 1
            _StartMove(seq, state, time, X_from)


def _RecordHold(
    seq: SupportSequence, state: SupervisorState, end: float, *, complete: bool
) -> None:
    visit = seq.visits[state.visit]
    record = HoldRecord(
        robot=seq.name,
        visit=state.visit,
        support_point=visit.support_point,
        contact_time=state.contact_time,
        end=end,
        complete=complete,
        hold_force=seq.params.hold_force,
    )
    state.holds = (*state.holds, record)
