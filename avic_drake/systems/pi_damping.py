"""The PI law of Eq. 20, as a damping force, with anti-windup and a chosen hand-over."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiscreteValues,
    LeafSystem,
    ValueProducer,
)

from avic_drake.control.gain_schedule import (
    ScheduleContext,
    identified_pi,
    scheduled_pi,
    settled_samples,
    switch_band,
)
from avic_drake.control.impedance import ImpedanceParams, effective_damping
from avic_drake.control.pi import (
    PiParams,
    advance_force_integral,
    clamp_integral,
    entry_integral,
    pi_damping_force,
    scheduled_entry_integral,
    velocity_saturated,
)
from avic_drake.control.switching import Mode
from avic_drake.systems._ports import depends_on

_PI = float(Mode.PI)


class PiDampingLaw(LeafSystem):
    """u = k_p e_f + k_i ∫e_f dτ while the switch is in PI mode and a force is commanded.

    .. pydrake_system::
        name: PiDampingLaw
        input_ports:
        - force_error
        - mode
        - fuzzy_damping_increment
        - velocity_error
        - desired_force
        - stiffness_estimate (scheduled only)
        - noise_std_estimate (scheduled only)
        - stiffness_identified (scheduled only)
        output_ports:
        - damping_force
        - damping_increment

    With no force commanded (f_d <= 0: free moves in the cell) the branch is idle, u = 0,
    and the next entry applies ``integral_on_entry`` again (a reset by default): a value
    left from the last hold would otherwise keep pushing u = k_i ∫e_f into the motion
    between holds.

    State: [∫e_f dτ, was_active]. On entering PI the integral is set by
    ``PiParams.integral_on_entry``; "bumpless" uses the fuzzy damping force
    (b_d + Δb_fuzzy, floored, minus b_d) · ė_x from the last two inputs.

    With a ``schedule`` (robust AVIC) the gains are scheduled every sample from k̂_e and
    σ̂ (``gain_schedule.scheduled_pi``), the PI mode runs at its own damping b_PI, given
    as ``damping_increment`` = b_PI - b_d (0 without a schedule: Eq. 21 sets Δb = 0 in PI),
    and the state's integral is the force J = Σ T k_i(k) e_f(k) [N] (u = k_p e_f + J), so
    a change of the scheduled k_i does not bump u; "bumpless" then hands over
    (b_fuzzy - b_PI) ė_x. Once k̂_e is identified the gains are those of
    ``gain_schedule.identified_pi`` (iteration 4), P only with J = 0: 0.7 of the noise-free
    crossover while |e_f| > ε, a crossover decaying to the noise cap inside the band; a
    third state counts the samples in band (``gain_schedule.settled_samples``).
    """

    def __init__(
        self,
        params: PiParams,
        impedance: ImpedanceParams,
        *,
        period: float = 1e-3,
        schedule: ScheduleContext | None = None,
    ):
        super().__init__()
        self._params = params
        self._impedance = impedance
        self._period = period
        self._schedule = schedule
        self._error = self.DeclareVectorInputPort("force_error", 1)
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self._fuzzy = self.DeclareVectorInputPort("fuzzy_damping_increment", 1)
        self._velocity = self.DeclareVectorInputPort("velocity_error", 1)
        self._desired = self.DeclareVectorInputPort("desired_force", 1)
        inputs = [self._error, self._mode, self._fuzzy, self._velocity, self._desired]
        if schedule is not None:
            self._stiffness = self.DeclareVectorInputPort("stiffness_estimate", 1)
            self._noise = self.DeclareVectorInputPort("noise_std_estimate", 1)
            self._identified = self.DeclareVectorInputPort("stiffness_identified", 1)
            inputs += [self._stiffness, self._noise, self._identified]
        self._state = self.DeclareDiscreteState(2 if schedule is None else 3)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._UpdateIntegral
        )
        tickets = depends_on(self, *inputs)
        # (error, integral this tick) while the branch is active, else None: computed once
        # per tick for both the output and the update.
        self._branch = self.DeclareCacheEntry(
            description="pi_branch",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(None), calc=self._CalcBranch
            ),
            prerequisites_of_calc=tickets,
        )
        self.DeclareVectorOutputPort("damping_force", 1, self._CalcDampingForce, tickets)
        if schedule is None:
            self._zero = self.DeclareVectorOutputPort(
                "damping_increment",
                1,
                lambda context, output: output.SetAtIndex(0, 0.0),
                {self.nothing_ticket()},
            )
        else:
            gain_tickets = depends_on(
                self, self._stiffness, self._noise, self._desired, self._error, self._identified
            )
            # (b_PI, k_p, k_i, identified, samples in band) of this tick.
            self._gains = self.DeclareCacheEntry(
                description="pi_gains",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(None), calc=self._CalcGains
                ),
                prerequisites_of_calc=gain_tickets,
            )
            self.DeclareVectorOutputPort("damping_increment", 1, self._CalcIncrement, gain_tickets)

    def _CalcGains(self, context: Context, value: AbstractValue) -> None:
        s = self._schedule
        desired = self._desired.Eval(context).item()
        noise = self._noise.Eval(context).item()
        error = self._error.Eval(context).item()
        eps, h = switch_band(s.rules, desired_force=desired, noise_std=noise)
        settled = float(
            settled_samples(
                context.get_discrete_state_vector()[2],
                force_error=error,
                threshold=eps,
                hysteresis=h,
            )
        )
        args = dict(
            mass=s.mass,
            damping=s.damping,
            stiffness=self._stiffness.Eval(context).item(),
            dead_time=s.dead_time,
            period=s.period,
            desired_force=desired,
            noise_std=noise,
        )
        identified = self._identified.Eval(context).item() > 0.5
        if identified:
            fast = bool(abs(error) > eps)
            b_pi, kp, ki = identified_pi(s.rules, fast=fast, settled=settled, **args)
        else:
            b_pi, kp, ki = scheduled_pi(s.rules, **args)
        value.set_value((float(b_pi), float(kp), float(ki), identified, settled))

    def _CalcIncrement(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._gains.Eval(context)[0] - self._schedule.damping)

    def _CalcBranch(self, context: Context, value: AbstractValue) -> None:
        if self._mode.Eval(context).item() != _PI or not self._desired.Eval(context).item() > 0:
            value.set_value(None)
            return
        error = self._error.Eval(context).item()
        if self._schedule is not None and self._gains.Eval(context)[3]:
            # The identified mode is P only, J = 0 (gain_schedule doc).
            value.set_value((error, 0.0))
            return
        value.set_value((error, self._integral_now(context, error)))

    def _integral_now(self, context: Context, error: float) -> float:
        """The integral the output uses this tick (the entry value on a switch-in)."""
        integral, was_active = context.get_discrete_state_vector().value().tolist()[:2]
        if was_active:
            return integral
        fuzzy_damping = (
            effective_damping(self._impedance, self._fuzzy.Eval(context).item())
            - self._impedance.damping
        )
        if self._schedule is None:
            handover = fuzzy_damping * self._velocity.Eval(context).item()
            return entry_integral(self._params, integral, error, handover)
        b_pi, kp = self._gains.Eval(context)[:2]
        handover = (fuzzy_damping - (b_pi - self._schedule.damping)) * self._velocity.Eval(
            context
        ).item()
        return scheduled_entry_integral(self._params, integral, kp, error, handover)

    def _CalcDampingForce(self, context: Context, output: BasicVector) -> None:
        branch = self._branch.Eval(context)
        if branch is None:
            output.SetAtIndex(0, 0.0)
        elif self._schedule is None:
            output.SetAtIndex(0, pi_damping_force(self._params, *branch))
        else:
            error, integral_force = branch
            output.SetAtIndex(0, self._gains.Eval(context)[1] * error + integral_force)

    def _UpdateIntegral(self, context: Context, discrete_state: DiscreteValues) -> None:
        branch = self._branch.Eval(context)
        if self._schedule is not None:
            gains = self._gains.Eval(context)
            discrete_state.get_mutable_vector().SetAtIndex(2, gains[4])
        if branch is None:
            if context.get_discrete_state_vector()[1]:
                discrete_state.get_mutable_vector().SetAtIndex(1, 0.0)
            return
        error, integral = branch
        if self._schedule is None:
            new = clamp_integral(self._params, integral + error * self._period)
        else:
            # Held while the velocity clamp saturates (J = 0 in the identified mode).
            saturated = velocity_saturated(
                self._velocity.Eval(context).item(), error, self._impedance.max_velocity
            )
            new = float(
                advance_force_integral(
                    self._params, integral, gains[2], error, self._period, saturated=saturated
                )
            )
        discrete_state.get_mutable_vector().SetAtIndex(0, new)
        discrete_state.get_mutable_vector().SetAtIndex(1, 1.0)
