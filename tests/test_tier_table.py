"""agents/tier_table.py on a hand-built compare.py report: the rows carry the report's means,
CIs (in kN / ms) and paired differences; seed groups become one row with the across-seed values."""

import pytest

from agents.tier_table import merge_reports, tier_table


def _policy(success, force_n, impacts, time_s):
    return {"success_rate": success, "peak_force_after_power_n": force_n, "impacts_after_power": impacts,
            "time_to_relevitate_s": time_s,
            "ci95": {"success_rate": [success - 0.1, success + 0.1], "peak_force_after_power_n": [force_n - 1e3, force_n + 1e3],
                     "impacts_after_power": [impacts - 1, impacts + 1], "time_to_relevitate_s": None if time_s is None else [time_s - 0.01, time_s + 0.01]}}


def _episodes(success, force):
    return [{"scenario": j, "success": s, "peak_force_after_power_n": f, "impacts_after_power": 1,
             "time_to_relevitate_s": 0.05 if s else None} for j, (s, f) in enumerate(zip(success, force))]


def _report():
    eps = {"lqr": _episodes([1, 0, 0, 0], [10e3, 20e3, 30e3, 40e3]),
           "p-s0": _episodes([1, 1, 0, 0], [10e3, 20e3, 30e3, 40e3]),
           "p-s1": _episodes([1, 1, 1, 0], [10e3, 20e3, 30e3, 44e3])}
    policies = {"lqr": _policy(0.25, 25e3, 1.0, 0.05), "p-s0": _policy(0.5, 25e3, 1.0, 0.05), "p-s1": _policy(0.75, 26e3, 1.0, 0.05)}
    metrics = ("success_rate", "peak_force_after_power_n", "impacts_after_power", "time_to_relevitate_s")
    paired = {k: {m: {"pairs": 4, "mean_difference": policies[k][m] - policies["lqr"][m], "ci95": [0.0, 0.5],
                      "probability_of_improvement": 0.625} for m in metrics} for k in ("p-s0", "p-s1")}
    return {"policies": policies, "episodes": eps, "paired_with_lqr": paired}


def test_policy_rows_show_means_cis_and_the_paired_difference():
    lines = tier_table(_report(), policies=["lqr", "p-s1"]).splitlines()
    assert len(lines) == 4 and lines[0].startswith("| controller | success rate [CI]")
    assert lines[2] == "| lqr | 0.25 [0.15, 0.35] | – | 25.0 [24.0, 26.0] | 1.0 [0.0, 2.0] | 50 [40, 60] |"
    assert lines[3].startswith("| p-s1 | 0.75 [0.65, 0.85] | +0.500 [+0.000, +0.500], 0.62 | 26.0 [25.0, 27.0] |")


def test_a_seed_group_is_one_row_with_the_across_seed_mean():
    lines = tier_table(_report(), seeds=["p"]).splitlines()
    assert [line.split(" | ")[0] for line in lines[2:]] == ["| lqr", "| **p, mean of 2 seeds** [CI over seeds]"]
    row = lines[3]
    assert " 0.62 [" in row, row   # mean of the seed means 0.5 and 0.75
    # Seed-averaged policy per scenario: (1, 1, 0.5, 0) vs the LQR's (1, 0, 0, 0): +0.375.
    assert "+0.375 [" in row and "(seed-averaged)" in row, row


def test_reports_of_one_suite_merge_and_others_are_refused():
    full = {**_report(), "suite": [{"seed": 1}, {"seed": 2}, {"seed": 3}, {"seed": 4}]}
    first = {**full, "policies": {k: full["policies"][k] for k in ("lqr", "p-s0")},
             "episodes": {k: full["episodes"][k] for k in ("lqr", "p-s0")}, "paired_with_lqr": {"p-s0": full["paired_with_lqr"]["p-s0"]}}
    second = {**full, "policies": {k: full["policies"][k] for k in ("lqr", "p-s1")},
              "episodes": {k: full["episodes"][k] for k in ("lqr", "p-s1")}, "paired_with_lqr": {"p-s1": full["paired_with_lqr"]["p-s1"]}}
    merged = merge_reports([first, second])
    assert tier_table(merged, seeds=["p"]) == tier_table(full, seeds=["p"])
    with pytest.raises(ValueError, match="another suite"):
        merge_reports([first, {**second, "suite": [{"seed": 9}]}])
    other_lqr = {**second, "episodes": {**second["episodes"], "lqr": list(reversed(second["episodes"]["lqr"]))}}
    with pytest.raises(ValueError, match="'lqr' has other episodes"):
        merge_reports([first, other_lqr])
