"""``rotor-gym lqr | levitate | dropdown | sweep``: the LQR baseline and the paper's study."""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from rotor_gym import cli_checks, drop_command

MATPLOTLIB_HINT = "install matplotlib (pip install 'rotor_gym[plot]')"
#: Time of the power cut in `dropdown` and `sweep` (s): the levitation lasts this long.
DROP_AT_S = 0.5
#: `levitate` reports "settled" only if every sensor stayed within the settling band of the
#: centre for at least this long at the end of the run (s), with no current saturated.
SETTLE_HOLD_S = 0.02
#: `levitate` exits with 1 unless settled within this time (s).
SETTLE_LIMIT_S = 0.1


def add_parsers(sub: Any, rotor_help: str, finite_float: Callable[[str], float], positive_int: Callable[[str], int],
                speed_list: Callable[[str], list[float]], missing: type[Exception]) -> None:
    def rotor_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument("rotor", metavar="ROTOR_OR_PRESET", nargs="?", default="paper", help=rotor_help + " (default paper)")

    p = sub.add_parser("lqr", help="design the LQR baseline; closed-loop poles and sensitivity peaks",
                       description="LQR + integral action + Kalman observer on the reduced model (scipy); reports "
                                   "the least-damped closed-loop poles on the simulation model and each AMB loop's "
                                   "input-sensitivity peak (ISO 14839-3 zone A: <= 3, i.e. 9.5 dB).")
    rotor_arg(p)
    p.add_argument("--speed-hz", type=finite_float, default=0.0, help="design speed in Hz, >= 0 (default 0)")
    p.add_argument("--json", action="store_true", help="print the design report as JSON")
    p.set_defaults(func=lambda a: _cmd_lqr(a))

    p = sub.add_parser("levitate", help="lift the rotor from rest on the TDBs with the LQR (paper Fig. 3)")
    rotor_arg(p)
    p.add_argument("--speed-hz", type=finite_float, default=0.0, help="spin speed in Hz, >= 0 (default 0)")
    p.add_argument("--duration", type=finite_float, default=0.5, help="simulated time, s (default 0.5)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", metavar="DIR", default=None, help="write levitation.png into DIR")
    p.set_defaults(func=lambda a: _cmd_levitate(a, missing))

    p = sub.add_parser("dropdown", help="levitate with the LQR, cut AMB power at 0.5 s, simulate the drop")
    rotor_arg(p)
    p.add_argument("--speed-hz", type=finite_float, default=50.0, help="spin speed in Hz, >= 0 (default 50)")
    p.add_argument("--unbalance-gmm", type=finite_float, default=0.0, help="g mm, >= 0 (default 0)")
    p.add_argument("--phase-deg", type=finite_float, default=0.0)
    p.add_argument("--duration", type=finite_float, default=1.0,
                   help=f"total simulated time, s, > {DROP_AT_S:g} (default 1.0; power loss at {DROP_AT_S:g} s)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", metavar="DIR", default=None, help="write orbits.png and forces.png into DIR")
    _ray_arg(p)
    drop_command.add_integrator_flag(p)
    drop_command.add_effect_flags(p, finite_float)
    p.set_defaults(func=lambda a: _cmd_dropdown(a, missing))

    p = sub.add_parser("sweep", help="dropdowns over speeds x unbalance phases in parallel (paper Fig. 6, Table 2)")
    rotor_arg(p)
    p.add_argument("--speeds-hz", type=speed_list, default=[50.0, 100.0, 150.0],
                   help="comma-separated, >= 0 (default 50,100,150)")
    p.add_argument("--phases", type=positive_int, default=16, help="unbalance phases over 360 deg (default 16)")
    p.add_argument("--unbalance-gmm", type=finite_float, default=500.0, help="g mm, >= 0 (default 500, G2.5)")
    p.add_argument("--duration", type=finite_float, default=1.0,
                   help=f"total simulated time per case, s, > {DROP_AT_S:g} (default 1.0; power loss at {DROP_AT_S:g} s)")
    p.add_argument("--csv", metavar="FILE", default=None, help="write one row per case and TDB")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", metavar="DIR", default=None, help="write sweep.png into DIR")
    _ray_arg(p)
    drop_command.add_integrator_flag(p)
    drop_command.add_effect_flags(p, finite_float)
    p.set_defaults(func=lambda a: _cmd_sweep(a, missing))


def _ray_arg(p: argparse.ArgumentParser) -> None:
    from rotor_gym.ray_sweep import check_address

    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS", type=check_address,
                   help="run the cases as Ray tasks (pip install 'rotor_gym[ray]'); ADDRESS: auto, HOST:PORT or "
                        "ray://HOST:10001 (none: RAY_ADDRESS or a new local Ray); docs/scale-out.md")


def _need_ray(args: argparse.Namespace, missing: type[Exception]) -> None:
    """Before any work: Ray for --ray."""
    if getattr(args, "ray", None) is not None:
        from rotor_gym import ray_sweep

        if not ray_sweep.ray_available():
            raise missing(f"--ray: Ray is not installed ({ray_sweep.RAY_HINT})")


def _need_matplotlib(args: argparse.Namespace, missing: type[Exception]) -> None:
    """Before any work: matplotlib for --plot, and the --plot folder writable."""
    if getattr(args, "plot", None) is not None:
        if importlib.util.find_spec("matplotlib") is None:
            raise missing(MATPLOTLIB_HINT)
        cli_checks.check_output_dir(args.plot, "--plot")


def _check_drop_duration(duration: float) -> None:
    if not duration > DROP_AT_S:
        raise ValueError(f"--duration: expected a total time greater than the power-cut time {DROP_AT_S:g} s "
                         f"(e.g. 1.0: {DROP_AT_S:g} s levitated, then the drop), got {duration:g}")


def levitation_outcome(rotor: Any, lev: dict[str, Any], duration: float) -> dict[str, Any]:
    """Whether the levitation truly settled, from its trace: the settling time is the first time
    after which every sensor stays within ``settling_band_m`` of the centre (the levitated target,
    sensors reading zero) — not of wherever the sensors happen to end — and "settled" also needs
    that stretch to last at least :data:`SETTLE_HOLD_S` and no current saturated at the end."""
    trace = lev["trace"]
    t = np.asarray(trace["time_s"], dtype=float)
    y = np.asarray(trace["sensors_m"], dtype=float)
    band = float(lev["settling_band_m"])
    outside = np.flatnonzero((np.abs(y) > band).any(axis=1)) if y.size else np.array([0])
    if len(t) == 0:
        settle = math.inf
    elif len(outside) == 0:
        settle = 0.0
    elif outside[-1] + 1 < len(t):
        settle = float(t[outside[-1] + 1] - t[0])
    else:
        settle = math.inf
    limits = np.array([math.inf if a.get("max_current") is None else a["max_current"] for a in rotor.ambs for _ in "xy"],
                      dtype=float)
    final = np.asarray(lev["final_currents_a"], dtype=float)
    saturated = [f"{a['name']} {ax}" for a in rotor.ambs for ax in "xy"]
    saturated = [n for n, i, m in zip(saturated, final, limits) if abs(i) >= m * (1 - 1e-9)]
    held = float(t[-1] - t[0]) - settle if len(t) and math.isfinite(settle) else 0.0
    reasons = []
    if not math.isfinite(settle):
        worst = float(np.abs(y[-1]).max()) if y.size else math.nan
        reasons.append(f"a sensor is {worst * 1e6:.1f} um from the centre at the end (band {band * 1e6:.0f} um)")
    elif held < SETTLE_HOLD_S - 1e-12:
        reasons.append(f"within the band only for the last {held * 1e3:.1f} ms (needs {SETTLE_HOLD_S * 1e3:g} ms)")
    if saturated:
        reasons.append(f"current saturated at the end: {', '.join(saturated)}")
    return {"settled": not reasons, "settling_time_s": settle if not reasons else None, "reason": "; ".join(reasons),
            "duration_s": duration}


def lqr_report(rotor: Any, speed_hz: float) -> dict[str, Any]:
    from rotor_gym import Simulation
    from rotor_gym.lqr import design_lqr, pole_table, sensitivity_peaks

    design = design_lqr(rotor, speed_hz=speed_hz)
    plant = Simulation(rotor, speed_hz=speed_hz).linear_model()
    poles = design.closed_loop_poles(plant)
    peaks = sensitivity_peaks(design, plant)
    loops = []
    for j, amb in enumerate(rotor.ambs):
        for axis, name in enumerate("xy"):
            s = float(peaks[2 * j + axis])
            loops.append({"amb": amb["name"], "axis": name, "sensitivity_peak": s, "sensitivity_peak_db": 20 * math.log10(s),
                          "iso_14839_zone_a": s <= 3.0})
    return {"design": design.to_dict(), "max_pole_magnitude": float(np.abs(poles).max()),
            "stable": bool(np.abs(poles).max() < 1.0), "least_damped_poles": pole_table(poles, design.sample_time)[:10],
            "loops": loops}


def _cmd_lqr(args: argparse.Namespace) -> int:
    from rotor_gym import Rotor

    cli_checks.check_speed(args.speed_hz)
    report = lqr_report(Rotor.load(args.rotor), args.speed_hz)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"LQR at {args.speed_hz:g} Hz: {report['design']['design_states']} design states, T = "
          f"{report['design']['sample_time_s'] * 1e6:.0f} us; closed loop {'stable' if report['stable'] else 'UNSTABLE'} "
          f"(max |z| = {report['max_pole_magnitude']:.6f})")
    print("least-damped closed-loop poles: " + ", ".join(f"{p['frequency_hz']:.1f} Hz (zeta {p['damping_ratio']:.3f})"
                                                         for p in report["least_damped_poles"][:5]))
    for loop in report["loops"]:
        print(f"  {loop['amb']} {loop['axis']}: sensitivity peak {loop['sensitivity_peak']:.2f} "
              f"({loop['sensitivity_peak_db']:.1f} dB){'' if loop['iso_14839_zone_a'] else '  (outside zone A)'}")
    return 0 if report["stable"] else 1


def _cmd_levitate(args: argparse.Namespace, missing: type[Exception]) -> int:
    from rotor_gym import Rotor
    from rotor_gym.dropdown import dropdown

    cli_checks.check_speed(args.speed_hz)
    cli_checks.check_positive(args.duration, "--duration")
    cli_checks.check_spin(args.speed_hz)
    _need_matplotlib(args, missing)
    rotor = Rotor.load(args.rotor)
    r = dropdown(rotor, args.speed_hz, duration=args.duration, drop_at=args.duration)
    lev = r.levitation
    outcome = levitation_outcome(rotor, lev, args.duration)
    out = {"speed_hz": args.speed_hz, "settled": outcome["settled"], "settling_time_s": outcome["settling_time_s"],
           "not_settled_reason": outcome["reason"] or None, "settling_band_m": lev["settling_band_m"],
           "final_currents_a": lev["final_currents_a"], "final_offsets_m": lev["final_offsets_m"], "diverged": r.diverged}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        if outcome["settled"]:
            print(f"levitation from rest at {args.speed_hz:g} Hz: settled in {outcome['settling_time_s'] * 1e3:.1f} ms "
                  f"(band {lev['settling_band_m'] * 1e6:.0f} um around the centre)")
        else:
            print(f"levitation from rest at {args.speed_hz:g} Hz: NOT settled within {args.duration:g} s: "
                  f"{outcome['reason']}")
        names = [f"{a['name']} {ax}" for a in rotor.ambs for ax in "xy"]
        for n, i, y in zip(names, lev["final_currents_a"], lev["final_offsets_m"]):
            print(f"  {n:<12} current {i:7.3f} A   sensor offset {y * 1e6:7.3f} um")
    if args.plot is not None:
        print(f"wrote {_plot_levitation(rotor, lev['trace'], Path(args.plot))}", file=sys.stderr)
    ok = outcome["settled"] and outcome["settling_time_s"] < SETTLE_LIMIT_S and r.diverged is None
    return 0 if ok else 1


def _plot_levitation(rotor: Any, trace: dict[str, Any], directory: Path) -> Path:
    from matplotlib.figure import Figure

    directory.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    names = [f"{a['name']} {ax}" for a in rotor.ambs for ax in "xy"]
    for k, n in enumerate(names):
        ax1.plot(trace["time_s"], trace["sensors_m"][:, k] * 1e3, lw=0.8, label=n)
        ax2.plot(trace["time_s"], trace["currents_a"][:, k], lw=0.8, label=n)
    ax1.set_ylabel("sensor displacement [mm]")
    ax2.set_ylabel("control current [A]")
    ax2.set_xlabel("time [s]")
    ax1.legend(fontsize="small", ncol=3)
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    fig.suptitle("Levitation from rest with the LQR baseline")
    path = directory / "levitation.png"
    fig.savefig(path, dpi=150)
    return path


def _cmd_dropdown(args: argparse.Namespace, missing: type[Exception]) -> int:
    from rotor_gym import Rotor
    from rotor_gym.drop_command import plot_drop
    from rotor_gym.dropdown import dropdown

    cli_checks.check_speed(args.speed_hz)
    cli_checks.check_nonnegative(args.unbalance_gmm, "--unbalance-gmm", "an unbalance", "g mm")
    _check_drop_duration(args.duration)
    cli_checks.check_spin(args.speed_hz)
    effects = drop_command.effects_from_args(args)
    _need_matplotlib(args, missing)
    _need_ray(args, missing)
    rotor = Rotor.load(args.rotor)
    if args.ray is not None:
        from rotor_gym import ray_sweep

        case = {"speed_hz": args.speed_hz, "unbalance_gmm": args.unbalance_gmm, "phase_deg": args.phase_deg}
        r = ray_sweep.dropdown_batch(args.rotor, [case], duration=args.duration, drop_at=DROP_AT_S, address=args.ray,
                                     rotor=rotor, **effects)[0]
    else:
        r = dropdown(rotor, args.speed_hz, args.unbalance_gmm, args.phase_deg, duration=args.duration, drop_at=DROP_AT_S,
                     **effects)
    outcome = levitation_outcome(rotor, r.levitation, DROP_AT_S)
    if args.json:
        data = r.to_dict()
        # The Rust settling time is measured against the final sensor values; say whether the
        # rotor truly was levitated at the centre when the power was cut.
        data["levitation"]["settled"] = outcome["settled"]
        data["levitation"]["not_settled_reason"] = outcome["reason"] or None
        print(json.dumps(data, indent=2))
    else:
        levitated = (f"levitated in {outcome['settling_time_s'] * 1e3:.1f} ms" if outcome["settled"] else
                     f"NOT levitated before the power loss ({outcome['reason']})")
        print(f"dropdown: {rotor.name}, {args.speed_hz:g} Hz, {args.unbalance_gmm:g} g mm at {args.phase_deg:g} deg; "
              f"{levitated}, power loss at {r.drop_time_s:.3f} s")
        print(f"{'TDB':<10} {'peak |F| [kN]':>14} {'peak Fx [kN]':>13} {'peak Fy [kN]':>13} {'impacts >10 kN':>15}")
        for name, t in r.tdb.items():
            print(f"{name:<10} {t['peak_force_n'] / 1e3:14.2f} {t['peak_fx_n'] / 1e3:13.2f} {t['peak_fy_n'] / 1e3:13.2f} "
                  f"{t['impacts_over_10kn']:15d}")
        for name, t in r.tdb.items():
            if t.get("final_race_speed_hz") is not None:
                print(f"{name:<10} race speed at the end {t['final_race_speed_hz']:.2f} Hz")
        for line in drop_command.format_spin(r.spin):
            print(line)
        if r.diverged:
            print(f"DIVERGED: {r.diverged}")
    if args.plot is not None:
        class _Drop:  # the drop plots take the drop part of the recording
            trace = r.drop_trace
        for path in plot_drop(rotor, _Drop, Path(args.plot)):
            print(f"wrote {path}", file=sys.stderr)
    return 1 if r.diverged else 0


def _cmd_sweep(args: argparse.Namespace, missing: type[Exception]) -> int:
    from rotor_gym import Rotor
    from rotor_gym.dropdown import dropdown_batch, summarise, sweep_cases

    cli_checks.check_speed(args.speeds_hz, "--speeds-hz")
    cli_checks.check_nonnegative(args.unbalance_gmm, "--unbalance-gmm", "an unbalance", "g mm")
    _check_drop_duration(args.duration)
    cli_checks.check_spin(args.speeds_hz, "--speeds-hz")
    effects = drop_command.effects_from_args(args)
    _need_matplotlib(args, missing)
    if args.csv:
        cli_checks.check_output_file(args.csv, "--csv")
    _need_ray(args, missing)
    rotor = Rotor.load(args.rotor)
    cases = sweep_cases(args.speeds_hz, args.phases, args.unbalance_gmm)
    if args.ray is not None:
        from rotor_gym import ray_sweep

        results = ray_sweep.dropdown_batch(args.rotor, cases, duration=args.duration, drop_at=DROP_AT_S, address=args.ray,
                                           progress=not args.json, keep_traces=False, rotor=rotor, **effects)
    else:
        results = dropdown_batch(rotor, cases, duration=args.duration, drop_at=DROP_AT_S, progress=not args.json, **effects)
    data = {"cases": [{"speed_hz": r.speed_hz, "phase_deg": r.phase_deg, "unbalance_gmm": r.unbalance_gmm, "tdb": r.tdb,
                       "diverged": r.diverged, **({"spin": r.spin} if r.spin is not None else {})} for r in results],
            "summary": summarise(results)}
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["speed_hz", "phase_deg", "unbalance_gmm", "tdb", "peak_force_n", "peak_fx_n", "peak_fy_n", "impacts_over_10kn"])
            for c in data["cases"]:
                for name, t in c["tdb"].items():
                    w.writerow([c["speed_hz"], c["phase_deg"], c["unbalance_gmm"], name, t["peak_force_n"], t["peak_fx_n"],
                                t["peak_fy_n"], t["impacts_over_10kn"]])
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        for speed, s in data["summary"].items():
            print(f"{speed:>6} Hz: critical TDB {s['critical_tdb']} ({s['max_force_n'] / 1e3:.1f} kN), "
                  f"most impacts > 10 kN at {s['most_impacts_tdb']} ({s['max_impacts']})")
    if args.plot is not None:
        print(f"wrote {_plot_sweep(rotor, data, Path(args.plot))}", file=sys.stderr)
    return 1 if any(c["diverged"] for c in data["cases"]) else 0


def _plot_sweep(rotor: Any, data: dict[str, Any], directory: Path) -> Path:
    from matplotlib.figure import Figure

    directory.mkdir(parents=True, exist_ok=True)
    speeds = sorted({c["speed_hz"] for c in data["cases"]})
    fig = Figure(figsize=(12.0, 3.2 * len(speeds)), layout="constrained")
    axes = fig.subplots(len(speeds), 3, squeeze=False)
    for row, speed in enumerate(speeds):
        cs = [c for c in data["cases"] if c["speed_hz"] == speed]
        phases = [c["phase_deg"] for c in cs]
        for col, (key, label, scale) in enumerate([("peak_fy_n", "max Fy [kN]", 1e-3), ("peak_fx_n", "max Fx [kN]", 1e-3),
                                                   ("impacts_over_10kn", "impacts > 10 kN", 1.0)]):
            ax = axes[row, col]
            for name in cs[0]["tdb"]:
                ax.plot(phases, [c["tdb"][name][key] * scale for c in cs], "o-", ms=3, label=name)
            ax.set_title(f"{speed:g} Hz: {label}")
            ax.set_xlabel("unbalance phase [deg]")
            ax.grid(True, alpha=0.3)
        axes[row, 0].legend(fontsize="small")
    path = directory / "sweep.png"
    fig.savefig(path, dpi=130)
    return path
