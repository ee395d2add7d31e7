"""The Fuzzy-PI switch of Eq. 21 as a LeafSystem that also gates the two laws."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiscreteValues,
    LeafSystem,
    ValueProducer,
)

from avic_drake.control.gain_schedule import ScheduleContext, switch_band, switch_thresholds
from avic_drake.control.switching import (
    Mode,
    SwitchParams,
    backoff_dwell,
    chatter_exits,
    dwell_step,
    identified_switch,
)
from avic_drake.systems._ports import depends_on

_FUZZY = float(Mode.FUZZY)
_PI = float(Mode.PI)


class FuzzyPiSwitch(LeafSystem):
    """Eq. 21: pass the fuzzy Δb while |e_f| > ε, the PI damping force while |e_f| <= ε.

    .. pydrake_system::
        name: FuzzyPiSwitch
        input_ports:
        - force_error
        - fuzzy_damping_increment
        - pi_damping_force
        - pi_damping_increment (scheduled only)
        - desired_force (scheduled only)
        - noise_std_estimate (scheduled only)
        - stiffness_identified (scheduled only)
        output_ports:
        - mode
        - damping_increment
        - damping_force

    State: [previous mode, samples held in it, chatter exits] (hysteresis band and minimum
    dwell, ``switching.dwell_step``; the dwell before a PI entry grows with the chatter
    exits, ``switching.backoff_dwell``, iteration 6); the run starts in FUZZY. With a
    ``schedule`` (robust AVIC) ε and h come from f_d and the measured noise σ̂
    (``gain_schedule.switch_band``; PI is entered at |e_f| <= ε - h, ``switch_thresholds``)
    and the PI mode passes the PI law's own damping increment b_PI - b_d; without one, ε and h are
    ``params.threshold`` and ``params.hysteresis`` and PI runs at Δb = 0 (Eq. 21). Once
    the scheduled estimator reports k̂_e identified, PI is held for every |e_f| and entered
    without the base dwell (``switching.identified_switch``, iteration 4; a chatter backoff
    above it is still waited out, iteration 12).
    """

    def __init__(
        self,
        params: SwitchParams,
        *,
        period: float = 1e-3,
        schedule: ScheduleContext | None = None,
    ):
        super().__init__()
        self._params = params
        self._schedule = schedule
        self._error = self.DeclareVectorInputPort("force_error", 1)
        self._fuzzy = self.DeclareVectorInputPort("fuzzy_damping_increment", 1)
        self._pi = self.DeclareVectorInputPort("pi_damping_force", 1)
        band_inputs = [self._error]
        increment_inputs = [self._error, self._fuzzy]
        if schedule is not None:
            self._pi_increment = self.DeclareVectorInputPort("pi_damping_increment", 1)
            self._desired = self.DeclareVectorInputPort("desired_force", 1)
            self._noise = self.DeclareVectorInputPort("noise_std_estimate", 1)
            self._identified = self.DeclareVectorInputPort("stiffness_identified", 1)
            band_inputs += [self._desired, self._noise, self._identified]
            increment_inputs += [self._desired, self._noise, self._pi_increment]
        self.DeclareDiscreteState([float(Mode.FUZZY), 0.0, 0.0])
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._UpdateMode
        )
        # (mode, samples held) of this tick, for the outputs and the update.
        self._step = self.DeclareCacheEntry(
            description="mode_step",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make((0.0, 0.0, 0.0)), calc=self._CalcStep
            ),
            prerequisites_of_calc=depends_on(self, *band_inputs),
        )
        self.DeclareVectorOutputPort("mode", 1, self._CalcMode, depends_on(self, *band_inputs))
        self.DeclareVectorOutputPort(
            "damping_increment",
            1,
            self._CalcDampingIncrement,
            depends_on(self, *increment_inputs),
        )
        self.DeclareVectorOutputPort(
            "damping_force",
            1,
            self._CalcDampingForce,
            depends_on(self, *band_inputs, self._pi),
        )

    def _CalcStep(self, context: Context, value: AbstractValue) -> None:
        previous, held, exits = context.get_discrete_state_vector().value().tolist()
        min_dwell = self._params.min_dwell
        dwell = float(backoff_dwell(min_dwell, previous, exits))
        if self._schedule is None:
            threshold, hysteresis = self._params.threshold, self._params.hysteresis
        else:
            eps, h = switch_band(
                self._schedule.rules,
                desired_force=self._desired.Eval(context).item(),
                noise_std=self._noise.Eval(context).item(),
            )
            entry, hysteresis = switch_thresholds(float(eps), float(h))
            threshold, dwell = identified_switch(
                entry, dwell, self._identified.Eval(context).item() > 0.5, previous, min_dwell
            )
        mode, now_held = dwell_step(
            threshold,
            hysteresis,
            dwell,
            self._error.Eval(context).item(),
            previous,
            held,
        )
        exits = chatter_exits(min_dwell, previous, mode, held, exits)
        value.set_value((float(mode), float(now_held), float(exits)))

    def _CalcMode(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._step.Eval(context)[0])

    def _CalcDampingIncrement(self, context: Context, output: BasicVector) -> None:
        # The mode from the cache entry, not through the mode port (one Eval fewer).
        mode = self._step.Eval(context)[0]
        if mode == _FUZZY:
            output.SetAtIndex(0, self._fuzzy.Eval(context).item())
        elif mode == _PI and self._schedule is not None:
            output.SetAtIndex(0, self._pi_increment.Eval(context).item())
        else:
            output.SetAtIndex(0, 0.0)

    def _CalcDampingForce(self, context: Context, output: BasicVector) -> None:
        pi = self._step.Eval(context)[0] == _PI
        output.SetAtIndex(0, self._pi.Eval(context).item() if pi else 0.0)

    def _UpdateMode(self, context: Context, discrete_state: DiscreteValues) -> None:
        discrete_state.set_value(list(self._step.Eval(context)))
