"""Controller configurations: the IC baseline and AVIC, a tagged union in scenarios.

In YAML they are written ``!ConstantImpedance {...}`` and
``!AdaptiveVariableImpedance {...}``.
"""

import dataclasses
import sys

from avic_drake.bounds import MAX_DELAY_SAMPLES
from avic_drake.control.duan import DuanAdaptiveImpedance
from avic_drake.control.errors import ControllerConfigError
from avic_drake.control.fuzzy import FuzzyConfigError, FuzzyParams
from avic_drake.control.gain_schedule import RobustDefaults, ScheduleContext, loop_dead_time
from avic_drake.control.impedance import ImpedanceParams
from avic_drake.control.jung import JungAdaptiveReference
from avic_drake.control.pi import PiParams
from avic_drake.control.ripple_filter import MAX_WINDOW, group_delay
from avic_drake.control.seraji import SerajiIndirectAdaptive
from avic_drake.control.stability import check_pi_stability
from avic_drake.control.stiffness_estimator import StiffnessEstimatorParams
from avic_drake.control.switching import SwitchParams
from avic_drake.validation import Rule, check_fields, check_file_name
from avic_drake.yaml_strict import require_tag


@dataclasses.dataclass(kw_only=True)
class ConstantImpedance:
    """IC: constant impedance control, Eq. 9 (Δb = 0)."""

    # Name in logs, plots and file names (e.g. "IC").
    name: str = "IC"
    # Target impedance m_d, b_d (k_d = 0).
    impedance: ImpedanceParams = dataclasses.field(default_factory=ImpedanceParams)

    def validate(self) -> None:
        """Raise ControllerConfigError naming the first bad field."""
        check_file_name(self.name, "controller name", error=ControllerConfigError)
        self.impedance.validate(f"{self.name}.impedance")


#: The impedance law's own floor when the schedule floors the damping itself (any b > 0).
SCHEDULED_IMPEDANCE_FLOOR = sys.float_info.min


@dataclasses.dataclass(kw_only=True)
class AdaptiveVariableImpedance:
    """AVIC: Eq. 12 with Δb from the Fuzzy-PI compound controller (Eqs. 13-21).

    ``schedule: true`` (the default) is the robust design of issue 11
    (``docs/robust_avic.md``, ``control/gain_schedule.py``): the damping both modes run
    around, the fuzzy ranges X_e, X_ec, Y_b, the damping floor and ceiling, the PI gains
    k_p, k_i and the switch band ε, h are computed every sample from the online estimates
    k̂_e, σ̂ (``StiffnessNoiseEstimator``), f_d and b_d by the rules in ``robust``; the
    absolute fields ``impedance.damping_floor``, ``fuzzy.error_range / rate_range /
    output_range``, ``pi.kp / ki`` and ``switch.threshold / hysteresis`` are then unused.
    ``schedule: false`` is the paper's law with those absolute fields (the paper scenarios
    spell them out). ``force_filter_window`` > 1 puts a moving average on the force every
    part of AVIC reads (``control/ripple_filter.py``; the cell's tooth-passing ripple), in
    either mode; its group delay is part of :meth:`dead_time`.
    """

    # Name in logs, plots and file names (e.g. "AVIC").
    name: str = "AVIC"
    # Target impedance m_d, b_d (k_d = 0) and the damping floor (floor unused when scheduled).
    impedance: ImpedanceParams = dataclasses.field(default_factory=ImpedanceParams)
    # Fuzzy branch (Sect. 4.1); the ranges are unused when scheduled (relative ones instead).
    fuzzy: FuzzyParams = dataclasses.field(default_factory=FuzzyParams)
    # PI branch (Eq. 20); kp, ki unused when scheduled.
    pi: PiParams = dataclasses.field(default_factory=PiParams)
    # Switch (Eq. 21); threshold, hysteresis unused when scheduled (min_dwell always used).
    switch: SwitchParams = dataclasses.field(default_factory=SwitchParams)
    # Time constant of the first-order filter on ec_f [s]; 0 = raw backward difference.
    rate_filter_time_constant: float = 0.0
    # Moving average over this many samples on the measured force every part of AVIC acts
    # on (control/ripple_filter.py): zeros at the multiples of 1 / (W T), 20 at 1 kHz
    # removes every tooth-passing frequency that is a multiple of 50 Hz; its group delay
    # (W - 1) T / 2 joins the loop dead time. Integer in [0, MAX_WINDOW = 50] (the sampled
    # check's cost grows with W³: ``ripple_filter.MAX_WINDOW``); 1 = none (the paper);
    # 0 = automatic, the window of the cell's tooth-passing frequency
    # (``ripple_filter.tooth_window``), resolved by a TrimmingCell with milling on and
    # refused elsewhere.
    force_filter_window: int = 1
    # true: while f_d > 0 the target damping acts on the commanded velocity ẋ_c = ẋ_r + ė
    # (m ë + b (ė + ẋ_r) = -e_f - u), so a reference that keeps moving after contact (the
    # cell's approach on to x̂_e) is no ramp for the k_d = 0 force loop to absorb (a force
    # offset b ẋ_r). false: Eq. 12, ė alone. Not for a reference that follows a known
    # surface: there the damping belongs to ė (README "The reference that moves on").
    damp_reference_velocity: bool = False
    # true: the scheduled robust design (class docstring); false: the paper's absolute law.
    schedule: bool = True
    # Relative rules of the scheduled design (used only when schedule is true).
    robust: RobustDefaults = dataclasses.field(default_factory=RobustDefaults)
    # Online estimator of k̂_e and σ̂ (its outputs are read only when schedule is true).
    estimator: StiffnessEstimatorParams = dataclasses.field(
        default_factory=StiffnessEstimatorParams
    )

    def law_impedance(self) -> ImpedanceParams:
        """The ImpedanceParams the impedance law runs with: the configured ones, or, when
        scheduled, with the floor left to the schedule (which floors b itself)."""
        if not self.schedule:
            return self.impedance
        return dataclasses.replace(self.impedance, damping_floor=SCHEDULED_IMPEDANCE_FLOOR)

    def dead_time(self, period: float, delay: float = 0.0, lag_time_constant: float = 0.0) -> float:
        """Loop dead time T_d the schedule uses [s]: ``gain_schedule.loop_dead_time`` plus
        the force filter's group delay (W - 1) T / 2 and ``robust.position_lag``."""
        filter_delay = group_delay(self.force_filter_window, period)
        lag = lag_time_constant + self.robust.position_lag
        return loop_dead_time(period, delay, lag) + filter_delay

    def schedule_context(
        self, period: float, delay: float = 0.0, lag_time_constant: float = 0.0
    ) -> ScheduleContext | None:
        """What the scheduled laws need (None when ``schedule`` is false)."""
        if not self.schedule:
            return None
        return ScheduleContext(
            rules=self.robust,
            mass=self.impedance.mass,
            damping=self.impedance.damping,
            dead_time=self.dead_time(period, delay, lag_time_constant),
            period=period,
        )

    def resolved_estimator(
        self, period: float, delay: float = 0.0, lag_time_constant: float = 0.0
    ) -> StiffnessEstimatorParams:
        """``estimator`` with the sensor's delay and lag, the force filter's group delay and
        ``robust.position_lag`` added to its latency [samples], and the lags (τ_lag +
        ``robust.position_lag``) / T to its ``lag_samples``."""
        lag = lag_time_constant + self.robust.position_lag
        extra = int(round(delay / period)) + int(round(lag / period))
        extra += int(round(group_delay(self.force_filter_window, period) / period))
        return dataclasses.replace(
            self.estimator,
            latency=int(self.estimator.latency) + extra,
            lag_samples=float(self.estimator.lag_samples) + lag / period,
        )

    def check_resolved_estimator(
        self, period: float, delay: float = 0.0, lag_time_constant: float = 0.0
    ) -> None:
        """ControllerConfigError when :meth:`resolved_estimator`'s latency leaves the
        estimator's position history bound (``bounds.MAX_DELAY_SAMPLES``): a sensor lag of
        many samples adds to it at build time, where it used to fail naming only
        ``estimator.latency``, a field the scenario had not set, after ``check`` passed."""
        if not self.schedule:
            return  # the paper's law builds no estimator
        resolved = self.resolved_estimator(period, delay, lag_time_constant)
        if resolved.latency <= MAX_DELAY_SAMPLES:
            return
        raise ControllerConfigError(
            f"{self.name}: its estimator's latency is {resolved.latency} samples at "
            f"control_period = {period:g} s (estimator.latency {self.estimator.latency} plus "
            f"round(delay / T) + round((lag + robust.position_lag) / T) of the sensor's delay "
            f"{delay:g} s and lag {lag_time_constant:g} s, and the force filter's group "
            f"delay); its position history holds at most {MAX_DELAY_SAMPLES} samples: lower "
            "sensor.lag_time_constant or sensor.delay, or raise control_period"
        )

    def validate(self) -> None:
        """Raise ControllerConfigError naming the first bad field or Routh condition."""
        check_file_name(self.name, "controller name", error=ControllerConfigError)
        self.impedance.validate(f"{self.name}.impedance")
        try:
            self.fuzzy.validate()
        except FuzzyConfigError as e:
            raise ControllerConfigError(f"{self.name}: {e}") from None
        self.pi.validate(f"{self.name}.pi")
        self.switch.validate(f"{self.name}.switch")
        check_fields(
            self,
            self.name,
            {"rate_filter_time_constant": Rule(lo=0.0, unit="s")},
            error=ControllerConfigError,
        )
        window = self.force_filter_window
        if isinstance(window, bool) or not isinstance(window, int) or not 0 <= window <= MAX_WINDOW:
            raise ControllerConfigError(
                f"{self.name}.force_filter_window must be an integer in [0, {MAX_WINDOW}] "
                "[samples] (0 = automatic, in a milling cell; the sampled check at load "
                f"grows with the window's cube), got {window!r}"
            )
        if not isinstance(self.damp_reference_velocity, bool):
            raise ControllerConfigError(
                f"{self.name}.damp_reference_velocity must be true or false, "
                f"got {self.damp_reference_velocity!r}"
            )
        if not isinstance(self.schedule, bool):
            raise ControllerConfigError(
                f"{self.name}.schedule must be true or false, got {self.schedule!r}"
            )
        self.robust.validate(f"{self.name}.robust")
        self.estimator.validate(f"{self.name}.estimator")
        if not self.schedule:
            check_pi_stability(self.impedance, self.pi, prefix=self.name)


ControllerConfig = (
    ConstantImpedance
    | AdaptiveVariableImpedance
    | DuanAdaptiveImpedance
    | JungAdaptiveReference
    | SerajiIndirectAdaptive
)
# A controller in a document names its kind (`- !AdaptiveVariableImpedance {...}`).
require_tag(ControllerConfig)
