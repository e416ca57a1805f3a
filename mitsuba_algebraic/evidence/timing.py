"""One round-robin timer for the benchmarks and comparisons (evidence tools).

Every callable runs once untimed (kernel compilation, or loading from Dr.Jit's cache), then in
``reps`` rounds that call every callable once each, so that load changes on a shared machine
hit all of them alike. A callable does its own synchronisation (``dr.eval`` +
``dr.sync_thread``; :func:`evaluated` wraps one that returns Dr.Jit values).
"""
import dataclasses
import statistics
import time
from collections.abc import Sequence
from typing import Any, Callable, Optional

__all__ = ["Timing", "evaluated", "round_robin"]


@dataclasses.dataclass
class Timing:
    """Timings of one callable in :func:`round_robin` (seconds)."""

    #: Result of the untimed first call (``None`` without a warm-up).
    first: Any
    #: Wall time of the first call (compilation included; NaN without a warm-up).
    first_s: float
    #: Wall and process CPU time of each timed call.
    walls: list[float] = dataclasses.field(default_factory=list)
    cpus: list[float] = dataclasses.field(default_factory=list)
    #: ``keep(result)`` of each timed call (empty without ``keep``).
    kept: list[Any] = dataclasses.field(default_factory=list)

    @property
    def median_s(self) -> float:
        """Median wall time of the timed calls."""
        return statistics.median(self.walls)

    @property
    def min_s(self) -> float:
        """Fastest timed call (less sensitive to other load on a shared machine)."""
        return min(self.walls)

    @property
    def cpu_min_s(self) -> float:
        """Process CPU time of the fastest-CPU call."""
        return min(self.cpus)


def _timed(call):
    start, cpu = time.perf_counter(), time.process_time()
    out = call()
    return out, time.perf_counter() - start, time.process_time() - cpu


def round_robin(calls: Sequence[Callable[[], Any]], reps: int, *, warmup: bool = True,
                keep: Optional[Callable[[Any], Any]] = None, plan: Optional[Callable[[list[Timing]], int]] = None,
                progress: Optional[Callable[[int, int], None]] = None) -> list[Timing]:
    """Time ``calls`` side by side: one untimed round, then ``reps`` round-robin rounds.

    Parameters
    ----------
    calls : sequence of callables
        Zero-argument callables, each synchronising its own work.
    reps : int
        Timed rounds (>= 1).
    warmup : bool
        Run the untimed round (``False`` where the caller already ran every callable once; then
        :attr:`Timing.first` is ``None`` and :attr:`Timing.first_s` NaN).
    keep : callable, optional
        ``keep(result)`` of every timed call is stored in :attr:`Timing.kept` (e.g. its kernel
        history); results are dropped otherwise.
    plan : callable, optional
        ``plan(timings) -> int`` after the untimed round: the number of timed rounds to run
        (e.g. fewer, to fit a time budget); at least 1.
    progress : callable, optional
        ``progress(done, reps)`` after each timed round.

    Returns
    -------
    list of Timing
        One per call, in order.
    """
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise ValueError(f"round_robin(): reps must be an int >= 1, got {reps!r}")
    timings = []
    for call in calls:
        out, wall, _ = _timed(call) if warmup else (None, float("nan"), None)
        timings.append(Timing(first=out, first_s=wall))
    if plan is not None:
        reps = max(1, int(plan(timings)))
    for r in range(reps):
        for call, timing in zip(calls, timings):
            out, wall, cpu = _timed(call)
            timing.walls.append(wall)
            timing.cpus.append(cpu)
            if keep is not None:
                timing.kept.append(keep(out))
        if progress is not None:
            progress(r + 1, reps)
    return timings


def evaluated(fn: Callable[[], Any]) -> Callable[[], Any]:
    """``fn`` followed by ``dr.eval`` of its result and ``dr.sync_thread`` (trace + launch + wait)."""
    import drjit as dr

    def call():
        out = fn()
        dr.eval(out)
        dr.sync_thread()
        return out

    return call
