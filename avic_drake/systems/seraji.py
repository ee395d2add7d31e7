"""Seraji & Colbaugh 1997's indirect adaptive scheme (``control/seraji.py``) as LeafSystems."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from avic_drake.control.seraji import (
    SerajiIndirectAdaptive,
    initial_estimator_state,
    rls_update,
    seraji_impedance_matrices,
    seraji_reference,
    surface_estimate,
)
from avic_drake.systems._ports import depends_on


class EnvironmentEstimator(LeafSystem):
    """RLS with forgetting on f_e = k_e (x - x_e) in contact; x_r = x̂_e + f_d / k̂_e.

    .. pydrake_system::
        name: EnvironmentEstimator
        input_ports:
        - measured_force
        - commanded_position
        - desired_force
        - reference_position
        output_ports:
        - target_reference
        - stiffness_estimate
        - surface_estimate

    State: ``control.seraji.ESTIMATOR_STATE`` (k̂_e, ĉ, covariance, anchor), and with
    ``rls_latency`` n > 0 the last n commanded positions. The outputs use the estimates from the
    samples up to t_{k-1}; the update at t_k adds (x_c,k-n, f_k).
    """

    def __init__(self, config: SerajiIndirectAdaptive, *, period: float = 1e-3):
        super().__init__()
        self._config = config
        self._force = self.DeclareVectorInputPort("measured_force", 1)
        self._position = self.DeclareVectorInputPort("commanded_position", 1)
        self._desired = self.DeclareVectorInputPort("desired_force", 1)
        self._reference = self.DeclareVectorInputPort("reference_position", 1)
        self._state = self.DeclareDiscreteState(initial_estimator_state(config))
        # The last ``rls_latency`` commanded positions, oldest first.
        self._latency = int(config.rls_latency)
        if self._latency:
            # NaN until filled: a pair is then made with the current position.
            self._history = self.DeclareDiscreteState(np.full(self._latency, np.nan))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._UpdateEstimates
        )
        self.DeclareVectorOutputPort(
            "target_reference",
            1,
            self._CalcTargetReference,
            depends_on(self, self._desired, self._reference),
        )
        self.DeclareVectorOutputPort("stiffness_estimate", 1, self._CalcStiffness, depends_on(self))
        self.DeclareVectorOutputPort(
            "surface_estimate", 1, self._CalcSurface, depends_on(self, self._reference)
        )

    def _estimates(self, context: Context):
        return context.get_discrete_state(self._state).value()

    def _CalcTargetReference(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(
            0,
            seraji_reference(
                self._estimates(context),
                self._desired.Eval(context)[0],
                self._reference.Eval(context)[0],
            ),
        )

    def _CalcStiffness(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._estimates(context)[0])

    def _CalcSurface(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(
            0, surface_estimate(self._estimates(context), self._reference.Eval(context)[0])
        )

    def _UpdateEstimates(self, context: Context, discrete_state: DiscreteValues) -> None:
        position = self._position.Eval(context)[0]
        paired = position
        if self._latency:
            history = context.get_discrete_state(self._history).value()
            paired = position if math.isnan(history[0]) else history[0]
            discrete_state.set_value(self._history, [*history[1:], position])
        discrete_state.set_value(
            self._state,
            rls_update(
                self._config, self._estimates(context), paired, self._force.Eval(context)[0]
            ),
        )


class StiffImpedanceLaw(LeafSystem):
    """m_d ë + b_d ė + k_d (x_c - x_r) = -e_f, x_c = x_given + e_x; exact ZOH per period.

    .. pydrake_system::
        name: StiffImpedanceLaw
        input_ports:
        - force_error
        - target_reference
        - reference_position
        output_ports:
        - commanded_position
        - velocity_error
        - damping
        - damping_force

    State [e_x, ė_x] as ``ImpedanceLaw``'s (so a plant's initial conditions set it the same
    way): e_x is measured from the given reference x_given; the spring pulls x_c towards
    the target reference x_r. ``damping_force`` is the spring force u = k_d (x_c - x_r);
    ``damping`` is the constant b_d. ``impedance.max_velocity`` clamps ė_x as in Eq. 12's law.
    """

    def __init__(self, config: SerajiIndirectAdaptive, *, period: float = 1e-3):
        super().__init__()
        self._params = config.impedance
        self._period = period
        self._ad, self._bd = seraji_impedance_matrices(config, period)
        self._error = self.DeclareVectorInputPort("force_error", 1)
        self._target = self.DeclareVectorInputPort("target_reference", 1)
        self._reference = self.DeclareVectorInputPort("reference_position", 1)
        self._state = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._UpdateImpedance
        )
        self.DeclareVectorOutputPort(
            "commanded_position",
            1,
            self._CalcCommandedPosition,
            depends_on(self, self._reference),
        )
        self.DeclareVectorOutputPort("velocity_error", 1, self._CalcVelocityError, depends_on(self))
        self.DeclareVectorOutputPort(
            "damping",
            1,
            lambda context, output: output.SetAtIndex(0, self._params.damping),
            {self.nothing_ticket()},
        )
        self.DeclareVectorOutputPort(
            "damping_force",
            1,
            self._CalcSpringForce,
            depends_on(self, self._target, self._reference),
        )

    def _CalcCommandedPosition(self, context: Context, output: BasicVector) -> None:
        position_error = context.get_discrete_state(self._state).GetAtIndex(0)
        output.SetAtIndex(0, self._reference.Eval(context)[0] + position_error)

    def _CalcVelocityError(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state(self._state).GetAtIndex(1))

    def _CalcSpringForce(self, context: Context, output: BasicVector) -> None:
        position_error = context.get_discrete_state(self._state).GetAtIndex(0)
        offset = self._target.Eval(context)[0] - self._reference.Eval(context)[0]
        output.SetAtIndex(0, self._params.stiffness * (position_error - offset))

    def _UpdateImpedance(self, context: Context, discrete_state: DiscreteValues) -> None:
        state = context.get_discrete_state(self._state).value()
        offset = self._target.Eval(context)[0] - self._reference.Eval(context)[0]
        drive = -self._error.Eval(context)[0] + self._params.stiffness * offset
        new = self._ad @ state + self._bd * drive
        limit = self._params.max_velocity
        if limit > 0 and abs(new[1]) > limit:
            new[1] = math.copysign(limit, new[1])
            new[0] = state[0] + 0.5 * (state[1] + new[1]) * self._period
        discrete_state.set_value(self._state, new)
