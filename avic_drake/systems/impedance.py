"""The position-based impedance law (Eq. 12; Eq. 9 when Δb = u = 0) as a LeafSystem."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from avic_drake.control.impedance import (
    ImpedanceParams,
    effective_damping,
    impedance_step,
    reference_drive,
)
from avic_drake.systems._ports import depends_on

#: Velocity below which the logged equivalent Δb of the PI branch is regularised [m/s].
EQUIVALENT_DAMPING_VELOCITY = 1e-4


class ImpedanceLaw(LeafSystem):
    """Integrates m_d ë_x + (b_d + Δb) ė_x + u = -e_f and commands x_c = x_r + e_x.

    .. pydrake_system::
        name: ImpedanceLaw
        input_ports:
        - force_error
        - damping_increment
        - damping_force
        - reference_position
        output_ports:
        - commanded_position
        - position_error
        - velocity_error
        - damping

    State: [e_x, ė_x], starting at rest with e_x = 0 (x_c = x_r), advanced
    exactly (zero-order hold) once per control period. ``damping`` is the
    total b_d + Δb in use; in PI mode, where Eq. 20's Δb = u/ė_x is singular,
    it reports the regularised equivalent b_d + u ė/(ė² + v²), v = 1e-4 m/s.

    With ``damp_reference_velocity`` the law also has a ``desired_force`` input and two
    more states [x_r(k-1), f_d(k-1) > 0], and while f_d has been > 0 for two samples the
    damping acts on the commanded velocity, m ë + b (ė + ẋ_r) = -e_f - u, ẋ_r the
    reference's backward difference (:func:`~avic_drake.control.impedance.reference_drive`).
    """

    def __init__(
        self,
        params: ImpedanceParams,
        *,
        period: float = 1e-3,
        damp_reference_velocity: bool = False,
    ):
        super().__init__()
        self._params = params
        self._period = period
        self._error = self.DeclareVectorInputPort("force_error", 1)
        self._increment = self.DeclareVectorInputPort("damping_increment", 1)
        self._force = self.DeclareVectorInputPort("damping_force", 1)
        self._reference = self.DeclareVectorInputPort("reference_position", 1)
        self._damp_reference = damp_reference_velocity
        if damp_reference_velocity:
            self._desired = self.DeclareVectorInputPort("desired_force", 1)
        self._state = self.DeclareDiscreteState(4 if damp_reference_velocity else 2)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._UpdateImpedance
        )
        self.DeclareVectorOutputPort(
            "commanded_position",
            1,
            self._CalcCommandedPosition,
            depends_on(self, self._reference),
        )
        # e_x = x_c - x_r: the press measured against a reference that tracks the surface.
        self.DeclareVectorOutputPort("position_error", 1, self._CalcPositionError, depends_on(self))
        self.DeclareVectorOutputPort("velocity_error", 1, self._CalcVelocityError, depends_on(self))
        self.DeclareVectorOutputPort(
            "damping", 1, self._CalcDamping, depends_on(self, self._increment, self._force)
        )

    def _CalcCommandedPosition(self, context: Context, output: BasicVector) -> None:
        position_error = context.get_discrete_state_vector()[0]
        output.SetAtIndex(0, self._reference.Eval(context).item() + position_error)

    def _CalcPositionError(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state_vector()[0])

    def _CalcVelocityError(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state_vector()[1])

    def _CalcDamping(self, context: Context, output: BasicVector) -> None:
        damping = effective_damping(self._params, self._increment.Eval(context).item())
        velocity = context.get_discrete_state_vector()[1]
        force = self._force.Eval(context).item()
        equivalent = force * velocity / (velocity**2 + EQUIVALENT_DAMPING_VELOCITY**2)
        output.SetAtIndex(0, damping + equivalent)

    def _UpdateImpedance(self, context: Context, discrete_state: DiscreteValues) -> None:
        state = context.get_discrete_state_vector().value().tolist()
        position_error, velocity_error = state[0], state[1]
        drive = -self._error.Eval(context).item() - self._force.Eval(context).item()
        damping = effective_damping(self._params, self._increment.Eval(context).item())
        tail = ()
        if self._damp_reference:
            reference = self._reference.Eval(context).item()
            active = self._desired.Eval(context).item() > 0.0
            drive = reference_drive(
                drive, damping, reference, state[2], active and state[3] > 0.5, self._period
            )
            tail = (reference, float(active))
        discrete_state.set_value(
            impedance_step(
                position_error, velocity_error, drive, damping, self._params, self._period
            )
            + tail,
        )
