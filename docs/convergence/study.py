#!/usr/bin/env python
"""Convergence study of the rotor drop (issue 3, item 7): full-order reference vs tolerance,
Craig-Bampton reduced model vs modes and substeps, the four paper cases, unbalance-phase
statistics in the chaotic regime, a growth check of the TDB forces, and the cost.

    python docs/convergence/study.py            # the study of docs/convergence.md (~16 min, 1 core)
    python docs/convergence/study.py --quick    # smoke run: short drops, few phases (~1 min)
    python docs/convergence/study.py --cache C.pkl --choice 32 10   # tables for a given reduced configuration

Writes ``results.json`` (the numbers of every table in docs/convergence.md) and the figures ``*.png``
next to this file (``--quick``: into ``--out``, default a temporary directory, so a smoke run
never overwrites the study). Prints the markdown tables of docs/convergence.md.
Simulations run one at a time (the machine is shared); ``--cache FILE`` pickles every run so
that figures and tables can be redone without simulating again.

Definitions
-----------
* peak force: max over every integration step of |F| at a TDB (the simulator's own statistic);
  impacts: rising crossings of 10 kN, re-armed below 5 kN (simulator's count).
* |dr|(t): distance between the two models' rotor centres at a TDB node, from the traces
  sampled once per control period (1e-4 s); max over the three TDBs.
* separation time: first sample with |dr| > 2 um (1 % of the 0.2 mm clearance).
* deterministic window of a case: separation time of the full model at the reference tolerance
  vs the next tighter tolerance. Inside it the reference trajectory is itself converged, so a
  model-vs-reference difference there is a trajectory-level error; beyond it only statistics
  (distributions over unbalance phases) can be compared.
* window peaks: peak force per TDB over [0, window] from separate drops of that duration
  (same deterministic start, so they are exact prefixes of the long runs).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import rotor_gym as rg

HERE = Path(__file__).resolve().parent
TDBS = ["TDB-CD1", "TDB-CD2", "TDB-ES"]
CLEARANCE = 2.0e-4  # m, all three TDBs of the paper preset
SEP_THRESHOLD = 0.01 * CLEARANCE  # m, 2 um
CASES = [(50.0, 0.0), (50.0, 500.0), (150.0, 0.0), (150.0, 500.0)]  # (Hz, g mm), phase 0


class Config:
    def __init__(self, quick: bool):
        self.quick = quick
        self.duration = 0.1 if quick else 0.5          # s, every drop unless stated
        self.tolerances = [1e-8, 1e-9, 1e-10] if quick else [1e-8, 1e-9, 1e-10, 1e-11]
        self.ref_tol = 1e-10 if quick else 1e-11       # full-model reference (chosen in the doc)
        self.check_tol = self.ref_tol / 10              # one decade tighter: defines the window
        self.check_duration = {(50.0, 0.0): self.duration}  # 1e-12 runs: full length at 50 Hz/0,
        self.check_duration_default = 0.1 if quick else 0.2  # else long enough to see separation
        self.modes = [8, 16, 32] if quick else [8, 16, 24, 32, 48]
        self.substeps = [5, 10, 20] if quick else [5, 10, 20, 40]
        self.phases = [0.0, 90.0, 180.0, 270.0] if quick else [22.5 * k for k in range(16)]
        self.sweep_second_tol = None if quick else 1e-10  # second full ensemble at 150 Hz
        self.growth_duration = 0.2 if quick else 1.0
        self.repeats = 1 if quick else 3
        self.full_escalation_check = False  # --full-escalation-check
        self.choice = None  # --choice MODES SUBSTEPS: override the automatic choice (None: automatic)
        self.robust_grid = [(16, 10), (32, 10)] if quick else [(16, 10), (24, 10), (32, 5), (32, 10), (32, 20),
                                                                (48, 10), (48, 20)]


# ----------------------------------------------------------------------------------------
# running and caching
# ----------------------------------------------------------------------------------------

ROTOR = rg.Rotor.preset("paper")
CACHE: dict = {}


def key_of(speed, unb, phase, duration, model, modes=16, substeps=10, tol=1e-9):
    if model == "full":
        return ("full", speed, unb, phase, round(duration, 6), tol)
    return ("reduced", speed, unb, phase, round(duration, 6), modes, substeps)


def variant_rotor(**tdb):
    """The paper preset with every TDB's entries in `tdb` replaced (e.g. friction_dynamic=0.3)."""
    text = rg.Rotor.preset_path("paper").read_text()
    lines = []
    for line in text.splitlines():
        name = line.split("=")[0].strip()
        if name in tdb and "=" in line:
            line = f"{name} = {tdb[name]!r}"
        lines.append(line)
    return rg.Rotor.from_toml_str("\n".join(lines), source="paper-variant")


def run(speed, unb, phase, duration, model, modes=16, substeps=10, tol=1e-9, fresh=False, variant=None):
    """One drop (cached). Returns a dict: tdb metrics, steps, wall time, traces as arrays.
    variant: None (paper preset) or a dict of TDB entries to override (see variant_rotor)."""
    key = key_of(speed, unb, phase, duration, model, modes, substeps, tol)
    if variant:
        key = key + tuple(sorted(variant.items()))
    if key in CACHE and not fresh:
        return CACHE[key]
    d = rg.drop(variant_rotor(**variant) if variant else ROTOR, speed_hz=speed, unbalance_gmm=unb, phase_deg=phase, duration=duration, model=model,
                modes=modes, substeps=substeps, tolerance=tol)
    tr = d.trace
    out = {
        "tdb": {k: dict(v) for k, v in d.tdb.items()},
        "steps": d.steps, "wall_time_s": d.wall_time_s, "diverged": d.diverged,
        "simulated_time_s": d.simulated_time_s,
        "t": np.asarray(tr["time_s"]), "x": np.asarray(tr["tdb_x_m"]).T, "y": np.asarray(tr["tdb_y_m"]).T,
        "f": np.hypot(tr["tdb_fx_n"], tr["tdb_fy_n"]).T,
    }
    label = f"full tol={tol:g}" if model == "full" else f"reduced modes={modes} substeps={substeps}"
    if variant:
        label += f" {variant}"
    print(f"  [{time.strftime('%H:%M:%S')}] {speed:g} Hz {unb:g} gmm {phase:g} deg {duration:g} s {label}: "
          f"wall {d.wall_time_s:.2f} s, steps {d.steps}, peaks "
          + ", ".join(f"{d.tdb[n]['peak_force_n'] / 1e3:.2f}" for n in TDBS) + " kN, impacts "
          + "/".join(str(d.tdb[n]["impacts_over_10kn"]) for n in TDBS)
          + (f", DIVERGED: {d.diverged}" if d.diverged else ""), flush=True)
    if not fresh:
        CACHE[key] = out
    return out


def full(speed, unb, phase, duration, tol):
    return run(speed, unb, phase, duration, "full", tol=tol)


def red(speed, unb, phase, duration, modes, substeps):
    return run(speed, unb, phase, duration, "reduced", modes=modes, substeps=substeps)


# ----------------------------------------------------------------------------------------
# metrics
# ----------------------------------------------------------------------------------------

def peaks(r):
    return [r["tdb"][n]["peak_force_n"] for n in TDBS]


def impacts(r):
    return [r["tdb"][n]["impacts_over_10kn"] for n in TDBS]


def rel_err(a, b):
    """Per-TDB relative difference (a - b) / b in %."""
    return [100.0 * (x - y) / y for x, y in zip(peaks(a), peaks(b))]


def dr_series(a, b):
    """|dr|(t), max over the TDBs, on the common samples."""
    n = min(len(a["t"]), len(b["t"]))
    dr = np.hypot(a["x"][:, :n] - b["x"][:, :n], a["y"][:, :n] - b["y"][:, :n])
    return a["t"][:n], dr.max(axis=0)


def separation_time(a, b, threshold=SEP_THRESHOLD):
    """First time |dr| > threshold (None if never within the common length)."""
    t, dr = dr_series(a, b)
    idx = np.nonzero(dr > threshold)[0]
    return float(t[idx[0]]) if len(idx) else None


def divergence_rate(a, b, t_min=0.005, dr_max=50e-6):
    """Exponential growth rate (1/s) of |dr|: least-squares slope of ln|dr| over
    t_min <= t <= first time |dr| > dr_max (None if |dr| never grows past 10x its value at t_min)."""
    t, dr = dr_series(a, b)
    big = np.nonzero(dr > dr_max)[0]
    t_end = t[big[0]] if len(big) else t[-1]
    m = (t >= t_min) & (t <= t_end) & (dr > 0)
    if m.sum() < 10:
        return None
    slope = np.polyfit(t[m], np.log(dr[m]), 1)[0]
    return float(slope)


def orbit_diff(a, b, window):
    """Max and RMS of |dr| (um) over t <= window."""
    t, dr = dr_series(a, b)
    m = t <= window + 1e-12
    return float(dr[m].max() * 1e6), float(np.sqrt(np.mean(dr[m] ** 2)) * 1e6)


def summary(r):
    return {"peak_force_n": dict(zip(TDBS, peaks(r))), "impacts": dict(zip(TDBS, impacts(r))),
            "peak_fx_n": {n: r["tdb"][n]["peak_fx_n"] for n in TDBS},
            "peak_fy_n": {n: r["tdb"][n]["peak_fy_n"] for n in TDBS},
            "steps": r["steps"], "wall_time_s": r["wall_time_s"], "diverged": r["diverged"]}


def stats3(values):
    v = np.asarray(values, dtype=float)
    return {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max()),
            "mean": float(v.mean())}


def passes(a, ref, tol_pct=2.0):
    """Acceptance of issue 3: every TDB peak within tol_pct % and equal impact counts."""
    return all(abs(e) <= tol_pct for e in rel_err(a, ref)) and impacts(a) == impacts(ref)


def fmt_time(t):
    return "never" if t is None else f"{1e3 * t:.1f} ms"


# ----------------------------------------------------------------------------------------
# growth check: Simulation API, per control period, with sliding velocity
# ----------------------------------------------------------------------------------------

def growth_run(speed, unb, phase, duration, modes, substeps):
    key = ("growth", speed, unb, phase, duration, modes, substeps)
    if key in CACHE:
        return CACHE[key]
    t0 = time.perf_counter()
    sim = rg.Simulation(ROTOR, speed_hz=speed, model="reduced", modes=modes, substeps=substeps,
                        unbalance_gmm=unb, phase_deg=phase)
    sim.levitate_static()
    sim.fault = "power_loss"
    nodes = [t["node"] for t in ROTOR.tdbs]
    n = int(round(duration / 1e-4))
    rec = {k: np.zeros((3, n + 1)) for k in ("x", "y", "f", "pen", "vr", "fric", "fcn")}
    t = np.zeros(n + 1)

    def sample(i):
        q, _ = sim.state()
        t[i] = sim.time
        for j, f in enumerate(sim.tdb_forces()):
            rec["x"][j, i] = q[4 * nodes[j]]
            rec["y"][j, i] = q[4 * nodes[j] + 1]
            rec["f"][j, i] = np.hypot(f["fx"], f["fy"])
            rec["pen"][j, i] = f["penetration"]
            rec["vr"][j, i] = f["sliding_velocity"]
            rec["fric"][j, i] = f["friction"]
            rec["fcn"][j, i] = f["contact_normal"]

    sample(0)
    for i in range(1, n + 1):
        sim.step(1)
        sample(i)
    out = {"t": t, **rec, "wall_time_s": time.perf_counter() - t0}
    print(f"  [{time.strftime('%H:%M:%S')}] growth run {speed:g} Hz {unb:g} gmm {duration:g} s reduced "
          f"{modes}/{substeps}: {out['wall_time_s']:.1f} s (Python loop)", flush=True)
    CACHE[key] = out
    return out


def whirl_metrics(x, y, t, vr=None, pen=None, spin_hz=150.0, radius=0.05, t_from=0.0):
    """Whirl of an orbit: mean angular velocity of the rotor centre (rad/s, + = forward, i.e.
    with the spin from +x to +y), over contact samples and overall after t_from; sliding."""
    phi = np.arctan2(y, x)
    dphi = np.angle(np.exp(1j * np.diff(phi)))
    dt = np.diff(t)
    w = dphi / dt
    r = np.hypot(x, y)
    m = (t[1:] >= t_from)
    contact = m & (r[1:] > CLEARANCE)
    out = {
        "net_revolutions": float(dphi[m].sum() / (2 * np.pi)),
        "mean_whirl_hz_overall": float(dphi[m].sum() / (2 * np.pi) / (t[-1] - t_from)),
        "mean_whirl_hz_in_contact": float(w[contact].mean() / (2 * np.pi)) if contact.any() else None,
        "fraction_forward_in_contact": float(np.mean(w[contact] > 0)) if contact.any() else None,
        "contact_fraction": float(contact.sum() / m.sum()),
        "max_radius_um": float(r.max() * 1e6),
    }
    if vr is not None:
        c = (pen[1:] > 0) & m
        v = vr[1:][c]
        spin_surface = 2 * np.pi * spin_hz * radius
        out.update({
            "spin_surface_speed_m_s": spin_surface,
            "sliding_velocity_min_m_s": float(v.min()) if len(v) else None,
            "sliding_velocity_median_m_s": float(np.median(v)) if len(v) else None,
            "whirl_surface_speed_max_m_s": float(np.abs(v - spin_surface).max()) if len(v) else None,
            "fraction_contact_sliding_over_10vg": float(np.mean(np.abs(v) > 0.1)) if len(v) else None,
        })
    return out


def envelope(t, f, bin_s=0.01):
    """Max |F| per bin (s) -> (bin centres, max)."""
    nb = int(np.ceil((t[-1] - t[0]) / bin_s))
    idx = np.minimum(((t - t[0]) / bin_s).astype(int), nb - 1)
    env = np.zeros((f.shape[0], nb))
    for j in range(f.shape[0]):
        np.maximum.at(env[j], idx, f[j])
    return t[0] + (np.arange(nb) + 0.5) * bin_s, env


# ----------------------------------------------------------------------------------------
# the study
# ----------------------------------------------------------------------------------------

def study(cfg: Config):
    R: dict = {"config": {k: v for k, v in vars(cfg).items() if k != "check_duration"},
               "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                           "loadavg_start": os.getloadavg()}}
    D = cfg.duration
    R["config"]["sep_threshold_m"] = SEP_THRESHOLD

    # 1. full model vs tolerance -----------------------------------------------------------
    print("1. full-model tolerance convergence", flush=True)
    R["tolerance"] = {}
    for case in [(50.0, 0.0), (150.0, 500.0)]:
        ck = f"{case[0]:g}Hz_{case[1]:g}gmm"
        rows = []
        for tol in cfg.tolerances:
            r = full(*case, 0.0, D, tol)
            rows.append({"tolerance": tol, **summary(r)})
        cdur = cfg.check_duration.get(case, cfg.check_duration_default)
        chk = full(*case, 0.0, cdur, cfg.check_tol)
        rows.append({"tolerance": cfg.check_tol, "duration_s": cdur, **summary(chk)})
        # separation between successive tolerances, and each vs the tightest
        tols = cfg.tolerances + [cfg.check_tol]
        runs = [full(*case, 0.0, D, tl) for tl in cfg.tolerances] + [chk]
        for i, row in enumerate(rows[:-1]):
            nxt = runs[i + 1]
            row["separation_vs_next_tighter_s"] = separation_time(runs[i], nxt)
            t_common = min(runs[i]["t"][-1], nxt["t"][-1])
            row["max_dr_vs_next_tighter_um"] = orbit_diff(runs[i], nxt, t_common)[0]
            row["compared_over_s"] = float(t_common)
        R["tolerance"][ck] = rows
    ref_tol = cfg.ref_tol

    # deterministic windows of the four cases (reference vs one decade tighter) --------------
    print("deterministic windows (full ref vs one decade tighter)", flush=True)
    R["window"] = {}
    for case in CASES:
        ck = f"{case[0]:g}Hz_{case[1]:g}gmm"
        ref = full(*case, 0.0, D, ref_tol)
        cdur = cfg.check_duration.get(case, cfg.check_duration_default)
        chk = full(*case, 0.0, cdur, cfg.check_tol)
        ts = separation_time(ref, chk)
        w = ts if ts is not None else float(min(ref["t"][-1], chk["t"][-1]))
        w = float(np.floor(w * 1e3) / 1e3)  # whole ms
        R["window"][ck] = {"separation_ref_vs_tighter_s": ts, "window_s": w, "compared_over_s": cdur,
                           "max_dr_ref_vs_tighter_um": orbit_diff(ref, chk, cdur)[0],
                           "max_dr_in_window_um": orbit_diff(ref, chk, w)[0],
                           "divergence_rate_ref_vs_tighter_per_s": divergence_rate(ref, chk)}
    W = {k: v["window_s"] for k, v in R["window"].items()}

    # 2. reduced model vs modes and substeps --------------------------------------------------
    print("2. reduced-model convergence", flush=True)
    R["modes"], R["substeps"] = {}, {}

    def reduced_row(case, modes, substeps):
        ck = f"{case[0]:g}Hz_{case[1]:g}gmm"
        ref = full(*case, 0.0, D, ref_tol)
        r = red(*case, 0.0, D, modes, substeps)
        w = W[ck]
        ref_w = full(*case, 0.0, w, ref_tol) if w < D - 1e-9 else ref
        r_w = red(*case, 0.0, w, modes, substeps) if w < D - 1e-9 else r
        mx, rms = orbit_diff(r, ref, w)
        return {"modes": modes, "substeps": substeps, **summary(r), "simulated_time_s": r["simulated_time_s"],
                "peak_err_pct": dict(zip(TDBS, rel_err(r, ref))),
                "window_s": w, "window_peak_force_n": dict(zip(TDBS, peaks(r_w))),
                "window_peak_err_pct": dict(zip(TDBS, rel_err(r_w, ref_w))),
                "window_impacts": dict(zip(TDBS, impacts(r_w))),
                "ref_window_impacts": dict(zip(TDBS, impacts(ref_w))),
                "separation_s": separation_time(r, ref),
                "orbit_dr_max_um": mx, "orbit_dr_rms_um": rms,
                "passes_2pct_equal_impacts": passes(r, ref)}

    for case in [(50.0, 0.0), (150.0, 500.0)]:
        ck = f"{case[0]:g}Hz_{case[1]:g}gmm"
        R["modes"][ck] = [reduced_row(case, m, 10) for m in cfg.modes]
    # modes: the smallest count passing the acceptance on the 50 Hz drop (every TDB peak
    # within 2 % of the full reference, equal impact counts) at 10 substeps. The 150 Hz/500 g mm
    # case is chaotic after ~30-50 ms, so it is judged statistically (section 4), not here.
    m_ok = [row["modes"] for row in R["modes"]["50Hz_0gmm"] if row["passes_2pct_equal_impacts"]]
    auto_modes = m_ok[0] if m_ok else None  # None: no mode count passes
    best_modes = cfg.choice[0] if cfg.choice else (auto_modes or cfg.modes[-1])
    for case in [(50.0, 0.0), (150.0, 500.0)]:
        ck = f"{case[0]:g}Hz_{case[1]:g}gmm"
        R["substeps"][ck] = [reduced_row(case, best_modes, s) for s in cfg.substeps]
    s_ok = [row["substeps"] for row in R["substeps"]["50Hz_0gmm"] if row["passes_2pct_equal_impacts"]]

    # robustness: the fixed-step reduced model has no fallback when the contact Newton iteration
    # fails, so count divergences over the 16 unbalance phases at 150 Hz / 500 g mm (the hard case)
    print("   robustness of the reduced model over the 150 Hz phases", flush=True)
    R["robustness"] = {}
    grid = sorted(set(cfg.robust_grid) | {(best_modes, s) for s in s_ok if s <= 20})
    for m, s in grid:
        runs = [red(150.0, 500.0, p, D, m, s) for p in cfg.phases]
        R["robustness"][f"{m}_{s}"] = {
            "modes": m, "substeps": s, "phases": len(runs),
            "diverged_phases_deg": [p for p, r in zip(cfg.phases, runs) if r["diverged"]],
            "diverged_at_s": [r["simulated_time_s"] for r in runs if r["diverged"]],
            "messages": sorted({r["diverged"] for r in runs if r["diverged"]})}
    # substeps: the fewest passing at best_modes whose orbit is converged in the step, i.e. whose
    # 50 Hz separation time from the reference is within 10 % of that at the most substeps (the
    # time-step error no longer dominates the modal truncation error). The divergence counts are
    # reported, not used: every configuration diverges on some phases (see the doc).
    rows50 = {row["substeps"]: row for row in R["substeps"]["50Hz_0gmm"]}
    finest = rows50[max(rows50)]["separation_s"] or D
    s_conv = [s for s in s_ok if (rows50[s]["separation_s"] or D) >= 0.9 * finest]
    auto_substeps = min(s_conv) if s_conv else None  # None: no substep count passes and converges
    best_substeps = cfg.choice[1] if cfg.choice else (auto_substeps or max(rows50))
    R["choice"] = {"modes": best_modes, "substeps": best_substeps, "ref_tol": ref_tol,
                   "modes_passing_50hz": m_ok, "substeps_passing_50hz": s_ok,
                   "substeps_converged_50hz": s_conv,
                   "automatic": {"modes": auto_modes, "substeps": auto_substeps},
                   "override": list(cfg.choice) if cfg.choice else None,
                   "rule": "modes: smallest passing the 50 Hz acceptance at 10 substeps; substeps: fewest passing at "
                           "that modes whose 50 Hz separation time is within 10 % of the finest substeps'"}
    M, S = best_modes, best_substeps
    print(f"   chosen: modes={M}, substeps={S}", flush=True)

    # 3. four cases ----------------------------------------------------------------------------
    print("3. four cases", flush=True)
    R["cases"] = {}
    for case in CASES:
        ck = f"{case[0]:g}Hz_{case[1]:g}gmm"
        ref = full(*case, 0.0, D, ref_tol)
        rows = {}
        for label, (m, s) in {"chosen": (M, S), "modes16_substeps10": (16, 10)}.items():
            r = red(*case, 0.0, D, m, s)
            w = W[ck]
            ref_w = full(*case, 0.0, w, ref_tol) if w < D - 1e-9 else ref
            r_w = red(*case, 0.0, w, m, s) if w < D - 1e-9 else r
            rows[label] = {"modes": m, "substeps": s, "reduced": summary(r), "full": summary(ref),
                           "peak_err_pct": dict(zip(TDBS, rel_err(r, ref))),
                           "window_s": w, "window_reduced_peak_n": dict(zip(TDBS, peaks(r_w))),
                           "window_full_peak_n": dict(zip(TDBS, peaks(ref_w))),
                           "window_peak_err_pct": dict(zip(TDBS, rel_err(r_w, ref_w))),
                           "window_reduced_impacts": dict(zip(TDBS, impacts(r_w))),
                           "window_full_impacts": dict(zip(TDBS, impacts(ref_w))),
                           "separation_s": separation_time(r, ref),
                           "divergence_rate_per_s": divergence_rate(r, ref),
                           "orbit_dr_in_window_um": orbit_diff(r, ref, w),
                           "passes_2pct_equal_impacts": passes(r, ref)}
        R["cases"][ck] = rows

    # 4. unbalance-phase statistics ------------------------------------------------------------
    print("4. phase sweeps", flush=True)
    R["phases"] = {}
    for speed in (150.0, 50.0):
        ck = f"{speed:g}Hz_500gmm"
        ens = {f"full_tol{ref_tol:g}": [full(speed, 500.0, p, D, ref_tol) for p in cfg.phases],
               f"reduced_{M}_{S}": [red(speed, 500.0, p, D, M, S) for p in cfg.phases]}
        if (M, S) != (16, 10):
            ens["reduced_16_10"] = [red(speed, 500.0, p, D, 16, 10) for p in cfg.phases]
        if speed == 150.0 and cfg.sweep_second_tol:
            ens[f"full_tol{cfg.sweep_second_tol:g}"] = [full(speed, 500.0, p, D, cfg.sweep_second_tol) for p in cfg.phases]
        out = {}
        for name, all_runs in ens.items():
            runs = [r for r in all_runs if not r["diverged"]]  # statistics over complete drops only
            out[name] = {
                "per_phase": [{"phase_deg": p, **summary(r)} for p, r in zip(cfg.phases, all_runs)],
                "n_complete": len(runs),
                "diverged_phases_deg": [p for p, r in zip(cfg.phases, all_runs) if r["diverged"]],
                "peak_force_n": {n: stats3([r["tdb"][n]["peak_force_n"] for r in runs]) for n in TDBS},
                "impacts": {n: stats3([r["tdb"][n]["impacts_over_10kn"] for r in runs]) for n in TDBS},
                "max_peak_any_tdb_n": float(max(max(peaks(r)) for r in runs)),
                "total_impacts": {n: int(sum(r["tdb"][n]["impacts_over_10kn"] for r in runs)) for n in TDBS},
            }
        # per-phase agreement reduced vs full (meaningful where the phase runs are deterministic)
        fr = ens[f"full_tol{ref_tol:g}"]
        for name in [k for k in ens if k.startswith("reduced")]:
            pairs = [(a, b) for a, b in zip(ens[name], fr) if not a["diverged"]]
            out[name]["per_phase_max_abs_peak_err_pct"] = {
                n: float(max(abs(rel_err(a, b)[j]) for a, b in pairs)) for j, n in enumerate(TDBS)}
            out[name]["phases_with_equal_impacts"] = int(sum(impacts(a) == impacts(b) for a, b in pairs))
        # per-phase separation (reduced vs full) and window of the first phase
        red_runs, full_runs = ens[f"reduced_{M}_{S}"], ens[f"full_tol{ref_tol:g}"]
        out["separation_reduced_vs_full_s"] = [separation_time(a, b) for a, b in zip(red_runs, full_runs)]
        if speed == 150.0 and cfg.sweep_second_tol:
            other = ens[f"full_tol{cfg.sweep_second_tol:g}"]
            out["separation_full_tol_vs_ref_s"] = [separation_time(a, b) for a, b in zip(other, full_runs)]
        R["phases"][ck] = out

    # 5. growth check ---------------------------------------------------------------------------
    print("5. growth check", flush=True)
    G = growth_run(150.0, 500.0, 0.0, cfg.growth_duration, M, S)
    Gf = full(150.0, 500.0, 0.0, cfg.growth_duration, ref_tol)
    # the Simulation-API loop must reproduce drop() (same start, same steps)
    dchk = red(150.0, 500.0, 0.0, D, M, S)
    n = len(dchk["t"])
    repro = float(np.abs(G["x"][:, :n] - dchk["x"]).max())
    R["growth"] = {"duration_s": cfg.growth_duration, "reproduces_drop_max_dx_m": repro}
    tb, env_r = envelope(G["t"], G["f"])
    _, env_f = envelope(Gf["t"], Gf["f"])
    R["growth"]["envelope_bin_s"] = 0.01
    R["growth"]["envelope_reduced_n"] = env_r.tolist()
    R["growth"]["envelope_full_n"] = env_f.tolist()
    R["growth"]["envelope_t_s"] = tb.tolist()
    half = len(tb) // 2
    R["growth"]["max_force_first_half_n"] = {"reduced": env_r[:, :half].max(axis=1).tolist(),
                                             "full": env_f[:, :half].max(axis=1).tolist()}
    R["growth"]["max_force_second_half_n"] = {"reduced": env_r[:, half:].max(axis=1).tolist(),
                                              "full": env_f[:, half:].max(axis=1).tolist()}
    R["growth"]["full_peaks"] = summary(Gf)
    t_from = 0.02
    R["growth"]["whirl_reduced"] = {n: whirl_metrics(G["x"][j], G["y"][j], G["t"], G["vr"][j], G["pen"][j],
                                                     radius=ROTOR.tdbs[j]["radius"], t_from=t_from)
                                    for j, n in enumerate(TDBS)}
    R["growth"]["whirl_full"] = {n: whirl_metrics(Gf["x"][j], Gf["y"][j], Gf["t"], t_from=t_from)
                                 for j, n in enumerate(TDBS)}
    # whirl over the 150 Hz phase sweep (full reference), TDB-ES
    R["growth"]["whirl_phase_sweep_full_es_hz"] = [
        whirl_metrics(r["x"][2], r["y"][2], r["t"], t_from=t_from)["mean_whirl_hz_overall"]
        for r in [full(150.0, 500.0, p, D, ref_tol) for p in cfg.phases]]
    R["growth"]["whirl_phase_sweep_reduced_es_hz"] = [
        whirl_metrics(r["x"][2], r["y"][2], r["t"], t_from=t_from)["mean_whirl_hz_overall"]
        for r in [red(150.0, 500.0, p, D, M, S) for p in cfg.phases]]
    # friction work rate vs support damping dissipation is not observable from Python; the ratio
    # friction / contact normal force tells whether contacts slide at mu_d
    c = G["pen"][2] > 5e-6
    R["growth"]["es_friction_ratio_when_pen_over_5um"] = stats3(np.abs(G["fric"][2][c]) / G["fcn"][2][c]) if c.any() else None
    R["growth"]["max_penetration_um"] = {n: float(G["pen"][j].max() * 1e6) for j, n in enumerate(TDBS)}

    # 5b. what bounds the forces: the same drop (reduced, phase 0) with friction / support damping
    # changed in the rotor file (every TDB)
    R["growth"]["variants"] = {}
    for name, var in {"paper (mu_d 0.1, mu_s 0.2)": None,
                      "no friction (mu 0)": {"friction_dynamic": 0.0, "friction_static": 0.0},
                      "2x friction (mu_d 0.2, mu_s 0.4)": {"friction_dynamic": 0.2, "friction_static": 0.4},
                      "3x friction (mu_d 0.3, mu_s 0.6)": {"friction_dynamic": 0.3, "friction_static": 0.6},
                      "no support damping (c_t 0)": {"support_damping": 0.0}}.items():
        r = run(150.0, 500.0, 0.0, cfg.growth_duration, "reduced", modes=M, substeps=S, variant=var)
        tb_v, env_v = envelope(r["t"], r["f"])
        h = len(tb_v) // 2
        R["growth"]["variants"][name] = {
            **summary(r), "simulated_time_s": r["simulated_time_s"],
            "max_first_half_n": env_v[:, :h].max(axis=1).tolist(), "max_second_half_n": env_v[:, h:].max(axis=1).tolist(),
            "es_mean_whirl_hz": whirl_metrics(r["x"][2], r["y"][2], r["t"], t_from=t_from)["mean_whirl_hz_overall"],
            "es_net_revolutions": whirl_metrics(r["x"][2], r["y"][2], r["t"], t_from=t_from)["net_revolutions"]}

    var3 = {"friction_dynamic": 0.3, "friction_static": 0.6}
    rr = run(150.0, 500.0, 0.0, cfg.growth_duration, "reduced", modes=M, substeps=S, variant=var3)
    for name, var in R["growth"]["variants"].items():
        r = run(150.0, 500.0, 0.0, cfg.growth_duration, "reduced", modes=M, substeps=S,
                variant={"paper (mu_d 0.1, mu_s 0.2)": None, "no friction (mu 0)": {"friction_dynamic": 0.0, "friction_static": 0.0},
                         "2x friction (mu_d 0.2, mu_s 0.4)": {"friction_dynamic": 0.2, "friction_static": 0.4},
                         "3x friction (mu_d 0.3, mu_s 0.6)": var3,
                         "no support damping (c_t 0)": {"support_damping": 0.0}}[name])
        over = np.nonzero(r["f"].max(axis=0) > 1e5)[0]
        var["time_force_first_over_100kn_s"] = float(r["t"][over[0]]) if len(over) else None
    # optional (slow: the adaptive steps shrink as the forces escalate, > 100 s for 0.1 s): the
    # escalation at 3x friction with the full model, one decade looser than the reference
    if cfg.full_escalation_check:
      rf = run(150.0, 500.0, 0.0, min(0.1, cfg.growth_duration), "full", tol=10 * ref_tol, variant=var3)
      R["growth"]["variant_3x_friction_full"] = {
          **summary(rf), "simulated_time_s": rf["simulated_time_s"], "tolerance": 10 * ref_tol,
          "es_mean_whirl_hz": whirl_metrics(rf["x"][2], rf["y"][2], rf["t"], t_from=t_from)["mean_whirl_hz_overall"],
          "time_force_first_over_100kn_s": (float(rf["t"][np.nonzero(rf["f"].max(axis=0) > 1e5)[0][0]])
                                            if (rf["f"] > 1e5).any() else None)}

    # 6. cost ------------------------------------------------------------------------------------
    print("6. cost (fresh repeats, 50 Hz no unbalance)", flush=True)
    R["cost"] = {}
    for label, kw in {f"reduced_{M}_{S}": dict(model="reduced", modes=M, substeps=S),
                      "reduced_16_10": dict(model="reduced", modes=16, substeps=10),
                      f"full_tol{ref_tol:g}": dict(model="full", tol=ref_tol),
                      "full_tol1e-09": dict(model="full", tol=1e-9)}.items():
        walls, steps, pk = [], None, None
        for i in range(cfg.repeats):
            ckey = ("cost", label, D, i)
            if ckey not in CACHE:
                r = run(50.0, 0.0, 0.0, D, fresh=True, **kw)
                CACHE[ckey] = {"wall_time_s": r["wall_time_s"], "steps": r["steps"], "peaks": peaks(r)}
            c = CACHE[ckey]
            walls.append(c["wall_time_s"])
            steps = c["steps"]
            pk = c["peaks"]
        cached = run(50.0, 0.0, 0.0, D, **kw)
        R["cost"][label] = {"wall_times_s": walls, "median_wall_s": statistics.median(walls),
                            "wall_per_simulated_s": statistics.median(walls) / D,
                            "real_time_factor": D / statistics.median(walls),
                            "steps": steps, "us_per_step": 1e6 * statistics.median(walls) / steps,
                            "deterministic": None if pk is None else pk == peaks(cached)}
    R["machine"]["loadavg_end"] = os.getloadavg()
    return R


# ----------------------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------------------

def figures(cfg: Config, R: dict, out: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    D, ref_tol, M, S = cfg.duration, cfg.ref_tol, R["choice"]["modes"], R["choice"]["substeps"]
    colors = {"TDB-CD1": "C0", "TDB-CD2": "C1", "TDB-ES": "C2"}

    # full model vs tolerance
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    for ck, ls in [("50Hz_0gmm", "-o"), ("150Hz_500gmm", "--s")]:
        rows = [r for r in R["tolerance"][ck] if r.get("duration_s", D) == D]
        tols = [r["tolerance"] for r in rows]
        for n in TDBS:
            ax[0].semilogx(tols, [r["peak_force_n"][n] / 1e3 for r in rows], ls, color=colors[n], label=f"{ck} {n}")
        rows_sep = [r for r in R["tolerance"][ck] if "separation_vs_next_tighter_s" in r]
        ax[1].semilogx([r["tolerance"] for r in rows_sep],
                       [1e3 * (r["separation_vs_next_tighter_s"] or r["compared_over_s"]) for r in rows_sep], ls, label=ck)
        ax[2].loglog(tols, [r["wall_time_s"] / D for r in rows], ls, label=f"{ck} wall s / simulated s")
        ax[2].loglog(tols, [r["steps"] / D / 1e4 for r in rows], ls, alpha=0.4, label=f"{ck} steps per control period")
    ax[0].set(xlabel="tolerance (m)", ylabel="peak force over %g s (kN)" % D, title="full model: peak TDB force")
    ax[0].legend(fontsize=6)
    ax[1].set(xlabel="tolerance (m)", ylabel="ms", title="time until |dr| > 2 um vs next tighter tolerance")
    ax[1].legend(fontsize=7)
    ax[2].set(xlabel="tolerance (m)", title="cost")
    ax[2].legend(fontsize=6)
    for a in ax:
        a.invert_xaxis()
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "full_tolerance.png", dpi=120)
    plt.close(fig)

    # reduced model vs modes / substeps
    for sweep, xkey, xlabel in [("modes", "modes", f"fixed-interface modes (substeps 10)"),
                                ("substeps", "substeps", f"substeps per control period (modes {M})")]:
        fig, ax = plt.subplots(1, 3, figsize=(14, 4))
        for ck, ls in [("50Hz_0gmm", "-o"), ("150Hz_500gmm", "--s")]:
            rows = R[sweep][ck]
            xs = [r[xkey] for r in rows]
            key = "peak_err_pct" if ck == "50Hz_0gmm" else "window_peak_err_pct"
            for n in TDBS:
                ax[0].semilogy(xs, [max(abs(r[key][n]), 1e-3) for r in rows], ls, color=colors[n],
                               label=f"{ck} {n}" + ("" if ck == "50Hz_0gmm" else f" (first {1e3 * rows[0]['window_s']:.0f} ms)"))
            ax[1].semilogy(xs, [r["orbit_dr_max_um"] for r in rows], ls, label=f"{ck} max |dr|")
            ax[1].semilogy(xs, [r["orbit_dr_rms_um"] for r in rows], ls, alpha=0.5, label=f"{ck} RMS |dr|")
            ax[2].plot(xs, [r["wall_time_s"] / D for r in rows], ls, label=ck)
        ax[0].axhline(2.0, color="k", lw=0.8, ls=":")
        ax[0].set(xlabel=xlabel, ylabel="|peak force error| vs full reference (%)", title="peak TDB force error")
        ax[0].legend(fontsize=6)
        ax[1].set(xlabel=xlabel, ylabel="um", title="orbit difference in the deterministic window")
        ax[1].legend(fontsize=7)
        ax[2].set(xlabel=xlabel, ylabel="wall s per simulated s", title="cost")
        ax[2].legend(fontsize=7)
        for a in ax:
            a.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / f"reduced_{sweep}.png", dpi=120)
        plt.close(fig)

    # orbits and forces, reduced vs full, the four cases
    th = np.linspace(0, 2 * np.pi, 200)
    for case in CASES:
        ck = f"{case[0]:g}Hz_{case[1]:g}gmm"
        ref = full(*case, 0.0, D, ref_tol)
        r = red(*case, 0.0, D, M, S)
        ts = R["cases"][ck]["chosen"]["separation_s"]
        w = R["window"][ck]["window_s"]
        fig, ax = plt.subplots(1, 3, figsize=(14, 4.6))
        for j, n in enumerate(TDBS):
            a = ax[j]
            a.plot(1e6 * CLEARANCE * np.cos(th), 1e6 * CLEARANCE * np.sin(th), "k", lw=0.8)
            a.plot(1e6 * ref["x"][j], 1e6 * ref["y"][j], color="k", lw=0.6, alpha=0.7, label=f"full tol {ref_tol:g}")
            a.plot(1e6 * r["x"][j], 1e6 * r["y"][j], color="C3", lw=0.6, alpha=0.7, label=f"reduced {M} modes/{S} substeps")
            a.set(aspect="equal", xlabel="x (um)", ylabel="y (um)", title=f"{n}, {case[0]:g} Hz, {case[1]:g} g mm, {D:g} s")
            a.grid(alpha=0.3)
        ax[0].legend(fontsize=7, loc="upper right")
        fig.suptitle(f"orbits at the TDB nodes (circle: clearance); trajectories separate (|dr| > 2 um) at {fmt_time(ts)}, "
                     f"deterministic window {1e3 * w:.0f} ms", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / f"orbits_{ck}.png", dpi=120)
        plt.close(fig)

        fig, ax = plt.subplots(3, 1, figsize=(12, 8), sharex=True)
        for j, n in enumerate(TDBS):
            ax[j].plot(1e3 * ref["t"], ref["f"][j] / 1e3, "k", lw=0.7, label=f"full tol {ref_tol:g}")
            ax[j].plot(1e3 * r["t"], r["f"][j] / 1e3, "C3", lw=0.7, alpha=0.8, label=f"reduced {M}/{S}")
            ax[j].axhline(10, color="gray", lw=0.6, ls=":")
            if ts is not None:
                ax[j].axvline(1e3 * ts, color="C4", lw=0.8, ls="--", label="separation (2 um)")
            ax[j].axvline(1e3 * w, color="C2", lw=0.8, ls="-.", label="deterministic window")
            ax[j].set(ylabel=f"{n} |F| (kN)")
            ax[j].grid(alpha=0.3)
        ax[0].legend(fontsize=7, loc="upper right")
        ax[0].set_title(f"TDB force magnitude (sampled per control period), {case[0]:g} Hz, {case[1]:g} g mm")
        ax[-1].set(xlabel="time after power loss (ms)")
        fig.tight_layout()
        fig.savefig(out / f"force_{ck}.png", dpi=120)
        plt.close(fig)

        # zoom: the deterministic window, with |dr|
        tw = max(w, ts or 0.0) * 1.6 + 0.005
        fig, ax = plt.subplots(4, 1, figsize=(12, 9), sharex=True)
        for j, n in enumerate(TDBS):
            m = ref["t"] <= tw
            ax[j].plot(1e3 * ref["t"][m], ref["f"][j][m] / 1e3, "k", lw=0.8, label=f"full tol {ref_tol:g}")
            ax[j].plot(1e3 * r["t"][m], r["f"][j][m] / 1e3, "C3", lw=0.8, alpha=0.8, label=f"reduced {M}/{S}")
            ax[j].axvline(1e3 * w, color="C2", lw=0.8, ls="-.")
            ax[j].set(ylabel=f"{n} |F| (kN)")
            ax[j].grid(alpha=0.3)
        t, dr = dr_series(r, ref)
        t2, dr2 = dr_series(full(*case, 0.0, cfg.check_duration.get(case, cfg.check_duration_default), cfg.check_tol), ref)
        m, m2 = t <= tw, t2 <= tw
        ax[3].semilogy(1e3 * t[m], np.maximum(dr[m] * 1e6, 1e-6), "C3", label="reduced vs full ref")
        ax[3].semilogy(1e3 * t2[m2], np.maximum(dr2[m2] * 1e6, 1e-6), "C0", label=f"full {cfg.check_tol:g} vs full ref")
        ax[3].axhline(SEP_THRESHOLD * 1e6, color="gray", ls=":")
        ax[3].axvline(1e3 * w, color="C2", lw=0.8, ls="-.", label="deterministic window")
        ax[3].set(ylabel="max |dr| (um)", xlabel="time after power loss (ms)", ylim=(1e-4, 1e3))
        ax[3].legend(fontsize=7)
        ax[3].grid(alpha=0.3)
        ax[0].legend(fontsize=7, loc="upper right")
        ax[0].set_title(f"deterministic window, {case[0]:g} Hz, {case[1]:g} g mm")
        fig.tight_layout()
        fig.savefig(out / f"window_{ck}.png", dpi=120)
        plt.close(fig)

    # phase sweeps
    for ck, ens in R["phases"].items():
        names = [k for k in ens if isinstance(ens[k], dict) and "per_phase" in ens[k]]
        fig, ax = plt.subplots(1, 2, figsize=(14, 4.5))
        width = 0.8 / len(names)
        for i, name in enumerate(names):
            for j, n in enumerate(TDBS):
                done = [p for p in ens[name]["per_phase"] if not p["diverged"]]
                pk = [p["peak_force_n"][n] / 1e3 for p in done]
                im = [p["impacts"][n] for p in done]
                xpos = j + (i - (len(names) - 1) / 2) * width
                for a, vals in [(ax[0], pk), (ax[1], im)]:
                    a.boxplot([vals], positions=[xpos], widths=width * 0.8, showfliers=False,
                              patch_artist=True, boxprops={"facecolor": f"C{i}", "alpha": 0.4},
                              medianprops={"color": f"C{i}"})
                    a.plot(np.full(len(vals), xpos), vals, ".", color=f"C{i}", ms=4,
                           label=(f"{name} ({len(done)}/{len(ens[name]['per_phase'])} complete)") if j == 0 else None)
        for a, yl in [(ax[0], "peak force over %g s (kN)" % D), (ax[1], "impacts > 10 kN")]:
            a.set_xticks(range(3), TDBS)
            a.set(ylabel=yl)
            a.grid(alpha=0.3)
        ax[0].legend(fontsize=7)
        fig.suptitle(f"{ck.replace('_', ', ')}: distribution over {len(cfg.phases)} unbalance phases", fontsize=10)
        fig.tight_layout()
        fig.savefig(out / f"phases_{ck}.png", dpi=120)
        plt.close(fig)

    # growth
    G = growth_run(150.0, 500.0, 0.0, cfg.growth_duration, M, S)
    Gf = full(150.0, 500.0, 0.0, cfg.growth_duration, ref_tol)
    tb = np.asarray(R["growth"]["envelope_t_s"])
    er, ef = np.asarray(R["growth"]["envelope_reduced_n"]), np.asarray(R["growth"]["envelope_full_n"])
    fig, ax = plt.subplots(3, 1, figsize=(12, 10))
    for j, n in enumerate(TDBS):
        ax[0].plot(tb, er[j] / 1e3, "-", color=colors[n], label=f"{n} reduced {M}/{S}")
        ax[0].plot(tb, ef[j] / 1e3, "--", color=colors[n], alpha=0.7, label=f"{n} full tol {ref_tol:g}")
    ax[0].set(ylabel="max |F| per 10 ms (kN)", xlabel="time (s)",
              title=f"force envelope, 150 Hz, 500 g mm, phase 0, {cfg.growth_duration:g} s")
    ax[0].legend(fontsize=7, ncol=3)
    ax[0].grid(alpha=0.3)
    # whirl angle at the ES (unwrapped), both models
    for lab, gx, gy, gt, st in [("reduced", G["x"][2], G["y"][2], G["t"], "-"), ("full", Gf["x"][2], Gf["y"][2], Gf["t"], "--")]:
        phi = np.concatenate([[0], np.cumsum(np.angle(np.exp(1j * np.diff(np.arctan2(gy, gx)))))])
        ax[1].plot(gt, phi / (2 * np.pi), st, color="C2" if lab == "reduced" else "C3", label=f"TDB-ES {lab}")
    for j, n in enumerate(TDBS[:2]):
        phi = np.concatenate([[0], np.cumsum(np.angle(np.exp(1j * np.diff(np.arctan2(G["y"][j], G["x"][j])))))])
        ax[1].plot(G["t"], phi / (2 * np.pi), ":", color=colors[n], label=f"{n} reduced")
    ax[1].set(xlabel="time (s)", ylabel="whirl angle (revolutions, + = forward)",
              title="orbit angle of the rotor centre at the TDBs (unwrapped)")
    ax[1].legend(fontsize=7)
    ax[1].grid(alpha=0.3)
    c = G["pen"][2] > 0
    ax[2].plot(G["t"][c], G["vr"][2][c], ".", ms=1.5, label="sliding velocity v_r at TDB-ES in contact")
    ax[2].axhline(2 * np.pi * 150 * ROTOR.tdbs[2]["radius"], color="k", lw=0.8, ls=":", label="spin surface speed omega R")
    ax[2].set(xlabel="time (s)", ylabel="m/s", title="sliding velocity at the ES (reduced): always sliding, never rolling")
    ax[2].legend(fontsize=7)
    ax[2].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "growth_150Hz_500gmm.png", dpi=120)
    plt.close(fig)


# ----------------------------------------------------------------------------------------
# markdown tables
# ----------------------------------------------------------------------------------------

def tables(cfg: Config, R: dict) -> str:
    L = []
    D, M, S = cfg.duration, R["choice"]["modes"], R["choice"]["substeps"]
    k = lambda v: f"{v / 1e3:.2f}"
    L.append("### Full model vs tolerance\n")
    for ck, rows in R["tolerance"].items():
        L.append(f"**{ck.replace('_', ', ')}**\n")
        L.append("| tol (m) | duration | peak CD1 / CD2 / ES (kN) | impacts CD1/CD2/ES | steps | wall (s) | |dr| > 2 um vs next tighter | max |dr| vs next tighter (um) |")
        L.append("|---|---|---|---|---|---|---|---|")
        for r in rows:
            dur = r.get("duration_s", D)
            L.append(f"| {r['tolerance']:g} | {dur:g} s | " + " / ".join(k(r["peak_force_n"][n]) for n in TDBS)
                     + " | " + "/".join(str(r["impacts"][n]) for n in TDBS)
                     + f" | {r['steps']} | {r['wall_time_s']:.2f} | "
                     + (fmt_time(r["separation_vs_next_tighter_s"]) if "separation_vs_next_tighter_s" in r else "–")
                     + " | " + (f"{r['max_dr_vs_next_tighter_um']:.1f}" if "max_dr_vs_next_tighter_um" in r else "–") + " |")
        L.append("")
    L.append("### Deterministic windows (full ref vs one decade tighter)\n")
    L.append("| case | separation (2 um) | window | compared over | max |dr| in window (um) | max |dr| overall (um) | growth rate of |dr| (1/s) |")
    L.append("|---|---|---|---|---|---|---|")
    for ck, w in R["window"].items():
        g = w["divergence_rate_ref_vs_tighter_per_s"]
        L.append(f"| {ck} | {fmt_time(w['separation_ref_vs_tighter_s'])} | {1e3 * w['window_s']:.0f} ms | {w['compared_over_s']:g} s | "
                 f"{w['max_dr_in_window_um']:.2f} | {w['max_dr_ref_vs_tighter_um']:.1f} | {'–' if g is None else f'{g:.0f}'} |")
    L.append("")
    for sweep in ("modes", "substeps"):
        L.append(f"### Reduced model vs {sweep}\n")
        for ck, rows in R[sweep].items():
            L.append(f"**{ck.replace('_', ', ')}** (window {1e3 * rows[0]['window_s']:.0f} ms)\n")
            L.append("| modes | substeps | peak CD1 / CD2 / ES (kN) | err % CD1 / CD2 / ES | window err % CD1 / CD2 / ES | impacts (ref) | window impacts (ref) | separation | max / RMS |dr| in window (um) | wall (s) | passes |")
            L.append("|---|---|---|---|---|---|---|---|---|---|---|")
            for r in rows:
                ref_imp = R["cases"][ck]["chosen"]["full"]["impacts"]
                L.append(f"| {r['modes']} | {r['substeps']} | " + " / ".join(k(r["peak_force_n"][n]) for n in TDBS)
                         + " | " + " / ".join(f"{r['peak_err_pct'][n]:+.2f}" for n in TDBS)
                         + " | " + " / ".join(f"{r['window_peak_err_pct'][n]:+.2f}" for n in TDBS)
                         + " | " + "/".join(str(r["impacts"][n]) for n in TDBS) + " (" + "/".join(str(ref_imp[n]) for n in TDBS) + ")"
                         + " | " + "/".join(str(r["window_impacts"][n]) for n in TDBS) + " (" + "/".join(str(r["ref_window_impacts"][n]) for n in TDBS) + ")"
                         + f" | {fmt_time(r['separation_s'])} | {r['orbit_dr_max_um']:.2f} / {r['orbit_dr_rms_um']:.2f}"
                         + f" | {r['wall_time_s']:.2f} | {'yes' if r['passes_2pct_equal_impacts'] else 'no'}"
                         + (f" (diverged at {1e3 * r['simulated_time_s']:.1f} ms)" if r["diverged"] else "") + " |")
            L.append("")
    L.append("### Robustness of the reduced model (150 Hz, 500 g mm, %d phases, %g s)\n" % (len(cfg.phases), D))
    L.append("| modes | substeps | diverged | phases (deg) | at (ms) |")
    L.append("|---|---|---|---|---|")
    for k_, v in R["robustness"].items():
        L.append(f"| {v['modes']} | {v['substeps']} | {len(v['diverged_phases_deg'])}/{v['phases']} | "
                 + ", ".join(f"{p:g}" for p in v["diverged_phases_deg"]) + " | "
                 + ", ".join(f"{1e3 * t:.1f}" for t in v["diverged_at_s"]) + " |")
    L.append("")
    for label in ("chosen", "modes16_substeps10"):
        any_row = next(iter(R["cases"].values()))[label]
        L.append(f"### Four cases, {D:g} s: reduced {any_row['modes']} modes / {any_row['substeps']} substeps vs full tol {cfg.ref_tol:g}\n")
        L.append("| case | TDB | full peak (kN) | reduced peak (kN) | diff % | impacts full / reduced | window | window peak full / reduced (kN) | window diff % | window impacts full / reduced | separation |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for ck, rows in R["cases"].items():
            r = rows[label]
            for i, n in enumerate(TDBS):
                L.append(f"| {ck if i == 0 else ''} | {n} | {k(r['full']['peak_force_n'][n])} | {k(r['reduced']['peak_force_n'][n])} | "
                         f"{r['peak_err_pct'][n]:+.2f} | {r['full']['impacts'][n]} / {r['reduced']['impacts'][n]} | "
                         + (f"{1e3 * r['window_s']:.0f} ms" if i == 0 else "") + f" | {k(r['window_full_peak_n'][n])} / {k(r['window_reduced_peak_n'][n])} | "
                         f"{r['window_peak_err_pct'][n]:+.2f} | {r['window_full_impacts'][n]} / {r['window_reduced_impacts'][n]} | "
                         + (fmt_time(r["separation_s"]) if i == 0 else "") + " |")
        L.append("")
    L.append("### Unbalance-phase statistics (min / median / max)\n")
    for ck, ens in R["phases"].items():
        L.append(f"**{ck.replace('_', ', ')}**, {len(cfg.phases)} phases, {D:g} s\n")
        L.append("| model | complete runs | peak CD1 (kN) | peak CD2 (kN) | peak ES (kN) | impacts CD1 | impacts CD2 | impacts ES | per-phase max abs peak err % CD1/CD2/ES | phases with equal impacts |")
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for name, e in ens.items():
            if not (isinstance(e, dict) and "per_phase" in e):
                continue
            pe = e.get("per_phase_max_abs_peak_err_pct")
            extra = (" | " + " / ".join(f"{pe[n]:.2f}" for n in TDBS) + f" | {e['phases_with_equal_impacts']}") if pe else " | – | –"
            L.append(f"| {name} | {e['n_complete']}/{len(e['per_phase'])} | " + " | ".join(
                f"{e['peak_force_n'][n]['min'] / 1e3:.1f} / {e['peak_force_n'][n]['median'] / 1e3:.1f} / {e['peak_force_n'][n]['max'] / 1e3:.1f}" for n in TDBS)
                + " | " + " | ".join(f"{e['impacts'][n]['min']:.0f} / {e['impacts'][n]['median']:.1f} / {e['impacts'][n]['max']:.0f}" for n in TDBS) + extra + " |")
        seps = [s for s in ens["separation_reduced_vs_full_s"]]
        L.append("")
        L.append("separation reduced vs full per phase (ms): " + ", ".join("–" if s is None else f"{1e3 * s:.1f}" for s in seps))
        if "separation_full_tol_vs_ref_s" in ens:
            L.append("separation full (second tol) vs full ref per phase (ms): "
                     + ", ".join("–" if s is None else f"{1e3 * s:.1f}" for s in ens["separation_full_tol_vs_ref_s"]))
        L.append("")
    g = R["growth"]
    L.append("### Growth check (150 Hz, 500 g mm, phase 0)\n")
    L.append(f"max force first / second half of {g['duration_s']:g} s (kN): reduced "
             + ", ".join(f"{a / 1e3:.1f}/{b / 1e3:.1f}" for a, b in zip(g["max_force_first_half_n"]["reduced"], g["max_force_second_half_n"]["reduced"]))
             + "; full " + ", ".join(f"{a / 1e3:.1f}/{b / 1e3:.1f}" for a, b in zip(g["max_force_first_half_n"]["full"], g["max_force_second_half_n"]["full"])))
    L.append("")
    L.append("| TDB | model | net revolutions | mean whirl (Hz) | forward fraction in contact | contact fraction | max radius (um) | min / median v_r in contact (m/s) |")
    L.append("|---|---|---|---|---|---|---|---|")
    for n in TDBS:
        for lab in ("reduced", "full"):
            w = g[f"whirl_{lab}"][n]
            vr = (f"{w['sliding_velocity_min_m_s']:.1f} / {w['sliding_velocity_median_m_s']:.1f}"
                  if w.get("sliding_velocity_min_m_s") is not None else "–")
            ff = w["fraction_forward_in_contact"]
            L.append(f"| {n} | {lab} | {w['net_revolutions']:+.1f} | {w['mean_whirl_hz_overall']:+.1f} | "
                     f"{'–' if ff is None else f'{ff:.2f}'} | {w['contact_fraction']:.2f} | {w['max_radius_um']:.0f} | {vr} |")
    L.append("")
    L.append(f"#### Variants (reduced {M}/{S}, phase 0, {g['duration_s']:g} s)\n")
    L.append("| variant | simulated (s) | peak CD1 / CD2 / ES (kN) | impacts | max first / second half ES (kN) | ES mean whirl (Hz) | first > 100 kN | diverged |")
    L.append("|---|---|---|---|---|---|---|---|")
    for name, v in g.get("variants", {}).items():
        L.append(f"| {name} | {v['simulated_time_s']:.3f} | " + " / ".join(k(v["peak_force_n"][n]) for n in TDBS)
                 + " | " + "/".join(str(v["impacts"][n]) for n in TDBS)
                 + f" | {v['max_first_half_n'][2] / 1e3:.1f} / {v['max_second_half_n'][2] / 1e3:.1f} | {v['es_mean_whirl_hz']:+.1f} | "
                 + fmt_time(v.get("time_force_first_over_100kn_s")) + " | "
                 + ("yes" if v["diverged"] else "no") + " |")
    L.append("")
    v = g.get("variant_3x_friction_full")
    if v:
        L.append(f"full model, 3x friction, tol {v['tolerance']:g}: simulated {v['simulated_time_s']:.3f} s, peaks "
                 + " / ".join(k(v["peak_force_n"][n]) for n in TDBS) + " kN, impacts " + "/".join(str(v["impacts"][n]) for n in TDBS)
                 + f", ES mean whirl {v['es_mean_whirl_hz']:+.1f} Hz, first > 100 kN at "
                 + ("never" if v["time_force_first_over_100kn_s"] is None else f"{1e3 * v['time_force_first_over_100kn_s']:.1f} ms")
                 + (f", diverged: {v['diverged']}" if v["diverged"] else ""))
        L.append("")
    L.append("### Cost (50 Hz, no unbalance, %g s; median of %d fresh runs)\n" % (D, cfg.repeats))
    L.append("| model | wall times (s) | median wall / simulated s | x real time | steps | us / step |")
    L.append("|---|---|---|---|---|---|")
    for name, c in R["cost"].items():
        L.append(f"| {name} | " + ", ".join(f"{w:.3f}" for w in c["wall_times_s"])
                 + f" | {c['wall_per_simulated_s']:.3f} | {c['real_time_factor']:.2f} | {c['steps']} | {c['us_per_step']:.2f} |")
    return "\n".join(L).replace("|dr|", "\\|Δr\\|")  # a bare | would split the table cell


def jsonable(o):
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return o


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="short smoke run")
    p.add_argument("--out", type=Path, default=None, help="output directory (default: next to this file; "
                                                           "--quick: a temporary directory)")
    p.add_argument("--full-escalation-check", action="store_true",
                   help="also run the 3x-friction drop with the full model (slow, > 100 s)")
    p.add_argument("--choice", type=int, nargs=2, metavar=("MODES", "SUBSTEPS"), default=None,
                   help="use this reduced configuration for the substeps sweep, the four cases, the phase "
                        "sweeps, the growth check and the cost instead of the automatic choice (which is "
                        "still computed and stored in results.json under choice.automatic)")
    p.add_argument("--cache", type=Path, default=None, help="pickle of the runs, reused if present")
    a = p.parse_args(argv)
    cfg = Config(a.quick)
    cfg.full_escalation_check = a.full_escalation_check
    cfg.choice = tuple(a.choice) if a.choice else None
    out = a.out or (Path(tempfile.mkdtemp(prefix="rotor_gym_convergence_quick_")) if a.quick else HERE)
    out.mkdir(parents=True, exist_ok=True)
    if a.cache and a.cache.exists():
        CACHE.update(pickle.loads(a.cache.read_bytes()))
    t0 = time.perf_counter()
    try:
        R = study(cfg)
    finally:
        if a.cache:
            a.cache.write_bytes(pickle.dumps(CACHE))
    R["study_wall_time_s"] = time.perf_counter() - t0
    (out / "results.json").write_text(json.dumps(jsonable(R), indent=1))
    figures(cfg, R, out)
    print(tables(cfg, R))
    print(f"\nwrote {out}/results.json and figures; study wall time {R['study_wall_time_s']:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
