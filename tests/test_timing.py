"""timing.round_robin: call order, rounds, the plan/keep hooks and measured times (time.sleep as reference)."""
import time

import pytest

from mitsuba_algebraic.evidence import timing


def _recorder(log, name, seconds=0.0):
    def call():
        log.append(name)
        if seconds:
            time.sleep(seconds)
        return name
    return call


def test_one_untimed_round_then_round_robin():
    log = []
    out = timing.round_robin([_recorder(log, "a"), _recorder(log, "b")], 3)
    assert log == ["a", "b"] * 4
    assert [t.first for t in out] == ["a", "b"]
    assert all(len(t.walls) == len(t.cpus) == 3 and t.kept == [] for t in out)


def test_without_warmup_only_timed_rounds_run():
    log = []
    (out,) = timing.round_robin([_recorder(log, "a")], 2, warmup=False)
    assert log == ["a", "a"] and out.first is None and out.first_s != out.first_s  # NaN


def test_walls_measure_the_call():
    # time.sleep sleeps at least its argument; the process CPU time of a sleep is far below it.
    (out,) = timing.round_robin([_recorder([], "a", 0.02)], 3)
    assert out.first_s >= 0.02 and out.min_s >= 0.02 and out.median_s >= out.min_s
    assert out.cpu_min_s < 0.01


def test_plan_keep_and_progress():
    log, done = [], []
    out = timing.round_robin([_recorder(log, "a")], 10, plan=lambda timings: 2, keep=str.upper,
                             progress=lambda r, reps: done.append((r, reps)))
    assert out[0].kept == ["A", "A"] and done == [(1, 2), (2, 2)]
    (out,) = timing.round_robin([_recorder([], "a")], 5, plan=lambda timings: 0)
    assert len(out.walls) == 1  # at least one timed round


@pytest.mark.parametrize("reps", (0, -1, 1.5, True))
def test_bad_reps_are_refused(reps):
    with pytest.raises(ValueError, match="reps"):
        timing.round_robin([lambda: None], reps)


def test_evaluated_synchronises_dr_values():
    import mitsuba as mi

    call = timing.evaluated(lambda: mi.Float(1.0) + 1.0)
    assert call().numpy().tolist() == [2.0]
