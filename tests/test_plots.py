"""Issue 15 item 6: the trade-off figures of agents/plot_compare.py on small hand-built reports
(plotted data equal the inputs; mismatched suites refused; missing keys named; files written)."""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents import plot_compare  # noqa: E402
from agents.plot_compare import (SIZE_PT2_PER_MS, combine, failure_map, load_report, main, non_dominated,  # noqa: E402
                                 pareto_points, plot_failure_maps, plot_pareto)


def test_imports_this_checkout():
    assert Path(plot_compare.__file__).resolve().parent == ROOT / "agents"


SUITE = [{"index": 0, "speed_hz": 120.0, "unbalance_gmm": 600.0, "power_loss_s": 0.2, "phase_deg": 10.0, "tier": "hard", "seed": 7},
         {"index": 1, "speed_hz": 135.0, "unbalance_gmm": 900.0, "power_loss_s": 0.3, "phase_deg": 20.0, "tier": "hard", "seed": 8},
         {"index": 2, "speed_hz": 150.0, "unbalance_gmm": 1400.0, "power_loss_s": 0.4, "phase_deg": 30.0, "tier": "hard", "seed": 9}]


def episodes(success, force_n, times):
    return [{"scenario": i, "success": s, "peak_force_after_power_n": f, "time_to_relevitate_s": t, "impacts_after_power": 1}
            for i, (s, f, t) in enumerate(zip(success, force_n, times))]


def policy(success_rate, force_n, time_s, ci=True):
    out = {"episodes": 3, "success_rate": success_rate, "peak_force_after_power_n": force_n, "time_to_relevitate_s": time_s}
    out["ci95"] = ({"success_rate": [success_rate - 0.1, success_rate + 0.2],
                    "peak_force_after_power_n": [force_n - 2000.0, force_n + 3000.0]} if ci else None)
    return out


def report(policies: dict, eps: dict, suite=SUITE) -> dict:
    return {"scenarios": len(suite), "suite": copy.deepcopy(suite), "policies": policies, "episodes": eps, "groups": {}}


@pytest.fixture
def files(tmp_path):
    a = report({"lqr": policy(2 / 3, 30000.0, 0.1), "ppo": policy(1.0, 35000.0, 0.05)},
               {"lqr": episodes([True, False, True], [20000.0, 50000.0, 20000.0], [0.1, None, 0.1]),
                "ppo": episodes([True, True, True], [30000.0, 40000.0, 35000.0], [0.04, 0.06, 0.05])})
    b = report({"lqr": policy(2 / 3, 30000.0, 0.1), "bad": policy(0.0, 40000.0, None)},
               {"lqr": episodes([True, False, True], [20000.0, 50000.0, 20000.0], [0.1, None, 0.1]),
                "bad": episodes([False, False, False], [45000.0, 30000.0, 45000.0], [None, None, None])})
    pa, pb = tmp_path / "a.json", tmp_path / "b.json"
    pa.write_text(json.dumps(a))
    pb.write_text(json.dumps(b))
    return pa, pb


def test_pareto_points_equal_the_inputs_and_duplicates_come_from_the_first_file(files):
    pa, pb = files
    c = combine([pa, pb])
    assert list(c.controllers) == ["lqr", "ppo", "bad"]
    assert c.controllers["lqr"].source == pa and c.controllers["bad"].source == pb
    assert len(c.notes) == 1 and "lqr" in c.notes[0] and f"taken from {pa}" in c.notes[0] and "identical" in c.notes[0]
    pts = {p.name: p for p in pareto_points(c)}
    assert pts["lqr"].force_kn == pytest.approx(30.0) and pts["lqr"].success == pytest.approx(2 / 3)
    assert pts["lqr"].force_ci_kn == pytest.approx((28.0, 33.0)) and pts["lqr"].success_ci == pytest.approx((2 / 3 - 0.1, 2 / 3 + 0.2))
    assert pts["ppo"].relevitate_ms == pytest.approx(50.0) and pts["bad"].relevitate_ms is None
    # ppo (1.0 at 35 kN) and lqr (0.67 at 30 kN) trade off; bad (0.0 at 40 kN) is dominated by both.
    assert [p.name for p in non_dominated(list(pts.values()))] == ["lqr", "ppo"]


def test_reversed_order_takes_the_duplicate_from_the_other_file_and_says_when_they_differ(files, tmp_path):
    pa, pb = files
    b = json.loads(pb.read_text())
    b["episodes"]["lqr"][0]["peak_force_after_power_n"] = 1.0
    pb.write_text(json.dumps(b))
    c = combine([pb, pa])
    assert c.controllers["lqr"].source == pb and "episodes differ" in c.notes[0]


def test_the_pareto_figure_plots_exactly_the_points(files, tmp_path):
    pts = pareto_points(combine(list(files)))
    path = tmp_path / "p.png"
    fig = plot_pareto(pts, path, "test")
    assert path.is_file() and path.stat().st_size > 0
    ax = fig.axes[0]
    by_gid = {a.get_gid(): a for a in ax.collections + ax.lines if a.get_gid()}
    for p in pts:
        marker = by_gid[f"point:{p.name}"]
        assert np.allclose(marker.get_offsets(), [[p.force_kn, p.success]])
        if p.relevitate_ms is not None:
            assert np.allclose(marker.get_sizes(), [SIZE_PT2_PER_MS * p.relevitate_ms])
        assert np.allclose(by_gid[f"force-ci:{p.name}"].get_xdata(), p.force_ci_kn)
        assert np.allclose(by_gid[f"success-ci:{p.name}"].get_ydata(), p.success_ci)
    assert np.allclose(by_gid["front"].get_xdata(), [30.0, 35.0]) and np.allclose(by_gid["front"].get_ydata(), [2 / 3, 1.0])
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "100 ms to re-levitate" in legend and f"{SIZE_PT2_PER_MS:g} pt²" in ax.get_legend().get_title().get_text()


def test_a_report_without_cis_is_drawn_without_error_bars(tmp_path):
    r = report({"lqr": policy(1.0, 22000.0, 0.07, ci=False)},
               {"lqr": episodes([True] * 3, [22000.0] * 3, [0.07] * 3)})
    (tmp_path / "r.json").write_text(json.dumps(r))
    pts = pareto_points(combine([tmp_path / "r.json"]))
    assert pts[0].force_ci_kn is None and pts[0].success_ci is None
    fig = plot_pareto(pts, tmp_path / "r.png", "t")
    ax = fig.axes[0]
    assert not [a for a in ax.lines if a.get_gid() and "ci:" in a.get_gid()]
    assert "no confidence intervals" in ax.get_title()


def test_failure_maps_plot_each_scenario_where_it_is_with_its_outcome_and_force(files, tmp_path):
    c = combine(list(files))
    m = failure_map(c, "lqr")
    assert m["speed_hz"].tolist() == [120.0, 135.0, 150.0] and m["unbalance_gmm"].tolist() == [600.0, 900.0, 1400.0]
    assert m["success"].tolist() == [True, False, True] and m["peak_force_kn"].tolist() == [20.0, 50.0, 20.0]
    path = tmp_path / "f.png"
    fig = plot_failure_maps(c, path, "t")
    assert path.is_file() and path.stat().st_size > 0
    by_gid = {col.get_gid(): col for ax in fig.axes for col in ax.collections if col.get_gid()}
    assert np.allclose(by_gid["success:lqr"].get_offsets(), [[120.0, 600.0], [150.0, 1400.0]])
    assert np.allclose(by_gid["failure:lqr"].get_offsets(), [[135.0, 900.0]])
    assert np.allclose(by_gid["failure:lqr"].get_array(), [50.0])
    assert len(by_gid["success:bad"].get_offsets()) == 0 and len(by_gid["failure:bad"].get_offsets()) == 3
    assert np.allclose(by_gid["success:ppo"].get_array(), [30.0, 40.0, 35.0])
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert "lqr: 2/3 succeed  [a.json]" in titles and "bad: 0/3 succeed  [b.json]" in titles


def test_mismatched_suites_are_refused(files, tmp_path):
    pa, pb = files
    b = json.loads(pb.read_text())
    b["suite"][1]["phase_deg"] = 20.0000001
    pb.write_text(json.dumps(b))
    with pytest.raises(ValueError, match=r"b\.json: not the same scenarios as .*a\.json \(scenario 1 differs in phase_deg"):
        combine([pa, pb])
    b["suite"] = b["suite"][:2]
    for rows in b["episodes"].values():
        del rows[2]
    pb.write_text(json.dumps(b))
    with pytest.raises(ValueError, match=r"3 vs 2 scenarios"):
        combine([pa, pb])


@pytest.mark.parametrize("where, key", [((), "suite"), ((), "episodes"), (("policies", "ppo"), "peak_force_after_power_n"),
                                        (("policies", "ppo"), "time_to_relevitate_s"), (("suite", 1), "unbalance_gmm"),
                                        (("episodes", "ppo", 2), "success")])
def test_a_missing_key_is_named(files, where, key):
    pa, _ = files
    r = json.loads(pa.read_text())
    obj = r
    for w in where:
        obj = obj[w]
    del obj[key]
    pa.write_text(json.dumps(r))
    with pytest.raises(ValueError, match=rf"a\.json.*missing key '{key}'"):
        load_report(pa)


def test_missing_and_invalid_files_are_named(tmp_path):
    with pytest.raises(ValueError, match=r"nope\.json: cannot read it"):
        load_report(tmp_path / "nope.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match=r"bad\.json: not valid JSON"):
        load_report(tmp_path / "bad.json")


def test_cli_writes_both_figures_and_refuses_clearly(files, tmp_path, capsys):
    pa, pb = files
    out = tmp_path / "out"
    assert main(["--json", str(pa), str(pb), "--out", str(out)]) == 0
    assert (out / "pareto-hard.png").stat().st_size > 0 and (out / "failure-maps-hard.png").stat().st_size > 0
    assert "note: lqr: in" in capsys.readouterr().out
    assert main(["--json", str(pa), "--out", str(out), "--tag", "x", "--figures", "pareto"]) == 0
    assert (out / "pareto-x.png").is_file() and not (out / "failure-maps-x.png").exists()
    with pytest.raises(SystemExit):
        main(["--json", str(tmp_path / "missing.json"), "--out", str(out)])
    assert "missing.json: cannot read it" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--json", str(pa), "--out", str(out), "--figures", "pie"])
    assert "--figures" in capsys.readouterr().err


def test_non_dominated_counts_ties_in_one_objective():
    from agents.plot_compare import ParetoPoint

    def pt(name, force, success):
        return ParetoPoint(name, force, None, success, None, 50.0, Path("x.json"))

    # same success, more force: dominated; same force, less success: dominated; exact twins: both kept.
    pts = [pt("a", 30.0, 0.5), pt("b", 32.0, 0.5), pt("c", 30.0, 0.4), pt("d", 35.0, 0.7), pt("e", 35.0, 0.7)]
    assert [p.name for p in non_dominated(pts)] == ["a", "d", "e"]
