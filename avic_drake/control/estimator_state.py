"""The stiffness/noise estimator's state as one flat float vector: a LeafSystem's discrete
state (one run) or a row of the batch engine's (N, packed_size) array, and the step that
advances it (:func:`advance_packed`, one code path for floats and arrays). Layout: the
scalar fields of :class:`~avic_drake.control.stiffness_estimator.StiffnessEstimatorState`
(``SCALAR_FIELDS``), the primed flag, n + 2 commanded positions, 3 measured forces.
"""

from __future__ import annotations

from numbers import Real

import numpy as np

from avic_drake.control._array import sqrt, where
from avic_drake.control.stiffness_estimator import (
    PRIMED,
    SCALAR_FIELDS,
    StiffnessEstimatorParams,
    StiffnessEstimatorState,
    identified,
    level_bounded,
    level_noise,
    noise_factor,
    step_columns,
    unpack_state,
)

__all__ = [
    "advance_packed",
    "initial_packed",
    "pack_state",
    "packed_identified",
    "packed_size",
    "unpack_state",
]


def packed_size(params: StiffnessEstimatorParams) -> int:
    """Length of the packed state: the scalars, the primed flag, n + 2 positions, 3 forces."""
    return PRIMED + 1 + int(params.latency) + 2 + 3


def pack_state(state: StiffnessEstimatorState, primed=1.0) -> np.ndarray:
    """The state as float vectors (shape (..., packed_size)), e.g. a LeafSystem's discrete state."""
    scalars = [np.asarray(getattr(state, name), float) for name in SCALAR_FIELDS]
    flag = np.broadcast_to(np.asarray(primed, float), scalars[0].shape)
    return np.concatenate(
        [np.stack([*scalars, flag], axis=-1), state.positions, state.forces], axis=-1
    )


def initial_packed(params: StiffnessEstimatorParams, shape: tuple[int, ...] = ()) -> np.ndarray:
    """The packed state before the first sample (not primed: histories not yet filled)."""
    return pack_state(StiffnessEstimatorState.initial(params, shape), primed=0.0)


def advance_packed(
    params: StiffnessEstimatorParams, vector, measured_force, commanded_position
) -> tuple:
    """(new packed state, k̂_e, σ̂) after one sample, from a packed state.

    On the first sample (primed flag 0) the position history is filled with x_c and the
    force history with 0 (the run starts touching the surface at rest), as
    :meth:`StiffnessEstimatorState.initial` does; then :func:`estimator_step`. Either one
    run, ``vector`` a sequence of floats (e.g. a LeafSystem's discrete state) with float
    inputs, which returns a list and floats at plain-Python speed; or (N,) arrays with
    ``vector`` of shape (N, packed_size) (the batch engine). One code path serves both.
    """
    batch = isinstance(vector, np.ndarray) and vector.ndim > 1
    if batch:
        v = np.asarray(vector, float)
        y = np.asarray(measured_force, float)
        x = np.asarray(commanded_position, float)
        columns = [v[..., i] for i in range(v.shape[-1])]
    else:
        columns = [float(c) for c in vector]
        y, x = float(measured_force), float(commanded_position)
    primed = columns[PRIMED] > 0.5
    if not (bool(np.all(primed)) if batch else primed):
        fresh = _fresh(params, x)
        columns = [where(primed, old, new) for old, new in zip(columns, fresh, strict=True)]
    new = step_columns(params, columns, y, x)
    sigma = sqrt(new[2] / noise_factor(params))
    if batch:
        shape = np.shape(x)
        return np.stack([np.broadcast_to(c, shape) for c in new], axis=-1), new[0], sigma
    return new, new[0], sigma


def packed_identified(params: StiffnessEstimatorParams, new, noise_std):
    """``stiffness_estimator.identified`` of a packed state from :func:`advance_packed`
    (a list of floats, or an (N, packed_size) array) and its σ̂, or ``level_bounded``
    (k̂_e is the level fit's upper bound, iteration 5): the flag the identified PI law
    acts on."""
    batch = isinstance(new, np.ndarray) and new.ndim > 1
    column = (lambda i: new[..., i]) if batch else (lambda i: new[i])
    phase, samples, stiffness, p00, rss, offset, p11 = (column(i) for i in _BOUNDED_INDICES)
    fit_sigma = level_noise(noise_std, rss, samples)
    bounded = level_bounded(
        params, phase, samples, stiffness, p00, column(3), fit_sigma, offset, p11
    )
    return identified(params, column(0), column(1), column(3), noise_std) | bounded


#: The level-fit fields :func:`level_bounded` reads, in its argument order.
_BOUNDED_FIELDS = (
    "level_phase",
    "level_samples",
    "level_stiffness",
    "level_p00",
    "level_rss",
    "level_offset",
    "level_p11",
)
#: Their packed indices, looked up once (``packed_identified`` runs every control tick).
_BOUNDED_INDICES = tuple(SCALAR_FIELDS.index(name) for name in _BOUNDED_FIELDS)


def _fresh(params: StiffnessEstimatorParams, position: Real) -> list:
    """The packed columns of :meth:`StiffnessEstimatorState.initial` at ``position``."""
    n = int(params.latency)
    return [
        float(params.stiffness_range[1]),
        float(params.prior_information),
        *[0.0] * (PRIMED - 2),
        1.0,
        *[position] * (n + 2),
        0.0,
        0.0,
        0.0,
    ]
