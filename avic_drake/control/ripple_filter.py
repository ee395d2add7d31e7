"""A moving average on the force AVIC acts on: the tooth-passing ripple kept out of its switch.

Issue 11: in the trimming cell a cutting force whose tooth-passing ripple at the pad is larger
than ε makes Eq. 21's switch chatter, every entry into PI resets the integral, and the
ripple also counts as sensor noise σ̂ in the robust schedule, which then caps the PI loop
at IC's bandwidth. The ripple is a real force, periodic at the tooth-passing frequency
f_tp = N n / 60 and its harmonics; a controller acting at 1 kHz cannot reject it (the
support robot's position loop has no authority at 50-400 Hz), so AVIC should not try.

The filter is the mean of the last ``window`` samples (a comb, FIR):

    y_f(k) = (1 / W) Σ_{i=0}^{W-1} y(k - i),   |H(f)| = |sin(π f W T) / (W sin(π f T))|,

with zeros at every multiple of 1 / (W T) below the Nyquist frequency, so it removes a
periodic ripple of period W T / m exactly, all harmonics included. W = 20 at 1 kHz
(20 ms) zeroes every multiple of 50 Hz: the 400 Hz of the cell's two-flute cut at
12000 rpm and the 50 Hz of a single-flute cut at 3000 rpm alike. Its group delay is
(W - 1) T / 2 (9.5 ms for W = 20), which the robust schedule adds to the loop dead time
T_d like a sensor lag (``AdaptiveVariableImpedance.dead_time``), and which the sampled
stability check models exactly (:func:`prefiltered`). Deviation from the paper (which
filters nothing); W = 1 (the default) is the identity.
"""

from __future__ import annotations

import math

import numpy as np

from avic_drake.control.sampled_loop import DiscreteController

__all__ = [
    "AUTO_WINDOW",
    "MAX_WINDOW",
    "TOOTH_GAIN_TOLERANCE",
    "TOOTH_MAX_PERIODS",
    "TOOTH_MAX_SPAN",
    "TOOTH_MIN_SPAN",
    "group_delay",
    "moving_average",
    "moving_average_controller",
    "moving_average_gain",
    "prefiltered",
    "require_resolved_window",
    "shift_history",
    "tooth_window",
]

#: Longest window accepted [samples] (50 ms at 1 kHz). The sampled stability check at load
#: gives every sample of the window a state of the closed loop (:func:`prefiltered`), and
#: computes the poles of that (W + 3)-square matrix for every mode, frozen-damping member
#: and stiffness point (1625 eigenvalue problems for trimming_cell's AVIC): the cost grows
#: with W³. ``avic-drake check trimming_cell`` took 1.7 s at W = 1, 2.7 s at 40-50, 4.6 s
#: at 64, 11.7 s at 80, 18.5 s at 100 and would take about an hour at 1000 (2 loaded
#: cores); 50 keeps the load within about a second of the unfiltered one. The automatic
#: window (:func:`tooth_window`, 20-25 samples at 1 kHz on the cells' cuts) stays below it.
MAX_WINDOW = 50
#: ``force_filter_window`` value meaning "the tooth-passing window of the cell's milling"
#: (:func:`tooth_window`, resolved by ``TrimmingCell.resolve_controller``).
AUTO_WINDOW = 0
#: A window passes at most this fraction of the tooth-passing ripple (-26 dB) [-].
TOOTH_GAIN_TOLERANCE = 0.05
#: The automatic window spans at least this long [s] (tooth_window: the cell's dynamics).
TOOTH_MIN_SPAN = 0.02
#: Whole-period candidates the automatic window tries, from the first that spans that.
TOOTH_MAX_PERIODS = 4
#: ... and at most this long [s]: its group delay, half of it, joins the loop dead time.
TOOTH_MAX_SPAN = 0.1


def moving_average(history: np.ndarray, sample: float) -> float:
    """y_f(k) = (sample + Σ history) / W, with ``history`` the last W - 1 samples."""
    return (float(sample) + float(np.sum(history))) / (len(history) + 1)


def shift_history(history: np.ndarray, sample: float) -> np.ndarray:
    """The history after one sample: ``sample`` first, the oldest sample dropped."""
    if len(history) == 0:
        return np.asarray(history, dtype=float)
    return np.concatenate([[float(sample)], np.asarray(history, dtype=float)[:-1]])


def require_resolved_window(config) -> int:
    """``config.force_filter_window``; ValueError if it is still 0 (automatic), which the
    environment resolves (``TrimmingCell.resolve_controller``) before loops or systems
    are built from the config."""
    window = getattr(config, "force_filter_window", 1)
    if window == AUTO_WINDOW:
        raise ValueError(
            f"{config.name}.force_filter_window = 0 (automatic) is resolved by the "
            "environment (TrimmingCell.resolve_controller) before loops or systems are built"
        )
    return window


def group_delay(window: int, period: float) -> float:
    """(W - 1) T / 2 [s]: the delay of the moving average at low frequency (0 for W <= 1)."""
    return 0.5 * max(int(window) - 1, 0) * period


def moving_average_gain(window: int, period: float, frequency) -> np.ndarray:
    """|H(f)| of the W-sample moving average at ``frequency`` [Hz] (1 at f = 0)."""
    f = np.asarray(frequency, dtype=float)
    w = int(window)
    num = np.sin(math.pi * f * w * period)
    den = w * np.sin(math.pi * f * period)
    with np.errstate(invalid="ignore", divide="ignore"):
        gain = np.where(np.abs(den) < 1e-15, 1.0, np.abs(num / np.where(den == 0, 1.0, den)))
    return gain


def tooth_window(frequency: float, period: float) -> int:
    """The moving-average window for a tooth-passing ripple at ``frequency`` [Hz] sampled
    every ``period`` [s]: W = round(k / a) samples, a the ripple's cycles per sample after
    aliasing, for the fewest whole ripple periods k that span at least TOOTH_MIN_SPAN and
    leave at most TOOTH_GAIN_TOLERANCE of the ripple (W T a whole number of periods removes
    every harmonic too). At 1 kHz: 20 at 50 Hz (one period), 25 at 40 Hz, 20 at 400 Hz
    (eight), 20 at 150 Hz (three). Of TOOTH_MAX_PERIODS candidates, if none is within the
    tolerance, the one of least gain; none longer than TOOTH_MAX_SPAN or MAX_WINDOW
    samples. 1 (no filter) where
    no window can help: f <= 0, f T a whole number (the ripple aliases to a constant
    force), or no candidate up to that length.

    Why a minimum span: the window is also the low-pass that keeps the cell AVIC's loop
    below the cell's own dynamics (robot inner loop, panel), which the sampled check does
    not model. On trimming_cell's 400 Hz cut the shortest null, 5 samples, let the loop
    excite a 68 Hz mode at point 2 (3.05 N peak-to-peak against 0.36 N with 20 samples).
    """
    f, t = float(frequency), float(period)
    cycles = f * t
    alias = abs(cycles - round(cycles))
    if not (f > 0 and t > 0) or alias < 1e-9:
        return 1
    longest = min(MAX_WINDOW, int(TOOTH_MAX_SPAN / t + 1e-9))
    first = max(1, math.ceil(TOOTH_MIN_SPAN / t * alias - 1e-9))
    windows = []
    for k in range(first, first + TOOTH_MAX_PERIODS):
        w = max(2, round(k / alias))
        if w <= longest and w not in windows:
            windows.append(w)
    if not windows:
        return 1
    gains = [float(moving_average_gain(w, t, f)) for w in windows]
    for w, gain in zip(windows, gains, strict=True):
        if gain <= TOOTH_GAIN_TOLERANCE:
            return w
    return windows[int(np.argmin(gains))]


def moving_average_controller(window: int) -> DiscreteController:
    """The moving average as (A, B, C, D): states the last W - 1 inputs (newest first)."""
    n = int(window) - 1
    if n <= 0:
        return DiscreteController(np.zeros((0, 0)), np.zeros(0), np.zeros(0), 1.0)
    a = np.zeros((n, n))
    for i in range(n - 1):
        a[i + 1, i] = 1.0
    b = np.zeros(n)
    b[0] = 1.0
    return DiscreteController(a, b, np.full(n, 1.0 / window), 1.0 / window)


def prefiltered(controller: DiscreteController, window: int) -> DiscreteController:
    """``controller`` acting on the W-sample moving average of its input (series form).

    The filter is linear and f_d is constant within a loop, so filtering the measured
    force and filtering e_f = y - f_d are the same.
    """
    if int(window) <= 1:
        return controller
    filt = moving_average_controller(window)
    nc, nf = controller.A.shape[0], filt.A.shape[0]
    a = np.zeros((nc + nf, nc + nf))
    a[:nc, :nc] = controller.A
    a[:nc, nc:] = np.outer(controller.B, filt.C)
    a[nc:, nc:] = filt.A
    b = np.concatenate([controller.B * filt.D, filt.B])
    c = np.concatenate([controller.C, controller.D * filt.C])
    return DiscreteController(a, b, c, controller.D * filt.D)
