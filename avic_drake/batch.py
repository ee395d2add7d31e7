"""The batch engine: N reduced-plant runs at once, in numpy, with the diagram's own laws.

Each run has its own controller (IC or AVIC, any parameters), stiffness and f_d
schedules, surface motion and offset, sensor lag / delay / noise and random seed; all
share the control period and the duration. Every law is the function in ``control/``
(and ``sensing``, ``plants.reduced.contact_force``) that the LeafSystems call, applied
to (N,) arrays, in the update order of the Drake diagram (``MakeReducedSimulation``):

at t_k, from the state x_k: x_c = x_r + e_x -> f_e -> sensor (delay, lag, noise w_k)
-> e_f, ec_f -> fuzzy Δb, mode (Eq. 21) -> PI u -> damping; these are logged (the log
sample k); then every state advances at once to x_{k+1} (impedance ZOH step, estimator,
switch, PI integral, sensor lag and delay line). A scheduled AVIC (``schedule: true``, the
robust default) adds, as ``MakeForceController`` does: the stiffness/noise estimator
(``advance_packed``, runs grouped by their estimator parameters, whose histories differ in
length) first in the tick, then the scheduled switch band, fuzzy damping and PI gains of
``gain_schedule``.

Noise: run i draws w_k = ``standard_normal_samples(context_noise_key(seed_i), ...)[k]``,
the same samples the diagram's sensor draws when seeded with ``SetRandomContext
(RandomGenerator(seed_i))`` (see ``avic_drake.sensing``). tests/test_batch.py checks the
two agree within 1e-9 N, with noise and delay.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from avic_drake.batch_inputs import (
    BatchError,
    BatchResult,
    BatchRun,
    check_batch_controller,
    noise_key,
    schedule_table,
    stack_values,
    surface_table,
)
from avic_drake.control.config import AdaptiveVariableImpedance
from avic_drake.control.estimator_state import (
    advance_packed,
    initial_packed,
    packed_identified,
)
from avic_drake.control.force_error import force_error_rate, rate_filter_coefficient
from avic_drake.control.fuzzy import FuzzyDampingInference, weighted_average_inference
from avic_drake.control.gain_schedule import (
    RobustDefaults,
    identified_pi,
    scheduled_fuzzy_damping,
    scheduled_pi,
    settled_samples,
    switch_band,
    switch_thresholds,
)
from avic_drake.control.impedance import ImpedanceParams, effective_damping, impedance_step
from avic_drake.control.pi import (
    PiParams,
    advance_force_integral,
    clamp_integral,
    entry_integral,
    pi_damping_force,
    scheduled_entry_integral,
    velocity_saturated,
)
from avic_drake.control.switching import (
    Mode,
    backoff_dwell,
    chatter_exits,
    dwell_step,
    identified_switch,
)
from avic_drake.plants.reduced import contact_force
from avic_drake.recording import LOG_COLUMNS
from avic_drake.sensing import (
    delay_steps,
    lag_coefficient,
    lag_step,
    standard_normal_samples,
)
from avic_drake.systems.impedance import EQUIVALENT_DAMPING_VELOCITY

__all__ = ["simulate_batch"]


def simulate_batch(
    runs: Sequence[BatchRun],
    *,
    duration: float,
    period: float | None = None,
    columns: Sequence[str] = LOG_COLUMNS[1:],
) -> BatchResult:
    """Simulates every run of ``runs`` for ``duration`` [s] at the control ``period`` [s]
    (default: the runs' common ``environment.control_period``; BatchError if they differ).

    Returns the log of each run, equal (within 1e-9 N) to the Drake diagram's: ``time`` and
    the ``columns`` asked for (default: all of LOG_COLUMNS; each is 8 (n + 1) N bytes, so
    a sweep that only needs metrics can ask for ``("desired_force", "measured_force")``).
    """
    import time as _time

    if not runs:
        raise BatchError("runs: at least one run is needed")
    unknown = [name for name in columns if name not in LOG_COLUMNS[1:]]
    if unknown:
        raise BatchError(f"columns: unknown {unknown}; choose from {list(LOG_COLUMNS[1:])}")
    if not (np.isfinite(duration) and duration > 0):
        raise BatchError(f"duration must be > 0 [s], got {duration}")
    for i, run in enumerate(runs):
        check_batch_controller(run.controller, f"runs[{i}].controller")
        try:
            run.controller.validate()
            run.environment.validate(f"runs[{i}].environment")
            run.sensor.validate(f"runs[{i}].sensor")
        except ValueError as e:
            raise BatchError(f"runs[{i}]: {e}") from None
    periods = sorted({r.environment.control_period for r in runs})
    if period is None:
        if len(periods) > 1:
            raise BatchError(
                f"runs: environment.control_period differs between runs ({periods}); "
                "a batch shares one period"
            )
        period = periods[0]
    if not (0 < period <= 0.01):
        raise BatchError(f"period must be in (0, 0.01] s, got {period}")

    start = _time.perf_counter()
    n_runs = len(runs)
    steps = int(round(duration / period))
    times = np.arange(steps + 1) * period
    f_d = schedule_table([r.environment.desired_force for r in runs], times)
    k_e = schedule_table([r.environment.stiffness for r in runs], times)
    x_e, x_r = surface_table([r.environment for r in runs], times)

    # --- controller parameters as (N,) arrays -------------------------------------------
    controllers = [r.controller for r in runs]
    adaptive = np.array([isinstance(c, AdaptiveVariableImpedance) for c in controllers])
    any_adaptive = bool(adaptive.any())
    defaults = AdaptiveVariableImpedance()
    avic = [c if isinstance(c, AdaptiveVariableImpedance) else defaults for c in controllers]
    laws = [
        c.law_impedance() if isinstance(c, AdaptiveVariableImpedance) else c.impedance
        for c in controllers
    ]
    impedance = ImpedanceParams(
        mass=stack_values([imp.mass for imp in laws]),
        damping=stack_values([imp.damping for imp in laws]),
        damping_floor=stack_values([imp.damping_floor for imp in laws]),
        max_velocity=stack_values([imp.max_velocity for imp in laws]),
    )
    pi = PiParams(
        kp=stack_values([c.pi.kp for c in avic]),
        ki=stack_values([c.pi.ki for c in avic]),
        integral_limit=stack_values([c.pi.integral_limit for c in avic]),
        integral_on_entry=np.array([c.pi.integral_on_entry for c in avic]),
    )
    threshold = stack_values([c.switch.threshold for c in avic])
    hysteresis = stack_values([c.switch.hysteresis for c in avic])
    min_dwell = stack_values([c.switch.min_dwell for c in avic])
    # Scheduled (robust) AVIC: its rules, dead time and estimator groups.
    scheduled = adaptive & np.array([c.schedule for c in avic])
    any_scheduled = bool(scheduled.any())
    robust = RobustDefaults(
        **{
            f.name: stack_values([getattr(c.robust, f.name) for c in avic])
            for f in dataclasses.fields(RobustDefaults)
        }
    )
    dead_time = stack_values(
        [
            c.dead_time(period, r.sensor.delay, r.sensor.lag_time_constant)
            for c, r in zip(avic, runs, strict=True)
        ]
    )
    estimator_groups: dict[tuple, list[int]] = {}
    estimator_params = {}
    for i in np.flatnonzero(scheduled):
        params = avic[i].resolved_estimator(
            period, runs[i].sensor.delay, runs[i].sensor.lag_time_constant
        )
        key = repr(dataclasses.astuple(params))
        estimator_groups.setdefault(key, []).append(int(i))
        estimator_params[key] = params
    estimators = [
        (np.asarray(idx), estimator_params[key], initial_packed(estimator_params[key], (len(idx),)))
        for key, idx in estimator_groups.items()
    ]
    stiffness_hat = np.ones(n_runs)
    noise_hat = np.zeros(n_runs)
    rate_alpha = stack_values(
        [rate_filter_coefficient(period, c.rate_filter_time_constant) for c in avic]
    )
    # Fuzzy: one inference object per distinct parameter set; their flat rule tables are
    # concatenated and each run indexes its own by a row offset (a multiple of 49).
    inferences: dict[tuple, int] = {}
    objects: list[FuzzyDampingInference] = []
    which = np.zeros(n_runs, dtype=np.intp)
    for i, c in enumerate(avic):
        key = dataclasses.astuple(c.fuzzy)
        if key not in inferences:
            inferences[key] = len(objects)
            objects.append(FuzzyDampingInference(c.fuzzy))
        which[i] = inferences[key]
    rules = np.concatenate([o.rules_flat for o in objects])
    row_offset = which * 49
    fuzzy_k_e = stack_values([objects[w].K_e for w in which])
    fuzzy_k_ec = stack_values([objects[w].K_ec for w in which])
    fuzzy_k_b = stack_values([objects[w].K_b for w in which])
    centroid = [
        i
        for i in range(n_runs)
        if adaptive[i] and objects[which[i]].params.defuzzification == "centroid"
    ]

    def normalised(big_e, big_c):  # the rule table's Δb*, each run its own table
        return weighted_average_inference(big_e, big_c, rules, row_offset)

    # --- sensor ----------------------------------------------------------------------------
    delays = np.array([delay_steps(r.sensor.delay, period) for r in runs], dtype=np.intp)
    lag_alpha = stack_values([lag_coefficient(period, r.sensor.lag_time_constant) for r in runs])
    stateful = (delays > 0) | (lag_alpha != 1.0)
    delayed_runs = np.flatnonzero(delays > 0)
    noise_std = stack_values([r.sensor.noise_std for r in runs])
    noisy = noise_std > 0
    noise = np.zeros((steps + 1, n_runs))
    for i in np.flatnonzero(noisy):
        noise[:, i] = standard_normal_samples(noise_key(runs[i].random_seed), steps + 1)[
            : steps + 1
        ]
    true_history = np.zeros((steps + 1, n_runs))

    # --- state x_0 ---------------------------------------------------------------------------
    position_error = x_e[0] - x_r[0]  # at rest, touching the surface (SetInitialConditions)
    velocity_error = np.zeros(n_runs)
    previous_error = np.zeros(n_runs)
    previous_rate = np.zeros(n_runs)
    has_sample = np.zeros(n_runs, dtype=bool)
    previous_mode = np.full(n_runs, float(Mode.FUZZY))
    held = np.zeros(n_runs)
    exits = np.zeros(n_runs)
    integral = np.zeros(n_runs)
    settled = np.zeros(n_runs)  # the scheduled PI law's samples in band
    identified = np.zeros(n_runs, dtype=bool)
    was_active = np.zeros(n_runs, dtype=bool)
    lag_state = np.zeros(n_runs)
    zeros = np.zeros(n_runs)
    constant_mode = np.full(n_runs, float(Mode.CONSTANT))

    recorded = [name for name in LOG_COLUMNS[1:] if name in columns]
    log = {name: np.empty((steps + 1, n_runs)) for name in recorded}
    pi_mode, fuzzy_mode, constant = Mode.PI, Mode.FUZZY, Mode.CONSTANT  # bound once
    v0_squared = EQUIVALENT_DAMPING_VELOCITY**2
    for k in range(steps + 1):
        # Outputs at t_k from x_k (the log sample k).
        commanded = x_r[k] + position_error
        true_force = contact_force(k_e[k], commanded, x_e[k])
        true_history[k] = true_force
        delayed = true_force
        if delayed_runs.size:
            delayed = true_force.copy()
            back = k - delays[delayed_runs]
            delayed[delayed_runs] = np.where(
                back >= 0, true_history[np.maximum(back, 0), delayed_runs], 0.0
            )
        lagged = np.where(stateful, lag_step(lag_state, delayed, lag_alpha), true_force)
        measured = np.where(noisy, lagged + noise_std * noise[k], lagged)
        error = measured - f_d[k]
        if any_adaptive:
            rate = force_error_rate(
                error, previous_error, previous_rate, has_sample, rate_alpha, period
            )
            fuzzy = fuzzy_k_b * weighted_average_inference(
                fuzzy_k_e * error, fuzzy_k_ec * rate, rules, row_offset
            )
            band, band_h = threshold, hysteresis
            pi_increment = zeros
            if any_scheduled:
                packed_next = []
                # x_r is x̂_e(t) + δx_e on the reduced plant: the estimator measures the press
                # on e_x = x_c - x_r, as MakeForceController(reference_tracks_surface=True).
                for idx, params, packed in estimators:
                    new, k_hat, sigma_hat = advance_packed(
                        params, packed, measured[idx], position_error[idx]
                    )
                    packed_next.append(new)
                    stiffness_hat[idx] = k_hat
                    noise_hat[idx] = sigma_hat
                    identified[idx] = packed_identified(params, new, sigma_hat)
                eps, h = switch_band(robust, desired_force=f_d[k], noise_std=noise_hat)
                settled_now = settled_samples(
                    settled, force_error=error, threshold=eps, hysteresis=h
                )
                fast = identified & (np.abs(error) > eps)
                entry, exit_h = switch_thresholds(eps, h)
                band = np.where(scheduled, entry, threshold)
                band_h = np.where(scheduled, exit_h, hysteresis)
                schedule_args = dict(
                    mass=impedance.mass,
                    damping=impedance.damping,
                    stiffness=stiffness_hat,
                    dead_time=dead_time,
                )
                fuzzy_total = scheduled_fuzzy_damping(
                    robust,
                    normalised,
                    error=error,
                    rate=rate,
                    desired_force=f_d[k],
                    **schedule_args,
                )
                fuzzy = np.where(scheduled, fuzzy_total - impedance.damping, fuzzy)
                gain_args = dict(
                    period=period, desired_force=f_d[k], noise_std=noise_hat, **schedule_args
                )
                b_pi, kp_s, ki_s = scheduled_pi(robust, **gain_args)
                if identified.any():
                    _, kp_i, ki_i = identified_pi(
                        robust, fast=fast, settled=settled_now, **gain_args
                    )
                    kp_s = np.where(identified, kp_i, kp_s)
                    ki_s = np.where(identified, ki_i, ki_s)
                pi_increment = np.where(scheduled, b_pi - impedance.damping, 0.0)
            for i in centroid:
                if scheduled[i]:
                    c = avic[i]
                    total = scheduled_fuzzy_damping(
                        c.robust,
                        objects[which[i]].normalised,
                        error=float(error[i]),
                        rate=float(rate[i]),
                        mass=c.impedance.mass,
                        damping=c.impedance.damping,
                        stiffness=float(stiffness_hat[i]),
                        dead_time=float(dead_time[i]),
                        desired_force=float(f_d[k][i]),
                    )
                    fuzzy[i] = float(total) - c.impedance.damping
                else:
                    fuzzy[i] = objects[which[i]](float(error[i]), float(rate[i]))
            dwell = backoff_dwell(min_dwell, previous_mode, exits)
            if any_scheduled:
                band, dwell = identified_switch(band, dwell, identified, previous_mode, min_dwell)
            step_mode, step_held = dwell_step(band, band_h, dwell, error, previous_mode, held)
            mode = np.where(adaptive, step_mode, constant)
            in_pi = mode == pi_mode
            increment = np.where(mode == fuzzy_mode, fuzzy, np.where(in_pi, pi_increment, 0.0))
            active = in_pi & (f_d[k] > 0)
            handover = (
                effective_damping(impedance, fuzzy) - impedance.damping - pi_increment
            ) * velocity_error
            entry = entry_integral(pi, integral, error, handover)
            if any_scheduled:
                entry = np.where(
                    scheduled,
                    scheduled_entry_integral(pi, integral, kp_s, error, handover),
                    entry,
                )
            integral_now = np.where(was_active, integral, entry)
            if any_scheduled:
                # The identified mode is P only, J = 0 (gain_schedule doc).
                integral_now = np.where(identified, 0.0, integral_now)
            force = pi_damping_force(pi, error, integral_now)
            if any_scheduled:
                force = np.where(scheduled, kp_s * error + integral_now, force)
            damping_force = np.where(active, force, 0.0)
            mode = mode.astype(float)
        else:
            increment = damping_force = zeros
            mode = constant_mode
        damping = effective_damping(impedance, increment)
        equivalent = damping_force * velocity_error / (velocity_error**2 + v0_squared)
        signals = {
            "desired_force": f_d[k],
            "measured_force": measured,
            "contact_force": true_force,
            "damping": damping + equivalent,
            "damping_force": damping_force,
            "mode": mode,
            "commanded_position": commanded,
            "surface_position": x_e[k],
        }
        for name in recorded:
            log[name][k] = signals[name]
        if k == steps:
            break
        # Every state advances at once to x_{k+1}.
        velocity_now = velocity_error
        position_error, velocity_error = impedance_step(
            position_error, velocity_error, -error - damping_force, damping, impedance, period
        )
        lag_state = lagged
        if any_adaptive:
            previous_error = error
            previous_rate = rate
            has_sample = np.ones(n_runs, dtype=bool)
            exits = np.where(
                adaptive, chatter_exits(min_dwell, previous_mode, step_mode, held, exits), exits
            )
            previous_mode = np.where(adaptive, step_mode, previous_mode)
            held = step_held
            advanced = clamp_integral(pi, integral_now + error * period)
            if any_scheduled:
                advanced = np.where(
                    scheduled,
                    advance_force_integral(
                        pi,
                        integral_now,
                        ki_s,
                        error,
                        period,
                        saturated=velocity_saturated(velocity_now, error, impedance.max_velocity),
                    ),
                    advanced,
                )
                settled = settled_now
                estimators = [
                    (idx, params, new)
                    for (idx, params, _), new in zip(estimators, packed_next, strict=True)
                ]
            integral = np.where(active, advanced, integral)
            was_active = active
    result = {"time": times}
    result.update({name: log[name].T for name in recorded})
    return BatchResult(
        runs=list(runs),
        columns=result,
        duration=float(steps * period),
        wall_time=_time.perf_counter() - start,
    )
