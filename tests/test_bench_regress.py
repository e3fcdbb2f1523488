"""bench/regress.py's slowdown guard: against a reference built and run in the same invocation, a
stable item more than --fail-slower times slower fails the run, naming the item; a noisy item
(repeats spread beyond STABLE_SPREAD) and a stored reference never do."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import regress  # noqa: E402


def _run(**items):
    return {"version": "x", "items": items}


def test_a_stable_item_too_slow_fails_naming_it():
    cur = _run(measure_256={"time_s": [1.45, 1.5, 1.48], "unit": "s"},
               dem_packed={"rate": [6.0e6, 6.1e6], "unit": "pebble-steps/s"},
               noisy={"time_s": [1.0, 2.0, 1.6], "unit": "s"})
    ref = _run(measure_256={"time_s": [1.0, 1.02, 1.01], "unit": "s"},
               dem_packed={"rate": [1.0e7, 1.01e7], "unit": "pebble-steps/s"},
               noisy={"time_s": [0.5, 0.52, 0.51], "unit": "s"})
    _, failures = regress.compare(cur, ref, slower=1.3)
    names = sorted(f.split(":")[0] for f in failures)
    assert names == ["dem_packed", "measure_256"]        # the noisy one is not judged on time
    assert any(f.startswith("measure_256: 1.47x slower") for f in failures)     # 1.48 / 1.01
    # within the limit, or without a same-run reference, nothing fails on time
    assert regress.compare(cur, ref, slower=2.0)[1] == []
    assert regress.compare(cur, ref)[1] == []


def test_a_faster_build_and_an_item_that_cannot_run():
    cur = _run(measure_256={"time_s": [0.5, 0.5]}, shear_short={"error": "ValueError: box too small"})
    ref = _run(measure_256={"time_s": [1.0, 1.0]}, shear_short={"time_s": [3.0, 3.0]})
    _, failures = regress.compare(cur, ref, slower=1.3)
    assert failures == ["shear_short: ValueError: box too small"]
