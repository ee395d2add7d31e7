"""Online environment-stiffness and sensor-noise estimates (robust AVIC) as a LeafSystem."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiscreteValues,
    LeafSystem,
    ValueProducer,
)

from avic_drake.control.estimator_state import advance_packed, initial_packed, packed_identified
from avic_drake.control.stiffness_estimator import StiffnessEstimatorParams
from avic_drake.systems._ports import depends_on


class StiffnessNoiseEstimator(LeafSystem):
    """k̂_e by gated increment RLS and σ̂ from the force's second difference.

    .. pydrake_system::
        name: StiffnessNoiseEstimator
        input_ports:
        - measured_force
        - press_position
        output_ports:
        - stiffness_estimate
        - noise_std_estimate
        - stiffness_identified

    The math is ``control/stiffness_estimator.py``, stepped by
    ``control/estimator_state.advance_packed``; the state is the packed vector (k̂_e,
    information, noise power, anchor, histories), in the context, advanced once per control
    period. ``press_position`` is the position the press into the surface is measured on:
    the commanded x_c, or x_c - x_r where the plant's reference tracks the surface
    (``MakeForceController(reference_tracks_surface=True)``). The outputs at t_k are the
    estimates after the sample (y_k, p(k)) (direct feedthrough of ``measured_force``; the
    position is the impedance law's state output, so there is no algebraic loop), which is
    the order the schedule was designed and measured with (``docs/robust_avic.md``).
    ``params.latency`` must already include the sensor's delay and lag
    (``AdaptiveVariableImpedance.resolved_estimator``).
    """

    def __init__(self, params: StiffnessEstimatorParams, *, period: float = 1e-3):
        super().__init__()
        params.validate()
        self._params = params
        self._force = self.DeclareVectorInputPort("measured_force", 1)
        self._position = self.DeclareVectorInputPort("press_position", 1)
        self.DeclareDiscreteState(initial_packed(params).tolist())
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._Update
        )
        tickets = depends_on(self, self._force, self._position)
        # (new packed state, k̂_e, σ̂) of this tick, computed once for the outputs and update.
        self._step = self.DeclareCacheEntry(
            description="estimator_step",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(None), calc=self._CalcStep
            ),
            prerequisites_of_calc=tickets,
        )
        self.DeclareVectorOutputPort("stiffness_estimate", 1, self._CalcStiffness, tickets)
        self.DeclareVectorOutputPort("noise_std_estimate", 1, self._CalcNoise, tickets)
        # 1 once k̂_e is identified (``stiffness_estimator.identified``) or, while the level
        # fit runs, is its upper bound (``level_bounded``, iteration 5), else 0.
        self.DeclareVectorOutputPort(
            "stiffness_identified",
            1,
            lambda context, output: output.SetAtIndex(0, self._step.Eval(context)[3]),
            tickets,
        )

    @property
    def params(self) -> StiffnessEstimatorParams:
        return self._params

    def _CalcStep(self, context: Context, value: AbstractValue) -> None:
        new, stiffness, noise = advance_packed(
            self._params,
            context.get_discrete_state_vector().value().tolist(),
            self._force.Eval(context).item(),
            self._position.Eval(context).item(),
        )
        identified = bool(packed_identified(self._params, new, noise))
        value.set_value((new, stiffness, noise, 1.0 if identified else 0.0))

    def _CalcStiffness(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._step.Eval(context)[1])

    def _CalcNoise(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._step.Eval(context)[2])

    def _Update(self, context: Context, discrete_state: DiscreteValues) -> None:
        discrete_state.set_value(self._step.Eval(context)[0])
