"""The panel's stiffness at each support point and its first modes, from the cell's plant.

``ProbePanel(cell)`` loads the cell's directives into a MultibodyPlant (the same models a run
uses) and, for the workpiece's joints: M from ``CalcMassMatrix``, K from its RevoluteSprings
(plus the flexible panel's warping coupling, which PanelWarping applies in a run); the modes
solve K φ = ω² M φ (:func:`~avic_drake.process.panel_plant.modal_frequencies`). At each
support point it pushes the panel with a known force F along the pad's direction: the static
solve K q = Jᵀ F n (J: the plant's Jacobian of the point), then the point's displacement δ by
the plant's forward kinematics at q, and the stiffness F / δ, beside the linear 1 / (J K⁻¹ Jᵀ)
(:func:`~avic_drake.process.panel_plant.support_stiffness`).

Valid forces. The static solve is the joint springs' linear law, which holds only while every
panel joint stays within its position limits (``panel_hinge`` ±0.2 rad, the flexible panel's
joints ±0.5 rad): beyond them the run's plant stops at the limit, and the forward kinematics
of an angle far past it fold back (10 kN at support_point_1 of trimming_cell gave
F/δ = -489345 N/m). The joint displacement is linear in F, so each support point has a
largest valid force, F_max = min over joints of |limit - q0| / |dq/dF|: 90 N at
trimming_cell's support_point_1 and 30 N at its softest, support_point_2 (451 N and 86 N on
trimming_cell_flexible); within them F/δ stays within 1 % of the linear stiffness. A larger
``force`` raises :class:`ProbeForceError` (exit 2) naming the point,
the joint, the angle and F_max, instead of printing a stiffness that means nothing. A force
below ``MIN_PROBE_FORCE`` (1 µN) is refused too: δ is the difference of two positions about
1 m from the origin, so it resolves no better than about 1e-16 m, and F/δ drifted from the
linear stiffness by 2e-4 at 1e-12 N, 2.5 % at 1e-15 N and divided by zero below (δ = 0);
at 1 µN it is within 1e-9.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from avic_drake.cell.config import FlexiblePanel, TrimmingCell
from avic_drake.cell.models import LoadCellModels
from avic_drake.cell.names import SUPPORT_POINTS, WORKPIECE
from avic_drake.errors import ConfigError
from avic_drake.process.flexible_panel import FlexiblePanelParams
from avic_drake.process.panel_plant import (
    modal_frequencies,
    panel_mass_and_stiffness,
    support_stiffness,
)

#: The smallest probe force [N]: its deflection (0.2 nm at trimming_cell's stiffer support)
#: is still six orders above the resolution of the kinematics (module docstring).
MIN_PROBE_FORCE = 1e-6


class ProbeForceError(ConfigError):
    """The probe force takes a panel joint past its limit, where the static solve is void,
    or is too small to deflect the panel measurably."""


def _check_within_limits(plant, workpiece, q0, dq_per_newton, force, point) -> None:
    """ProbeForceError if q0 + force · dq/dF leaves a workpiece joint's position limits."""
    largest, worst = np.inf, None
    for index in plant.GetJointIndices(workpiece):
        joint = plant.get_joint(index)
        if joint.num_positions() != 1:
            continue
        i = joint.position_start()
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        rate = dq_per_newton[i]
        if rate == 0.0:
            continue
        room = (upper if rate > 0 else lower) - q0[i]
        allowed = room / rate
        if allowed < largest:
            largest, worst = allowed, (joint.name(), lower, upper, q0[i] + force * rate)
    if worst is not None and force > largest:
        name, lower, upper, angle = worst
        raise ProbeForceError(
            f"--force {force:g} N at {point} turns {name} to {angle:.4g} rad, beyond its limit "
            f"[{lower:g}, {upper:g}] rad, where the joint-spring solve is not valid: the "
            f"largest valid force at {point} is {largest:.4g} N"
        )


@dataclasses.dataclass
class SupportProbe:
    """One support point pushed with ``force`` [N] along its normal."""

    support_point: str
    force: float
    # Displacement of the point along its normal under the force [m] (static, kinematics).
    deflection: float
    # force / deflection [N/m], and the linear 1 / (J K⁻¹ Jᵀ) [N/m].
    stiffness: float
    linear_stiffness: float


@dataclasses.dataclass
class PanelProbe:
    """The workpiece's support stiffness and first modal frequencies [Hz]."""

    workpiece: str
    degrees_of_freedom: int
    modal_frequencies: list[float]
    supports: list[SupportProbe]

    def format(self) -> str:
        lines = [
            f"{self.workpiece}: {self.degrees_of_freedom} panel DOF; modal frequencies "
            + ", ".join(f"{f:.2f}" for f in self.modal_frequencies)
            + " Hz (K φ = ω² M φ, M from the plant's mass matrix, K from its joint springs)",
            f"{'support point':<16} {'force':>7} {'deflection':>12} {'F/δ':>12} {'linear':>12}",
        ]
        for s in self.supports:
            lines.append(
                f"{s.support_point:<16} {s.force:>5.1f} N {s.deflection * 1e3:>9.3f} mm "
                f"{s.stiffness:>8.0f} N/m {s.linear_stiffness:>8.0f} N/m"
            )
        if len(self.supports) == 2:
            ratio = self.supports[0].stiffness / self.supports[1].stiffness
            lines.append(f"stiffness ratio {SUPPORT_POINTS[0]} / {SUPPORT_POINTS[1]}: {ratio:.1f}")
        return "\n".join(lines)


def ProbePanel(cell: TrimmingCell, force: float | None = None, modes: int = 3) -> PanelProbe:
    """Pushes each support point with ``force`` (default: the supervisor's hold force);
    ProbeForceError if it takes a panel joint past its limit (module docstring)."""
    field = "supervisor.hold_force" if force is None else "--force"
    force = cell.supervisor.hold_force if force is None else force
    if not force >= MIN_PROBE_FORCE:
        raise ProbeForceError(
            f"{field} {force:g} N is below the smallest probe force, {MIN_PROBE_FORCE:g} N: "
            "the panel's deflection would be lost in rounding (F/δ meaningless)"
        )
    plant = MultibodyPlant(time_step=0.0)
    LoadCellModels(plant, cell.directives)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    workpiece = plant.GetModelInstanceByName(WORKPIECE)
    params = FlexiblePanelParams()
    _, stiffness, indices = panel_mass_and_stiffness(plant, context, workpiece, params)
    frequencies = modal_frequencies(plant, context, workpiece, min(modes, len(indices)), params)
    q0 = plant.GetPositions(context)
    supports = []
    for name in SUPPORT_POINTS:
        frame = plant.GetFrameByName(name, workpiece)
        plant.SetPositions(context, q0)
        X_WS0 = frame.CalcPoseInWorld(context)
        n_W = X_WS0.rotation().matrix()[:, 2]
        jacobian = plant.CalcJacobianTranslationalVelocity(
            context,
            JacobianWrtVariable.kV,
            frame,
            np.zeros(3),
            plant.world_frame(),
            plant.world_frame(),
        )
        tau = jacobian[:, indices].T @ (force * n_W)
        v_to_q = {
            plant.get_joint(j).velocity_start(): plant.get_joint(j).position_start()
            for j in plant.GetJointIndices(workpiece)
            if plant.get_joint(j).num_velocities() == 1
        }
        q_index = [v_to_q[v] for v in indices]
        dq_per_newton = np.zeros_like(q0)
        dq_per_newton[q_index] = np.linalg.solve(stiffness, tau / force)
        _check_within_limits(plant, workpiece, q0, dq_per_newton, force, name)
        q = q0 + force * dq_per_newton
        plant.SetPositions(context, q)
        deflection = float(
            n_W @ (frame.CalcPoseInWorld(context).translation() - X_WS0.translation())
        )
        plant.SetPositions(context, q0)
        if not (np.isfinite(deflection) and deflection > 0.0):
            raise ProbeForceError(
                f"{field} {force:g} N at {name} deflects the panel by {deflection:g} m, "
                "too little to measure its stiffness: give a larger force"
            )
        supports.append(
            SupportProbe(
                support_point=name,
                force=force,
                deflection=deflection,
                stiffness=force / deflection,
                linear_stiffness=support_stiffness(plant, context, workpiece, name, params),
            )
        )
    kind = "FlexiblePanel" if isinstance(cell.workpiece, FlexiblePanel) else "RigidHingePanel"
    return PanelProbe(
        workpiece=kind,
        degrees_of_freedom=len(indices),
        modal_frequencies=[float(f) for f in frequencies],
        supports=supports,
    )
