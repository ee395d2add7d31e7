"""Force-sensor model: 1 kHz sampling, first-order lag, transport delay, Gaussian noise."""

import dataclasses

from pydrake.common import RandomDistribution
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
    System,
)
from pydrake.systems.primitives import ConstantVectorSource, RandomSource

from avic_drake.bounds import FORCE_WHY, MAX_FORCE
from avic_drake.control.errors import ControllerConfigError
from avic_drake.sensing import (
    NOISE_SEED_INTERVAL,
    delay_steps,
    lag_coefficient,
    lag_step,
    noise_key,
    standard_normal_samples,
)
from avic_drake.systems._ports import depends_on
from avic_drake.validation import Rule, check_fields


@dataclasses.dataclass(kw_only=True)
class SensorParams:
    """Force sensor model; the defaults are the ideal sensor the paper assumes."""

    # First-order lag time constant [s]; 0 = none.
    lag_time_constant: float = 0.0
    # Transport delay [s], rounded to whole control periods; 0 = none.
    delay: float = 0.0
    # Standard deviation of additive white Gaussian noise [N]; 0 = none; <= MAX_FORCE.
    noise_std: float = 0.0

    def validate(self, prefix: str = "sensor") -> None:
        """Raise ControllerConfigError naming the first field that breaks its rule."""
        check_fields(
            self,
            prefix,
            {
                "lag_time_constant": Rule(lo=0.0, unit="s"),
                "delay": Rule(lo=0.0, unit="s"),
                "noise_std": Rule(lo=0.0, hi=MAX_FORCE, unit="N", why=FORCE_WHY),
            },
            error=ControllerConfigError,
        )

    @property
    def has_noise(self) -> bool:
        return self.noise_std > 0


class ForceSensorModel(LeafSystem):
    """y_k = lag(f_{k-n}) + σ w_k, with n = round(delay / period) and w_k ~ N(0, 1).

    .. pydrake_system::
        name: ForceSensorModel
        input_ports:
        - true_force
        - standard_normal
        output_ports:
        - measured_force

    State: [lag output, delay line (n samples, oldest first)]. With the default
    (ideal) parameters the output equals the input and the system has no state and no
    update event. ``standard_normal`` is fed by :func:`MakeSensorNoiseSource`: counter-based
    numpy noise keyed by the context's random seed (see ``avic_drake.sensing``).
    The math is ``avic_drake.sensing`` (shared with the batch engine).
    """

    def __init__(self, params: SensorParams, *, period: float = 1e-3):
        super().__init__()
        self._params = params
        self._delay_steps = delay_steps(params.delay, period)
        self._alpha = lag_coefficient(period, params.lag_time_constant)
        self._noise_std = float(params.noise_std)
        self._stateful = self._delay_steps > 0 or self._alpha != 1.0
        self._input = self.DeclareVectorInputPort("true_force", 1)
        self._noise = self.DeclareVectorInputPort("standard_normal", 1)
        if self._stateful:
            self._state = self.DeclareDiscreteState(1 + self._delay_steps)
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=period, offset_sec=0.0, update=self._UpdateSample
            )
        self.DeclareVectorOutputPort(
            "measured_force",
            1,
            self._CalcMeasuredForce,
            depends_on(self, self._input, self._noise, state=self._stateful),
        )

    def _lagged(self, context: Context) -> float:
        if not self._stateful:
            return self._input.Eval(context).item()
        state = context.get_discrete_state_vector().value()
        delayed = state[1] if self._delay_steps else self._input.Eval(context).item()
        return lag_step(state[0], delayed, self._alpha)

    def _CalcMeasuredForce(self, context: Context, output: BasicVector) -> None:
        value = self._lagged(context)
        if self._noise_std > 0:
            value = value + self._noise_std * self._noise.Eval(context).item()
        output.SetAtIndex(0, value)

    def _UpdateSample(self, context: Context, discrete_state: DiscreteValues) -> None:
        state = context.get_discrete_state_vector().value()
        new = discrete_state.get_mutable_vector().get_mutable_value()
        if self._delay_steps:
            new[0] = lag_step(state[0], state[1], self._alpha)
            new[1:-1] = state[2:]
            new[-1] = self._input.Eval(context).item()
        else:
            new[0] = lag_step(state[0], self._input.Eval(context).item(), self._alpha)


class CountedStandardNormal(LeafSystem):
    """w_k = the k-th draw of the numpy Philox stream ``noise_key(seed_sample)``, k = t / T.

    .. pydrake_system::
        name: CountedStandardNormal
        input_ports:
        - seed_sample
        output_ports:
        - standard_normal

    ``seed_sample`` (u in [0, 1), from a seeded Drake RandomSource) is latched into the
    state at initialisation, so later re-sampling of the source does not change the stream.
    """

    def __init__(self, *, period: float = 1e-3):
        super().__init__()
        self._period = period
        self._seed = self.DeclareVectorInputPort("seed_sample", 1)
        self._state = self.DeclareDiscreteState(2)  # [seed sample, latched]
        self.DeclareInitializationDiscreteUpdateEvent(self._Latch)
        self._key = None
        self._samples = standard_normal_samples(0, 1)
        self.DeclareVectorOutputPort(
            "standard_normal",
            1,
            self._CalcSample,
            {self.time_ticket(), self.xd_ticket(), self.input_port_ticket(self._seed.get_index())},
        )

    def _Latch(self, context: Context, discrete_state: DiscreteValues) -> None:
        discrete_state.set_value([self._seed.Eval(context).item(), 1.0])

    def _CalcSample(self, context: Context, output: BasicVector) -> None:
        seed, latched = context.get_discrete_state_vector().value().tolist()
        key = noise_key(seed if latched else self._seed.Eval(context).item())
        index = int(round(context.get_time() / self._period))
        if key != self._key:
            self._key = key
            self._samples = standard_normal_samples(key, index + 1)
        elif index >= len(self._samples):  # grow geometrically: O(n) draws in all
            self._samples = standard_normal_samples(key, max(index + 1, 2 * len(self._samples)))
        output.SetAtIndex(0, self._samples[index])


def MakeSensorNoiseSource(params: SensorParams, *, period: float) -> System:
    """The ``standard_normal`` source of a ForceSensorModel: zero without noise, else a
    Diagram (RandomSource for the seed -> CountedStandardNormal) seeded by the context."""
    if not params.has_noise:
        return ConstantVectorSource([0.0])
    builder = DiagramBuilder()
    seed = builder.AddNamedSystem(
        "seed", RandomSource(RandomDistribution.kUniform, 1, NOISE_SEED_INTERVAL)
    )
    counted = builder.AddNamedSystem("samples", CountedStandardNormal(period=period))
    builder.Connect(seed.get_output_port(), counted.GetInputPort("seed_sample"))
    builder.ExportOutput(counted.GetOutputPort("standard_normal"), "standard_normal")
    diagram: Diagram = builder.Build()
    return diagram


def AddForceSensor(
    builder: DiagramBuilder, params: SensorParams, *, period: float, prefix: str = ""
) -> ForceSensorModel:
    """Adds the sensor model and its noise source (seeded by the context, or zero).

    They are named ``{prefix}force_sensor`` and ``{prefix}sensor_noise``.
    """
    sensor = builder.AddNamedSystem(
        f"{prefix}force_sensor", ForceSensorModel(params, period=period)
    )
    noise = builder.AddNamedSystem(
        f"{prefix}sensor_noise", MakeSensorNoiseSource(params, period=period)
    )
    builder.Connect(noise.get_output_port(), sensor.GetInputPort("standard_normal"))
    return sensor
