"""agents/seed_stats.py on a hand-built compare.py report: the across-seed mean is the mean of the
seed means, the seed-averaged policy is paired with the LQR per scenario, seeds sort numerically."""

import math

import pytest

from agents.seed_stats import summarise

METRICS = ("success_rate", "peak_force_after_power_n", "impacts_after_power", "time_to_relevitate_s")


def _policy(episodes):
    n = len(episodes)
    mean = lambda k: sum(e[k] for e in episodes) / n
    means = {"success_rate": mean("success"), "peak_force_after_power_n": mean("peak_force_after_power_n"),
             "impacts_after_power": mean("impacts_after_power"), "time_to_relevitate_s": mean("time_to_relevitate_s")}
    return {**means, "ci95": {m: [means[m] - 1, means[m] + 1] for m in METRICS}}


def _episodes(success, force):
    return [{"scenario": j, "success": s, "peak_force_after_power_n": f, "impacts_after_power": 2 * j, "time_to_relevitate_s": 0.05}
            for j, (s, f) in enumerate(zip(success, force))]


def _report():
    eps = {"lqr": _episodes([1, 0, 0, 1], [10.0, 20.0, 30.0, 40.0]),
           "p-s0": _episodes([1, 1, 0, 1], [12.0, 20.0, 30.0, 40.0]),
           "p-s10": _episodes([1, 1, 1, 1], [10.0, 22.0, 30.0, 44.0]),
           "p-s2": _episodes([1, 0, 0, 1], [10.0, 20.0, 33.0, 40.0])}
    # Scenario order scrambled in the file: pairing must go by scenario index.
    eps = {k: list(reversed(v)) for k, v in eps.items()}
    policies = {k: _policy(v) for k, v in eps.items()}
    paired = {k: {m: {"mean_difference": policies[k][m] - policies["lqr"][m]} for m in METRICS} for k in eps if k != "lqr"}
    return {"policies": policies, "episodes": eps, "paired_with_lqr": paired}


def test_across_seed_means_and_the_seed_averaged_pairing():
    s = summarise(_report(), "p")
    assert s["seeds"] == ["p-s0", "p-s2", "p-s10"], "numeric seed order"
    succ = s["across_seeds"]["success_rate"]
    assert succ["seed_means"] == [0.75, 0.5, 1.0]
    assert math.isclose(succ["mean"], 0.75)
    assert succ["paired_difference_seed_means"] == pytest.approx([0.25, 0.0, 0.5])
    # Seed-averaged success per scenario: [1, 2/3, 1/3, 1] against LQR [1, 0, 0, 1].
    pair = s["seed_averaged_paired_with_baseline"]["success_rate"]
    assert pair["mean_difference"] == pytest.approx((0 + 2 / 3 + 1 / 3 + 0) / 4)
    force = s["seed_averaged_paired_with_baseline"]["peak_force_after_power_n"]
    # Averages [32/3, 62/3, 93/3, 124/3] − [10, 20, 30, 40].
    assert force["mean_difference"] == pytest.approx((2 / 3 + 2 / 3 + 1 + 4 / 3) / 4)


def test_a_missing_prefix_names_what_is_there():
    with pytest.raises(SystemExit, match="no policies named q-s<seed>"):
        summarise(_report(), "q")
