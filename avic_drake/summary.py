"""One row per run: segment metrics on the TRUE contact force, aggregated, and a stability verdict.

``sweep`` and ``compare`` report every run by :class:`RunSummary` (plain numpy). The
segments are the run's own (schedule segments on the reduced plant, holds in the cell);
each is re-measured with :func:`~avic_drake.metrics.segment_metrics` on the true contact
force (the ``contact_force`` log column), not the measured one, so that sensor noise is not
counted as tracking error. Aggregated over segments (and over supporting elements):

- ``iae``: the sum of the segments' IAE [N s];
- ``settling_time``: the WORST segment's settling time [s] (from the segment's start into
  ±2 % of f_d); ``inf`` if any segment does not settle;
- ``overshoot``: the largest segment overshoot [N];
- ``steady_state_error``: the largest segment steady-state error, mean |f - f_d| over
  the segment's last 20 % [N]; nan where a segment is too short to have one;
- ``mode_switches``: how often the ``mode`` column changes over the whole run;
- ``stable``: bounded and no limit cycle, defined as all of
  1. every logged force and position is finite;
  2. bounded: max |f| <= 20 max(f_d) + 10 N (a 10x stiffness step alone multiplies the
     force by 10 at that instant, so a tighter bound would flag the plant, not the loop);
  3. in the last 20 % of the final segment (the steady-state window): the mode does not
     change (a switching limit cycle, e.g. AVIC's ±ε cycle at b_d = 10) and the contact
     is never lost while f_d > 0 (a contact chatter, e.g. IC at 1e6 N/m).
  A slow divergence that stays below the bound within the run, without switching or
  losing contact, is not seen here; the sampled-loop stability check covers it.
"""

import dataclasses
import math

import numpy as np

from avic_drake.metrics import STEADY_FRACTION, SegmentMetrics, segment_metrics

__all__ = ["FORCE_BOUND_FACTOR", "FORCE_BOUND_OFFSET", "RunSummary", "summarize_run"]

#: Bounded means max |f| <= FORCE_BOUND_FACTOR * max(f_d, force scale) + FORCE_BOUND_OFFSET [N].
FORCE_BOUND_FACTOR = 20.0
FORCE_BOUND_OFFSET = 10.0


@dataclasses.dataclass(kw_only=True)
class RunSummary:
    """One run's metrics on the true contact force (module docstring); N, s."""

    iae: float
    settling_time: float
    overshoot: float
    steady_state_error: float
    mode_switches: int
    stable: bool
    # Why the run is not stable ("" if stable).
    instability: str = ""
    peak_force: float = 0.0
    # The largest f_d of the run [N] (to express errors in % of f_d).
    desired_force: float = 0.0
    # The segments re-measured on the true force (every element's, in order).
    segments: list[SegmentMetrics] = dataclasses.field(default_factory=list)

    def as_dict(self) -> dict:
        """The scalar fields (not the segments)."""
        return {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "segments"
        }


def summarize_run(
    run, *, force_column: str = "contact_force", force_scale: float = 0.0
) -> RunSummary:
    """The :class:`RunSummary` of a :class:`~avic_drake.simulation.ControllerRun`.

    ``force_column`` is the log column measured (per element prefix); the true
    ``contact_force`` by default, ``measured_force`` where a log has no true force.
    ``force_scale`` [N] (``ReducedEnvironment.force_scale``: a step up of k_e multiplies a
    settled force) raises the bound's f_d to it where it is larger.
    """
    columns = run.columns
    t = columns["time"]
    iae = 0.0
    settling = 0.0
    overshoot = 0.0
    steady = 0.0
    switches = 0
    peak = 0.0
    max_desired = 0.0
    reasons: list[str] = []
    measured: list[SegmentMetrics] = []
    for element in run.elements:
        p = element.prefix
        name = p + force_column if p + force_column in columns else p + "measured_force"
        force = np.asarray(columns[name], dtype=float)
        desired = np.asarray(columns[p + "desired_force"], dtype=float)
        mode = np.asarray(columns.get(p + "mode", np.zeros_like(t)), dtype=float)
        switches += int(np.count_nonzero(np.diff(mode)))
        for key in ("measured_force", "contact_force", "commanded_position"):
            if p + key in columns and not np.all(np.isfinite(columns[p + key])):
                reasons.append(f"{p}{key} is not finite")
        finite = np.isfinite(force)
        peak = max(peak, float(np.max(np.abs(force[finite]))) if finite.any() else math.inf)
        if len(desired):
            max_desired = max(max_desired, float(np.max(desired)))
        if not element.segments:
            continue
        previous = 0.0
        for segment in element.segments:
            if not finite.all():
                settling, steady, iae, overshoot = math.inf, math.inf, math.inf, math.inf
                break
            m = segment_metrics(
                t, force, segment.desired_force, segment.start, segment.end, previous
            )
            previous = segment.desired_force
            measured.append(m)
            iae += m.iae
            overshoot = max(overshoot, m.overshoot)
            # None: a segment too short for a steady window (a 1 ms run): not measured,
            # so nan, which a later max() keeps (a sweep of such runs raised TypeError).
            if m.steady_state_error is None or math.isnan(steady):
                steady = math.nan
            else:
                steady = max(steady, m.steady_state_error)
            settling = max(settling, m.settling_time if m.settled else math.inf)
        last = element.segments[-1]
        window = (t >= last.end - STEADY_FRACTION * (last.end - last.start) - 1e-9) & (
            t < last.end - 1e-9
        )
        if np.count_nonzero(np.diff(mode[window])):
            reasons.append(f"{p}mode switches in the last 20 % (limit cycle)")
        if (
            last.desired_force > 0
            and window.any()
            and finite[window].all()
            and np.min(force[window]) <= 0
        ):
            reasons.append(f"{p}contact lost in the last 20 % (chatter)")
    if not run.elements or not any(e.segments for e in run.elements):
        settling = iae = overshoot = steady = math.nan
    bound = FORCE_BOUND_FACTOR * max(max_desired, force_scale) + FORCE_BOUND_OFFSET
    if not peak <= bound:
        reasons.append(f"peak force {peak:.4g} N above the bound {bound:.4g} N")
    return RunSummary(
        iae=float(iae),
        settling_time=float(settling),
        overshoot=float(overshoot),
        steady_state_error=float(steady),
        mode_switches=switches,
        stable=not reasons,
        instability="; ".join(reasons),
        peak_force=float(peak),
        desired_force=max_desired,
        segments=measured,
    )
