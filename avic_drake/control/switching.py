"""The Fuzzy-PI switch of Eq. 21, with an optional hysteresis band and a minimum dwell.

Deviation from Eq. 21 (which has neither): under sensor noise and delay the paper's switch
chatters (issue 11: 15 mode changes at 0.2 N noise and 5 ms delay). The robust default
holds each mode for at least ``min_dwell`` samples after a change (a hard bound of
duration / dwell on the number of switches) and, with ``AdaptiveVariableImpedance.schedule``,
takes ε and h from the measured noise (``gain_schedule.switch_band``).
"""

import dataclasses
import enum

from avic_drake.control import _array as xp
from avic_drake.control._array import Real
from avic_drake.control.errors import ControllerConfigError
from avic_drake.validation import Rule, check_fields


class Mode(enum.IntEnum):
    """Which law sets the damping; logged as the ``mode`` column."""

    CONSTANT = 0  # IC: Eq. 9, Δb = 0
    FUZZY = 1  # Eq. 21, |e_f| > ε
    PI = 2  # Eq. 21, |e_f| <= ε


# Members bound once: attribute access on an Enum class costs about a microsecond.
_PI = Mode.PI
_FUZZY = Mode.FUZZY


@dataclasses.dataclass(kw_only=True)
class SwitchParams:
    """Threshold ε of Eq. 21 and an optional hysteresis band."""

    # Threshold ε [N]: PI while |e_f| <= ε; > 0.
    threshold: float = 0.8
    # Hysteresis h [N]: leave PI only once |e_f| > ε + h; 0 is the paper's law.
    hysteresis: float = 0.0
    # Minimum dwell [samples]: a mode is held at least this long after each change; >= 0
    # integer, 0 is the paper's law (robust default 50, docs/robust_avic.md).
    min_dwell: int = 50

    def validate(self, prefix: str = "switch") -> None:
        """Raise ControllerConfigError naming the first field that breaks its rule."""
        check_fields(
            self,
            prefix,
            {
                "threshold": Rule(lo=0.0, lo_open=True, unit="N", why="epsilon"),
                "hysteresis": Rule(lo=0.0, unit="N"),
                "min_dwell": Rule(lo=0, unit="samples", why="0 = no dwell"),
            },
            error=ControllerConfigError,
        )


def next_mode(params: SwitchParams, force_error: Real, previous: Mode | Real) -> Mode | Real:
    """Eq. 21: PI inside the band |e_f| <= ε, fuzzy outside ε + h (h = hysteresis).

    Floats give a Mode; (N,) arrays (also in ``params`` fields) give an int array of modes.
    """
    band = params.threshold + xp.where(previous == _PI, params.hysteresis, 0.0)
    return xp.where(abs(force_error) <= band, _PI, _FUZZY)


def dwell_step(
    threshold: Real,
    hysteresis: Real,
    min_dwell: Real,
    force_error: Real,
    previous: Mode | Real,
    held: Real,
) -> tuple[Real, Real]:
    """(mode, samples held) after one sample: Eq. 21 with hysteresis and a minimum dwell.

    The wanted mode is PI while |e_f| <= ε (+ h once in PI), else FUZZY; it replaces
    ``previous`` only once ``held`` >= ``min_dwell`` samples. With min_dwell = 0 this is
    :func:`next_mode`. Floats or (N,) arrays (``previous`` as float mode codes).
    """
    band = threshold + xp.where(previous == _PI, hysteresis, 0.0)
    want = xp.where(abs(force_error) <= band, float(_PI), float(_FUZZY))
    change = (want != previous) & (held >= min_dwell)
    return xp.where(change, want, previous), xp.where(change, 0.0, held + 1.0)


#: Chatter backoff (iteration 6): a PI stint shorter than this many dwells that ends in
#: FUZZY counts as a chatter exit; each one multiplies the dwell before the next PI entry by
#: CHATTER_BACKOFF, up to CHATTER_MAX_EXITS times; a longer PI stint resets the count.
#: 20 dwells (1 s at the default 50 samples and 1 kHz; iteration 12, was 4): a surface that
#: moves under the pad at 0.25-1 Hz ends PI stints of 0.1-1 s, each of which reset a count
#: of 4 dwells (docs/robust_avic.md, "Iteration 12").
CHATTER_STINT = 20.0
CHATTER_BACKOFF = 4.0
CHATTER_MAX_EXITS = 4.0


def backoff_dwell(min_dwell: Real, previous: Real, exits: Real) -> Real:
    """The dwell a change out of ``previous`` waits for: min_dwell · CHATTER_BACKOFF^exits
    out of FUZZY, min_dwell out of PI (iteration 6). Floats or (N,) arrays."""
    return xp.where(previous == _FUZZY, min_dwell * CHATTER_BACKOFF**exits, min_dwell)


def chatter_exits(min_dwell: Real, previous: Real, mode: Real, held: Real, exits: Real) -> Real:
    """The chatter-exit count after a sample that went from ``previous`` (held ``held``
    samples) to ``mode``: +1 (to CHATTER_MAX_EXITS) on PI -> FUZZY after fewer than
    CHATTER_STINT · min_dwell samples in PI, 0 after more, else unchanged.

    Why (a deviation from Eq. 21, like the dwell): where f_d is within ~4 σ of the force the
    measured error crosses any entry band on noise alone, and a fixed dwell bounds the
    switches only to duration / dwell (20 in 4 s on 85 N/m, f_d 1.05 N, 0.3 N of noise,
    5 ms delay + 10 ms lag). Floats or (N,) arrays.
    """
    leave = (previous == _PI) & (mode == _FUZZY)
    short = held < CHATTER_STINT * xp.maximum(min_dwell, 1.0)
    counted = xp.where(short, xp.minimum(exits + 1.0, CHATTER_MAX_EXITS), 0.0)
    return xp.where(leave, counted, exits)


def identified_switch(
    threshold: Real, dwell: Real, identified: Real, previous: Real, min_dwell: Real
):
    """(ε, dwell) for :func:`dwell_step` with the identified PI mode
    (``gain_schedule`` module docstring): where k̂_e is identified the switch wants PI for
    every |e_f| (ε = inf) and enters it without waiting out the base dwell ``min_dwell``.
    ``dwell`` is :func:`backoff_dwell`'s; what the chatter backoff added on top of
    ``min_dwell`` is still waited out (iteration 12: on a surface that moves under the pad
    the identification comes and goes, and an entry that skipped the whole backed-off dwell
    let each return of it switch again, 31 switches in 4 s on 8.1e4 N/m moving 2 mm at
    1 Hz). Floats or (N,) arrays."""
    band = xp.where(identified, float("inf"), threshold)
    entry = xp.maximum(dwell - min_dwell, 0.0)
    return band, xp.where(identified & (previous != _PI), entry, dwell)
