"""``rotor-gym drop``: the rotor-drop scenario from the command line (table, JSON, plots)."""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
from pathlib import Path
from typing import Any, Callable

from rotor_gym import cli_checks

MATPLOTLIB_HINT = "install matplotlib (pip install 'rotor_gym[plot]')"


def add_integrator_flag(p: argparse.ArgumentParser) -> None:
    """``--integrator``: the reduced model's contact-period integrator (drop, dropdown, sweep)."""
    p.add_argument("--integrator", choices=["hht", "modal"], default="hht",
                   help="reduced model, contact periods: hht (HHT-alpha substeps; default) or modal (exact exponential "
                        "substeps in modal coordinates, contact solved on the TDB DoFs; faster, docs/performance.md)")


def add_effect_flags(p: argparse.ArgumentParser, finite_float: Callable[[str], float]) -> None:
    """Flags of the physics beyond the paper (issue 20, docs/fidelity.md); all off by default."""
    g = p.add_argument_group("physics beyond the paper (all off by default; docs/fidelity.md)")
    g.add_argument("--spin-down", action="store_true",
                   help="spin speed as a state: TDB friction torque (mu F R), drive torque and windage decelerate "
                        "the rotor; the drive holds the speed while the AMBs are powered (see --spin-drive)")
    g.add_argument("--spin-drive", choices=["hold_while_powered", "free"], default=None,
                   help="with --spin-down: hold_while_powered (default) or free (no speed control at all)")
    g.add_argument("--drive-torque", type=finite_float, default=None, metavar="NM",
                   help="constant torque while the speed is free, N m (negative brakes; implies --spin-down)")
    g.add_argument("--windage", type=finite_float, default=None, metavar="CW",
                   help="windage drag c_w Omega^2, c_w in N m s^2 (implies --spin-down)")
    g.add_argument("--rolling-tdb", action="store_true",
                   help="rolling-element TDBs: inner race with inertia and drag spins up on contact (defaults for "
                        "each journal, see docs/rotor-file.md)")
    g.add_argument("--amplifier", choices=["ideal", "pi"], default=None,
                   help="power amplifier per axis, L di/dt = v - R i, |v| <= V_dc: ideal tracking within the voltage "
                        "limit, or a PI current loop")
    g.add_argument("--bus-voltage", type=finite_float, default=None, metavar="V", help="amplifier bus voltage, V (default 300)")
    g.add_argument("--coil-inductance", type=finite_float, default=None, metavar="H",
                   help="coil inductance, H (default k_i^2/(2 k_s): 36 mH for the paper)")
    g.add_argument("--coil-resistance", type=finite_float, default=None, metavar="OHM", help="coil resistance, ohm (default 0.5)")
    g.add_argument("--current-bandwidth-hz", type=finite_float, default=None, metavar="HZ",
                   help="PI current-loop bandwidth, Hz (default 2000; with --amplifier pi)")


def effects_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of the effects set on the command line (nothing for the defaults)."""
    effects: dict[str, Any] = {}
    if args.spin_down or args.spin_drive is not None or args.drive_torque is not None or args.windage is not None:
        effects["spin_down"] = True
    if args.windage is not None:
        cli_checks.check_nonnegative(args.windage, "--windage", "a windage coefficient", "N m s^2")
    for key in ("spin_drive", "drive_torque", "windage", "amplifier", "bus_voltage", "coil_inductance", "coil_resistance",
                "current_bandwidth_hz"):
        value = getattr(args, key)
        if value is not None:
            effects[key] = value
    for key, flag, what, unit in (("bus_voltage", "--bus-voltage", "a bus voltage", "V"),
                                  ("coil_inductance", "--coil-inductance", "an inductance", "H"),
                                  ("current_bandwidth_hz", "--current-bandwidth-hz", "a bandwidth", "Hz")):
        if key in effects:
            cli_checks.check_positive(effects[key], flag, what, unit)
    if "coil_resistance" in effects:
        cli_checks.check_nonnegative(effects["coil_resistance"], "--coil-resistance", "a resistance", "ohm")
    if args.current_bandwidth_hz is not None and args.amplifier != "pi":
        raise ValueError("--current-bandwidth-hz: only with --amplifier pi")
    if args.rolling_tdb:
        effects["rolling_tdb"] = True
    if getattr(args, "integrator", "hht") != "hht":
        effects["integrator"] = args.integrator   # (not an effect, but passed the same way)
    return effects


def format_spin(spin: dict[str, float] | None) -> list[str]:
    """Table lines of the speed history (nothing at constant speed)."""
    if spin is None:
        return []
    return [f"spin: {spin['initial_speed_hz']:.3f} Hz at the power loss -> {spin['final_speed_hz']:.3f} Hz at the end "
            f"(lost {spin['speed_lost_hz']:.3f} Hz, mean {spin['mean_deceleration_hz_s']:.2f} Hz/s; I_p "
            f"{spin['polar_inertia_kg_m2']:.3f} kg m^2; friction dissipated {spin['friction_energy_j'] / 1e3:.2f} kJ)"]


def add_parser(sub: Any, rotor_help: str, finite_float: Callable[[str], float], missing: type[Exception]) -> None:
    p = sub.add_parser(
        "drop",
        help="levitate on static currents, cut AMB power at t = 0, simulate the fall onto the TDBs",
        description=(
            "Rotor drop: the rotor starts levitated at the centre on static AMB currents, spinning at "
            "--speed-hz; AMB power is cut at t = 0 and the fall and bouncing on the touchdown bearings "
            "are simulated. Reports per TDB the peak force (magnitude, x, y) and impacts above 10 kN."
        ),
    )
    p.add_argument("rotor", metavar="ROTOR_OR_PRESET", nargs="?", default="paper", help=rotor_help + " (default paper)")
    p.add_argument("--speed-hz", type=finite_float, default=50.0,
                   help=f"spin speed in Hz, 0 to {cli_checks.MAX_SPEED_HZ:g} (default 50; a warning above "
                        f"{cli_checks.WARN_SPEED_HZ:.0f} Hz, see README)")
    p.add_argument("--unbalance-gmm", type=finite_float, default=0.0, help="unbalance at the rotor file's [unbalance] node, g mm (default 0)")
    p.add_argument("--phase-deg", type=finite_float, default=0.0, help="unbalance phase in degrees (default 0)")
    p.add_argument("--duration", type=finite_float, default=0.5, help="simulated time after the power loss, s (default 0.5)")
    p.add_argument("--model", choices=["reduced", "full"], default="reduced",
                   help="reduced (Craig-Bampton, fixed substeps; default) or full (full-order FE, adaptive)")
    add_integrator_flag(p)
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--plot", metavar="DIR", default=None, help="write orbit and force plots into DIR (needs matplotlib)")
    add_effect_flags(p, finite_float)
    p.set_defaults(func=lambda args: run(args, missing))


def run(args: argparse.Namespace, missing: type[Exception]) -> int:
    from rotor_gym import Rotor, drop

    cli_checks.check_speed(args.speed_hz)
    cli_checks.check_nonnegative(args.unbalance_gmm, "--unbalance-gmm", "an unbalance", "g mm")
    cli_checks.check_positive(args.duration, "--duration")
    cli_checks.check_spin(args.speed_hz, model=args.model)
    effects = effects_from_args(args)
    if args.plot is not None:
        if importlib.util.find_spec("matplotlib") is None:
            raise missing(MATPLOTLIB_HINT)
        cli_checks.check_output_dir(args.plot, "--plot")
    rotor = Rotor.load(args.rotor)
    result = drop(rotor, speed_hz=args.speed_hz, unbalance_gmm=args.unbalance_gmm, phase_deg=args.phase_deg,
                  duration=args.duration, model=args.model, **effects)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(format_table(rotor, args, result))
    if args.plot is not None:
        for path in plot_drop(rotor, result, Path(args.plot)):
            if not args.json:
                print(f"wrote {path}")
    return 1 if result.diverged else 0


def format_table(rotor: Any, args: argparse.Namespace, result: Any) -> str:
    lines = [
        f"rotor drop: {rotor.name}, {args.speed_hz:g} Hz, unbalance {args.unbalance_gmm:g} g mm at {args.phase_deg:g} deg, "
        f"{result.model} model",
        f"{'TDB':<10} {'peak |F| [kN]':>14} {'peak Fx [kN]':>13} {'peak Fy [kN]':>13} {'impacts >10 kN':>15}",
    ]
    for name, t in result.tdb.items():
        lines.append(f"{name:<10} {t['peak_force_n'] / 1e3:14.2f} {t['peak_fx_n'] / 1e3:13.2f} "
                     f"{t['peak_fy_n'] / 1e3:13.2f} {t['impacts_over_10kn']:15d}")
    for name, t in result.tdb.items():
        if t.get("final_race_speed_hz") is not None:
            lines.append(f"{name:<10} race speed at the end {t['final_race_speed_hz']:.2f} Hz")
    lines += format_spin(result.spin)
    rate = result.simulated_time_s / result.wall_time_s if result.wall_time_s > 0 else math.inf
    lines.append(f"simulated {result.simulated_time_s:.3f} s in {result.wall_time_s:.2f} s wall "
                 f"({rate:.2f}x real time, {result.steps} steps)")
    if result.diverged:
        lines.append(f"DIVERGED: {result.diverged}")
    return "\n".join(lines)


def plot_drop(rotor: Any, result: Any, directory: Path) -> list[Path]:
    """Orbits inside the clearance circles, and force magnitude vs time, per TDB."""
    import numpy as np
    from matplotlib.figure import Figure

    directory.mkdir(parents=True, exist_ok=True)
    tdbs = rotor.tdbs
    trace = result.trace
    fig = Figure(figsize=(4.0 * len(tdbs), 4.2), layout="constrained")
    axes = fig.subplots(1, len(tdbs), squeeze=False)[0]
    circle = np.linspace(0.0, 2.0 * np.pi, 361)
    for ax, tdb, x, y in zip(axes, tdbs, trace["tdb_x_m"].T, trace["tdb_y_m"].T):
        c_mm = tdb["clearance"] * 1e3
        ax.plot(c_mm * np.cos(circle), c_mm * np.sin(circle), "k-", lw=1.0, label="clearance")
        ax.plot(np.asarray(x) * 1e3, np.asarray(y) * 1e3, lw=0.6)
        ax.set_aspect("equal")
        ax.set_title(tdb["name"])
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"Orbits at the TDBs: {rotor.name}")
    orbit = directory / "orbits.png"
    fig.savefig(orbit, dpi=150)

    fig = Figure(figsize=(9.0, 2.4 * len(tdbs)), layout="constrained")
    axes = fig.subplots(len(tdbs), 1, sharex=True, squeeze=False)[:, 0]
    t = np.asarray(trace["time_s"])
    for ax, tdb, f in zip(axes, tdbs, np.hypot(trace["tdb_fx_n"], trace["tdb_fy_n"]).T):
        ax.plot(t, np.asarray(f) / 1e3, lw=0.7)
        ax.axhline(10.0, color="0.5", ls=":", lw=0.8)
        ax.set_ylabel(f"{tdb['name']}\n|F| [kN]")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time after power loss [s]")
    fig.suptitle("TDB reaction forces (sampled once per control period)")
    forces = directory / "forces.png"
    fig.savefig(forces, dpi=150)
    return [orbit, forces]
