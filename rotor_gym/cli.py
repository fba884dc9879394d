"""The ``rotor-gym`` command line.

Subcommands::

    rotor-gym modal    ROTOR_OR_PRESET [--speed-hz S] [--modes N] [--json]
    rotor-gym campbell ROTOR_OR_PRESET [--speeds-hz 0,50,100 | --max-speed-hz F --n-speeds N]
                                       [--modes N] [--json] [--plot FILE.png]
    rotor-gym drop     [ROTOR_OR_PRESET] [--speed-hz 50] [--unbalance-gmm 0] [--phase-deg 0]
                                       [--duration 0.5] [--model reduced|full] [--json] [--plot DIR]
    rotor-gym lqr      [ROTOR_OR_PRESET] [--speed-hz 0] [--json]
    rotor-gym levitate [ROTOR_OR_PRESET] [--speed-hz 0] [--duration 0.5] [--json] [--plot DIR]
    rotor-gym dropdown [ROTOR_OR_PRESET] [--speed-hz 50] [--unbalance-gmm 0] [--phase-deg 0] [--duration 1.0]
                                       [--json] [--plot DIR]
    rotor-gym sweep    [ROTOR_OR_PRESET] [--speeds-hz 50,100,150] [--phases 16] [--unbalance-gmm 500]
                                       [--duration 1.0] [--csv F] [--json] [--plot DIR]
    rotor-gym bench    [--quick] [--json] ...
    rotor-gym convergence [--quick] [--out DIR] [--cache FILE] [--choice MODES SUBSTEPS]

``ROTOR_OR_PRESET`` is the name of a shipped preset (``rotor-gym modal paper``) or a path to a
rotor TOML file: a bare name (no path separator, no ``.toml`` suffix) is always a preset, even if a
file or folder of that name exists; a file needs a ``.toml`` suffix or a separator (``./paper.toml``);
see ``Rotor.load``.

Exit codes: 0 success; 1 a missing optional dependency (matplotlib for ``--plot``);
2 bad input (unreadable or malformed rotor file, unknown preset, bad option values).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
from pathlib import Path
from typing import Any, Sequence

from rotor_gym import bench, cli_checks, convergence, drop_command, study_commands
from rotor_gym._core import RotorGymError

#: Default Campbell speeds [Hz] when neither --speeds-hz nor --max-speed-hz is given.
DEFAULT_CAMPBELL_SPEEDS_HZ = (0.0, 50.0, 100.0, 150.0)
#: Default number of speeds for --max-speed-hz.
DEFAULT_N_SPEEDS = 11

MATPLOTLIB_HINT = "install matplotlib (pip install 'rotor_gym[plot]')"

_WHIRL_LETTER = {"forward": "F", "backward": "B", "mixed": "M", "none": "-"}


class MissingDependencyError(RuntimeError):
    """An optional dependency needed for the requested output is not installed."""


# ----------------------------------------------------------------------------- argument parsing


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _speed_list(text: str) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    if not parts or any(p == "" for p in parts):
        raise argparse.ArgumentTypeError(
            f"expected a comma-separated list of speeds in Hz (e.g. 0,50,100), got {text!r}"
        )
    return [_finite_float(p) for p in parts]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rotor-gym",
        description="Flexible rotor on active magnetic bearings with touchdown bearings: FE model, modal analysis, drop simulation.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    rotor_help = ("preset name (paper, ross-example, uniform-beam) or rotor file path; a bare name is always a "
                  "preset, a file needs a .toml suffix or a path separator (./my-rotor.toml)")

    modal = sub.add_parser(
        "modal",
        help="damped natural frequencies, damping ratios and whirl at one speed",
        description=(
            "Damped gyroscopic modal analysis (shaft, discs, Rayleigh damping and [[support]] "
            "springs; AMBs are not included) at one rotor speed."
        ),
    )
    modal.add_argument("rotor", metavar="ROTOR_OR_PRESET", help=rotor_help)
    modal.add_argument("--speed-hz", type=_finite_float, default=0.0, help="rotor speed in Hz, >= 0 (default 0)")
    modal.add_argument("--modes", type=_positive_int, default=8, help="number of modes (default 8)")
    modal.add_argument("--json", action="store_true", help="print ModalResult.to_dict() as JSON")
    modal.set_defaults(func=_cmd_modal)

    campbell = sub.add_parser(
        "campbell",
        help="damped frequencies over a list of speeds (Campbell diagram)",
        description="Damped gyroscopic modal analysis over a list of rotor speeds.",
    )
    campbell.add_argument("rotor", metavar="ROTOR_OR_PRESET", help=rotor_help)
    speeds = campbell.add_mutually_exclusive_group()
    speeds.add_argument(
        "--speeds-hz",
        type=_speed_list,
        default=None,
        help="comma-separated speeds in Hz (default 0,50,100,150)",
    )
    speeds.add_argument(
        "--max-speed-hz",
        type=_finite_float,
        default=None,
        help="evenly spaced speeds from 0 to this speed in Hz (with --n-speeds)",
    )
    campbell.add_argument(
        "--n-speeds",
        type=_positive_int,
        default=None,
        help=f"number of speeds with --max-speed-hz (default {DEFAULT_N_SPEEDS})",
    )
    campbell.add_argument("--modes", type=_positive_int, default=8, help="number of modes per speed (default 8)")
    campbell.add_argument("--json", action="store_true", help='print {"speeds_hz": [...], "results": [...]} as JSON')
    campbell.add_argument("--plot", metavar="FILE.png", default=None,
                          help="write the Campbell diagram to exactly this file (format from the suffix, PNG if none; needs matplotlib)")
    campbell.set_defaults(func=_cmd_campbell)

    drop_command.add_parser(sub, rotor_help, _finite_float, MissingDependencyError)
    study_commands.add_parsers(sub, rotor_help, _finite_float, _positive_int, _speed_list, MissingDependencyError)
    bench.add_parser(sub)
    convergence.add_parser(sub, MissingDependencyError)
    return parser


def _campbell_speeds(args: argparse.Namespace) -> list[float]:
    if args.max_speed_hz is None:
        if args.n_speeds is not None:
            raise ValueError("--n-speeds needs --max-speed-hz")
        if args.speeds_hz is not None:
            cli_checks.check_speed(args.speeds_hz, "--speeds-hz")
        return list(args.speeds_hz) if args.speeds_hz is not None else list(DEFAULT_CAMPBELL_SPEEDS_HZ)
    n_speeds = DEFAULT_N_SPEEDS if args.n_speeds is None else args.n_speeds
    if n_speeds < 2:
        raise ValueError(f"--n-speeds: expected at least 2 speeds from 0 to --max-speed-hz, got {n_speeds}")
    if args.max_speed_hz <= 0.0:
        raise ValueError(f"--max-speed-hz: expected a positive speed in Hz, got {args.max_speed_hz}")
    step = args.max_speed_hz / (n_speeds - 1)
    return [i * step for i in range(n_speeds - 1)] + [args.max_speed_hz]


# ----------------------------------------------------------------------------- output helpers


def _json_default(value: Any) -> Any:
    """Make numpy scalars/arrays JSON serialisable (``json.dumps(default=...)``)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


def _dumps(data: Any) -> str:
    return json.dumps(data, indent=2, default=_json_default)


def _mode_rows(modes: Sequence[Any], first_number: int = 1) -> list[str]:
    rows = []
    for number, mode in enumerate(modes, start=first_number):
        rows.append(
            f"{number:>4}  {mode.frequency_hz:>14.4f}  {mode.damped_frequency_hz:>14.4f}  "
            f"{mode.damping_ratio:>13.6f}  {mode.whirl:<8}"
        )
    return rows


_MODE_HEADER = f"{'mode':>4}  {'natural [Hz]':>14}  {'damped [Hz]':>14}  {'damping ratio':>13}  {'whirl':<8}"


def format_modal_table(rotor: Any, result: Any) -> str:
    """Readable table of one ModalResult: flexible modes, then rigid-body and overdamped modes."""
    lines = [
        f"rotor {rotor.name!r}: {rotor.n_elements} elements, {rotor.n_nodes} nodes, {rotor.n_dof} DoF",
        f"damped modal analysis at {result.speed_hz:g} Hz ({result.speed_hz * 60.0:g} rpm)",
        "",
        _MODE_HEADER,
        "-" * len(_MODE_HEADER),
    ]
    lines += _mode_rows(result.modes) or ["  (no modes)"]
    for title, modes in (("rigid-body modes", result.rigid_body), ("overdamped modes", result.overdamped)):
        lines += ["", f"{title} ({len(modes)}):"]
        if modes:
            lines += [_MODE_HEADER, "-" * len(_MODE_HEADER)] + _mode_rows(modes)
        else:
            lines.append("  none")
    return "\n".join(lines)


def format_campbell_table(rotor: Any, result: Any) -> str:
    """Damped frequency [Hz] of each mode (columns) per speed (rows), with a whirl letter."""
    n_columns = max((len(r.modes) for r in result.results), default=0)
    cell = 13
    header = f"{'speed [Hz]':>10} " + "".join(f"{'mode ' + str(k + 1):>{cell}}" for k in range(n_columns))
    lines = [
        f"rotor {rotor.name!r}: damped frequencies [Hz] per speed "
        "(F forward, B backward, M mixed, - none/zero speed)",
        "",
        header,
        "-" * len(header),
    ]
    for speed, modal in zip(result.speeds_hz, result.results):
        cells = []
        for k in range(n_columns):
            if k < len(modal.modes):
                mode = modal.modes[k]
                cells.append(f"{mode.damped_frequency_hz:>{cell - 2}.3f} {_WHIRL_LETTER.get(mode.whirl, '?')}")
            else:
                cells.append(f"{'':>{cell}}")
        lines.append(f"{float(speed):>10.3f} " + "".join(cells))
    n_rigid = sum(len(r.rigid_body) for r in result.results)
    n_over = sum(len(r.overdamped) for r in result.results)
    if n_rigid or n_over:
        lines += [
            "",
            f"not shown: {n_rigid} rigid-body and {n_over} overdamped modes over all speeds "
            "(see --json or `rotor-gym modal --speed-hz S`)",
        ]
    return "\n".join(lines)


def _whirl_tracks(result: Any) -> tuple[list[list[float]], list[list[float]], list[tuple[float, float]]]:
    """Split each speed's modes into forward and backward branches for plotting.

    At zero speed the whirl is undefined ("none") and each x/y pair appears twice: the
    ascending "none" modes are dealt alternately to the backward and forward branches so that
    each pair starts both of its branches. "mixed" modes are returned as loose points.
    """
    forward: list[list[float]] = []
    backward: list[list[float]] = []
    loose: list[tuple[float, float]] = []
    for speed, modal in zip(result.speeds_hz, result.results):
        f_speed: list[float] = []
        b_speed: list[float] = []
        unassigned = 0
        for mode in modal.modes:
            if mode.whirl == "forward":
                f_speed.append(mode.damped_frequency_hz)
            elif mode.whirl == "backward":
                b_speed.append(mode.damped_frequency_hz)
            elif mode.whirl == "none":
                (b_speed if unassigned % 2 == 0 else f_speed).append(mode.damped_frequency_hz)
                unassigned += 1
            else:
                loose.append((float(speed), mode.damped_frequency_hz))
        forward.append(sorted(f_speed))
        backward.append(sorted(b_speed))
    return forward, backward, loose


def plot_campbell(rotor: Any, result: Any, path: str | Path) -> Path:
    """Write the Campbell diagram: forward whirl solid, backward dashed, 1x synchronous line."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise MissingDependencyError(MATPLOTLIB_HINT) from None

    speeds = [float(s) for s in result.speeds_hz]
    forward, backward, loose = _whirl_tracks(result)

    fig = Figure(figsize=(9.0, 5.5), layout="constrained")
    ax = fig.subplots()
    y_max = 0.0
    for branches, style in ((forward, "-"), (backward, "--")):
        n_tracks = min((len(b) for b in branches), default=0)
        for k in range(n_tracks):
            values = [b[k] for b in branches]
            y_max = max(y_max, max(values))
            ax.plot(speeds, values, style, color=f"C{k % 10}")
        # Modes that do not exist at every speed (e.g. a mode leaving the requested range).
        extra = [(s, f) for s, b in zip(speeds, branches) for f in b[n_tracks:]]
        if extra:
            ax.plot([s for s, _ in extra], [f for _, f in extra], "o" if style == "-" else "x",
                    color="0.5", markersize=3, linestyle="none")
    ax.plot([], [], "-", color="0.2", label="forward whirl")
    ax.plot([], [], "--", color="0.2", label="backward whirl")
    if loose:
        ax.plot([s for s, _ in loose], [f for _, f in loose], "s", color="0.3", markersize=3,
                linestyle="none", label="mixed whirl")
    if y_max <= 0.0:
        y_max = max(speeds + [1.0])
    s_max = max(speeds + [1e-9])
    ax.plot([0.0, s_max], [0.0, s_max], ":", color="k", label="1x (synchronous)")
    ax.set_xlim(min(speeds + [0.0]), s_max if s_max > 0 else 1.0)
    ax.set_ylim(0.0, 1.05 * y_max)
    ax.set_xlabel("rotor speed [Hz]")
    ax.set_ylabel("damped natural frequency [Hz]")
    ax.set_title(f"Campbell diagram: {rotor.name}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    out = Path(path)
    # An explicit format makes matplotlib write exactly `out` (without it, a name without a
    # suffix would get ".png" appended and the reported path would be wrong).
    fig.savefig(out, dpi=150, format=_plot_format(out))
    return out


def _plot_format(path: Path) -> str:
    """Image format from the file suffix (PNG without one); ValueError for an unknown suffix."""
    suffix = path.suffix.lower().lstrip(".")
    if not suffix:
        return "png"
    from matplotlib.figure import Figure

    supported = sorted(Figure().canvas.get_supported_filetypes())
    if suffix not in supported:
        raise ValueError(f"--plot: expected a file name ending in one of .{', .'.join(supported)} (or no suffix for "
                         f"PNG), got {str(path)!r}")
    return suffix


# ----------------------------------------------------------------------------- commands


def _load_rotor(spec: str) -> Any:
    from rotor_gym import Rotor

    return Rotor.load(spec)


def _cmd_modal(args: argparse.Namespace) -> int:
    cli_checks.check_speed(args.speed_hz)
    rotor = _load_rotor(args.rotor)
    result = rotor.modal(speed_hz=args.speed_hz, modes=args.modes)
    if args.json:
        print(_dumps(result.to_dict()))
    else:
        print(format_modal_table(rotor, result))
    return 0


def _cmd_campbell(args: argparse.Namespace) -> int:
    speeds = _campbell_speeds(args)
    # Fail before the computation if the plot cannot be drawn or written.
    if args.plot is not None:
        if importlib.util.find_spec("matplotlib") is None:
            raise MissingDependencyError(MATPLOTLIB_HINT)
        cli_checks.check_output_file(args.plot, "--plot")
        _plot_format(Path(args.plot))
    rotor = _load_rotor(args.rotor)
    result = rotor.campbell(speeds, modes=args.modes)
    if args.json:
        data = {
            "speeds_hz": [float(s) for s in result.speeds_hz],
            "results": [modal.to_dict() for modal in result.results],
        }
        print(_dumps(data))
    else:
        print(format_campbell_table(rotor, result))
    if args.plot is not None:
        out = plot_campbell(rotor, result, args.plot)
        print(f"wrote {out}", file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (``rotor-gym`` console script and ``python -m rotor_gym``)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or usage error (2)
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    try:
        return args.func(args)
    except MissingDependencyError as exc:
        print(f"rotor-gym: error: {exc}", file=sys.stderr)
        return 1
    except (ValueError, OSError, RotorGymError) as exc:  # RotorFileError is a ValueError; FileNotFoundError an OSError
        print(f"rotor-gym: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
