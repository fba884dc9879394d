"""Issue 15: the comparison's scenario tiers, suites from JSON files, and its statistics on known data."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents.common import EVAL_SEED_BASE, TRAIN_SEED_LIMIT, assert_disjoint  # noqa: E402
from agents.scenarios import MISMATCH, hard_suite, load_suite, quick_suite, scenario_suite, standard_suite  # noqa: E402
from agents.stats import mean_ci, paired  # noqa: E402


def test_tiers_have_their_sizes_ranges_and_disjoint_held_out_seeds():
    standard, hard, quick = standard_suite(), hard_suite(), quick_suite()
    assert len(standard) == 72 and len(hard) == 48 and len(quick) == 24
    # Continuity: the standard suite keeps its seeds EVAL_SEED_BASE + i.
    assert [s.seed for s in standard] == [EVAL_SEED_BASE + i for i in range(72)]
    assert scenario_suite("full") == standard
    speeds = [s.speed_hz for s in hard]
    assert speeds[0] == 120.0 and speeds[-1] == 150.0 and np.allclose(np.diff(speeds), 30.0 / 47)
    assert all(500.0 <= s.unbalance_gmm <= 1500.0 and 0.1 <= s.power_loss_s <= 0.5 and 0.0 <= s.phase_deg < 360.0 for s in hard)
    # The low-discrepancy draws cover their ranges (each third of the range holds 1/3 ± 1/8).
    for key, lo, hi in (("unbalance_gmm", 500, 1500), ("power_loss_s", 0.1, 0.5), ("phase_deg", 0, 360)):
        u = (np.array([getattr(s, key) for s in hard]) - lo) / (hi - lo)
        counts = np.histogram(u, bins=3, range=(0, 1))[0] / len(u)
        assert np.all(np.abs(counts - 1 / 3) < 1 / 8), (key, counts)
    seeds = [s.seed for s in standard + hard]
    assert len(set(seeds)) == len(seeds)
    assert_disjoint(range(TRAIN_SEED_LIMIT), seeds)
    # hard = hard-nominal (same values and seeds: they pair episode by episode) + the mismatch ranges.
    nominal = scenario_suite("hard-nominal")
    assert [s.seed for s in nominal] == [s.seed for s in hard]
    for a, b in zip(hard, nominal):
        assert a.options() == {**b.options(), **MISMATCH}
    assert all(not s.extra for s in nominal)
    # quick = the earlier quick suite (phase 0, its seeds EVAL_SEED_BASE + 0..17) + 6 hard scenarios.
    assert [s.seed for s in quick] == [EVAL_SEED_BASE + i for i in range(18)] + [s.seed for s in hard[:6]]
    assert [s.options() for s in quick[:18]] == [s.options() for s in standard if s.phase_deg == 0.0]


def test_a_suite_file_loads_with_its_seeds_and_options(tmp_path):
    path = tmp_path / "suite.json"
    path.write_text(json.dumps([{"speed_hz": 135.0, "unbalance_gmm": 900, "power_loss_s": 0.3, "seed": 2_000_000},
                                {"speed_range_hz": [120, 140], "fault_mode": "controller_trip"}]))
    suite = load_suite(path)
    assert suite[0].seed == 2_000_000 and suite[0].options() == {"speed_hz": 135.0, "unbalance_gmm": 900.0, "power_loss_s": 0.3}
    assert suite[1].seed == EVAL_SEED_BASE + 200_000 + 1
    assert suite[1].options() == {"fault_mode": "controller_trip", "speed_range_hz": (120, 140)}
    assert suite[1].speed_hz is None and suite[1].loss == "drawn"


@pytest.mark.parametrize("content, match", [
    ([{"speed_hz": 100.0, "spede_hz": 3}], "entry 0: unknown key 'spede_hz'"),
    ([{"speed_hz": 100.0}, {"seed": 5}], "entry 1: key 'seed': expected an integer from 1000000"),
    ([{"speed_hz": "fast"}], "entry 0: key 'speed_hz': expected a finite number"),
    ({"speed_hz": 1.0}, "expected a non-empty JSON list"),
    ([{"seed": 2_000_000}, {"seed": 2_000_000}], "share a seed"),
])
def test_bad_suite_files_name_the_entry_and_key(tmp_path, content, match):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(content))
    with pytest.raises(ValueError, match=match):
        load_suite(path)


def test_unknown_tier_is_an_error():
    with pytest.raises(ValueError, match="expected one of standard, full, hard, hard-nominal, quick or a FILE.json"):
        scenario_suite("medium")


def test_bootstrap_ci_of_the_mean_on_known_data():
    rng = np.random.default_rng(1)
    x = rng.normal(10.0, 2.0, size=400)
    lo, hi = mean_ci(x)
    # The percentile bootstrap CI of a normal sample's mean ≈ mean ± 1.96 s / sqrt(n).
    half = 1.96 * x.std(ddof=1) / np.sqrt(x.size)
    assert lo < x.mean() < hi
    assert abs((hi - lo) / 2 - half) < 0.1 * half, (lo, hi, half)
    assert mean_ci([3.0, 3.0, 3.0]) == [3.0, 3.0]
    assert mean_ci([1.0]) is None and mean_ci([None, None]) is None
    # Success rates: 0/1 data.
    lo, hi = mean_ci([1.0] * 30 + [0.0] * 10)
    assert lo < 0.75 < hi and 0.55 < lo and hi < 0.9


def test_paired_comparison_on_known_data():
    a = [1.0, 2.0, 3.0, 4.0, None]
    b = [0.0, 2.0, 1.0, 5.0, 1.0]
    r = paired(a, b, higher_is_better=True)
    assert r["pairs"] == 4 and r["mean_difference"] == pytest.approx(0.5)
    # better in 2 pairs, tie in 1, worse in 1: (2 + 0.5) / 4
    assert r["probability_of_improvement"] == pytest.approx(0.625)
    assert paired(a, b, higher_is_better=False)["probability_of_improvement"] == pytest.approx(0.375)
    lo, hi = r["ci95"]
    assert lo <= 0.5 <= hi
