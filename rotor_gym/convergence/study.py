"""The study itself: each section of docs/convergence.md fills one entry of the results dict
(``results.json``), in the order of the document. The simulations run one at a time through
`Runs` (the machine is shared)."""

from __future__ import annotations

import os
import platform
import statistics

import numpy as np

from rotor_gym.convergence.metrics import (divergence_rate, envelope, impacts, orbit_diff, passes, peaks, rel_err,
                                           separation_time, stats3, summary, whirl_metrics)
from rotor_gym.convergence.runs import Runs
from rotor_gym.convergence.settings import CASES, SEP_THRESHOLD, TDBS, Config

#: The TDB entries changed in every TDB of the paper preset for the growth-check variants (None: the preset).
VARIANTS = {"paper (mu_d 0.1, mu_s 0.2)": None,
            "no friction (mu 0)": {"friction_dynamic": 0.0, "friction_static": 0.0},
            "2x friction (mu_d 0.2, mu_s 0.4)": {"friction_dynamic": 0.2, "friction_static": 0.4},
            "3x friction (mu_d 0.3, mu_s 0.6)": {"friction_dynamic": 0.3, "friction_static": 0.6},
            "no support damping (c_t 0)": {"support_damping": 0.0}}
#: Whirl metrics are taken after this time (s), past the first fall onto the TDBs.
WHIRL_FROM_S = 0.02


def case_key(case) -> str:
    return f"{case[0]:g}Hz_{case[1]:g}gmm"


def study(cfg: Config, runs: Runs) -> dict:
    """Every section, in order; returns the results dict of ``results.json`` (without the wall time)."""
    R: dict = {"config": {k: v for k, v in vars(cfg).items() if k != "check_duration"},
               "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                           "loadavg_start": os.getloadavg()}}
    R["config"]["sep_threshold_m"] = SEP_THRESHOLD
    for section in (tolerance, windows, reduced, cases, phases, growth, growth_variants, cost):
        section(cfg, runs, R)
    R["machine"]["loadavg_end"] = os.getloadavg()
    return R


def tolerance(cfg: Config, runs: Runs, R: dict) -> None:
    """1. The full model vs its tolerance at 50 Hz / 0 and 150 Hz / 500 g mm (R['tolerance'])."""
    D = cfg.duration
    print("1. full-model tolerance convergence", flush=True)
    R["tolerance"] = {}
    for case in [(50.0, 0.0), (150.0, 500.0)]:
        ck = case_key(case)
        rows = []
        for tol in cfg.tolerances:
            r = runs.full(*case, 0.0, D, tol)
            rows.append({"tolerance": tol, **summary(r)})
        cdur = cfg.check_duration.get(case, cfg.check_duration_default)
        chk = runs.full(*case, 0.0, cdur, cfg.check_tol)
        rows.append({"tolerance": cfg.check_tol, "duration_s": cdur, **summary(chk)})
        # separation between successive tolerances, and each vs the tightest
        tol_runs = [runs.full(*case, 0.0, D, tl) for tl in cfg.tolerances] + [chk]
        for i, row in enumerate(rows[:-1]):
            nxt = tol_runs[i + 1]
            row["separation_vs_next_tighter_s"] = separation_time(tol_runs[i], nxt)
            t_common = min(tol_runs[i]["t"][-1], nxt["t"][-1])
            row["max_dr_vs_next_tighter_um"] = orbit_diff(tol_runs[i], nxt, t_common)[0]
            row["compared_over_s"] = float(t_common)
        R["tolerance"][ck] = rows


def windows(cfg: Config, runs: Runs, R: dict) -> None:
    """The deterministic window of each case: the reference vs one decade tighter (R['window'])."""
    D, ref_tol = cfg.duration, cfg.ref_tol
    print("deterministic windows (full ref vs one decade tighter)", flush=True)
    R["window"] = {}
    for case in CASES:
        ck = case_key(case)
        ref = runs.full(*case, 0.0, D, ref_tol)
        cdur = cfg.check_duration.get(case, cfg.check_duration_default)
        chk = runs.full(*case, 0.0, cdur, cfg.check_tol)
        ts = separation_time(ref, chk)
        w = ts if ts is not None else float(min(ref["t"][-1], chk["t"][-1]))
        w = float(np.floor(w * 1e3) / 1e3)  # whole ms
        R["window"][ck] = {"separation_ref_vs_tighter_s": ts, "window_s": w, "compared_over_s": cdur,
                           "max_dr_ref_vs_tighter_um": orbit_diff(ref, chk, cdur)[0],
                           "max_dr_in_window_um": orbit_diff(ref, chk, w)[0],
                           "divergence_rate_ref_vs_tighter_per_s": divergence_rate(ref, chk)}


def reduced(cfg: Config, runs: Runs, R: dict) -> None:
    """2. The reduced model vs modes and substeps, its robustness over the phases, and the choice of
    modes and substeps used by the later sections (R['modes'], R['substeps'], R['robustness'], R['choice'])."""
    D, ref_tol = cfg.duration, cfg.ref_tol
    W = {k: v["window_s"] for k, v in R["window"].items()}
    print("2. reduced-model convergence", flush=True)
    R["modes"], R["substeps"] = {}, {}

    def reduced_row(case, modes, substeps):
        ck = case_key(case)
        ref = runs.full(*case, 0.0, D, ref_tol)
        r = runs.red(*case, 0.0, D, modes, substeps)
        w = W[ck]
        ref_w = runs.full(*case, 0.0, w, ref_tol) if w < D - 1e-9 else ref
        r_w = runs.red(*case, 0.0, w, modes, substeps) if w < D - 1e-9 else r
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
        ck = case_key(case)
        R["modes"][ck] = [reduced_row(case, m, 10) for m in cfg.modes]
    # modes: the smallest count passing the acceptance test on the 50 Hz drop (every TDB peak
    # within 2 % of the full reference, equal impact counts) at 10 substeps. The 150 Hz/500 g mm
    # case is chaotic after ~30-50 ms, so it is judged statistically (section 4), not here.
    m_ok = [row["modes"] for row in R["modes"]["50Hz_0gmm"] if row["passes_2pct_equal_impacts"]]
    auto_modes = m_ok[0] if m_ok else None  # None: no mode count passes
    best_modes = cfg.choice[0] if cfg.choice else (auto_modes or cfg.modes[-1])
    for case in [(50.0, 0.0), (150.0, 500.0)]:
        ck = case_key(case)
        R["substeps"][ck] = [reduced_row(case, best_modes, s) for s in cfg.substeps]
    s_ok = [row["substeps"] for row in R["substeps"]["50Hz_0gmm"] if row["passes_2pct_equal_impacts"]]

    # robustness: the fixed-step reduced model has no fallback when the contact Newton iteration
    # fails, so count divergences over the 16 unbalance phases at 150 Hz / 500 g mm (the hard case)
    print("   robustness of the reduced model over the 150 Hz phases", flush=True)
    R["robustness"] = {}
    grid = sorted(set(cfg.robust_grid) | {(best_modes, s) for s in s_ok if s <= 20})
    for m, s in grid:
        phase_runs = [runs.red(150.0, 500.0, p, D, m, s) for p in cfg.phases]
        R["robustness"][f"{m}_{s}"] = {
            "modes": m, "substeps": s, "phases": len(phase_runs),
            "diverged_phases_deg": [p for p, r in zip(cfg.phases, phase_runs) if r["diverged"]],
            "diverged_at_s": [r["simulated_time_s"] for r in phase_runs if r["diverged"]],
            "messages": sorted({r["diverged"] for r in phase_runs if r["diverged"]})}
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


def cases(cfg: Config, runs: Runs, R: dict) -> None:
    """3. The four cases: the chosen and the 16/10 reduced model vs the full reference (R['cases'])."""
    D, ref_tol = cfg.duration, cfg.ref_tol
    W = {k: v["window_s"] for k, v in R["window"].items()}
    M, S = R["choice"]["modes"], R["choice"]["substeps"]
    print("3. four cases", flush=True)
    R["cases"] = {}
    for case in CASES:
        ck = case_key(case)
        ref = runs.full(*case, 0.0, D, ref_tol)
        rows = {}
        for label, (m, s) in {"chosen": (M, S), "modes16_substeps10": (16, 10)}.items():
            r = runs.red(*case, 0.0, D, m, s)
            w = W[ck]
            ref_w = runs.full(*case, 0.0, w, ref_tol) if w < D - 1e-9 else ref
            r_w = runs.red(*case, 0.0, w, m, s) if w < D - 1e-9 else r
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


def phases(cfg: Config, runs: Runs, R: dict) -> None:
    """4. Statistics over the unbalance phases at 150 and 50 Hz with 500 g mm (R['phases'])."""
    D, ref_tol = cfg.duration, cfg.ref_tol
    M, S = R["choice"]["modes"], R["choice"]["substeps"]
    print("4. phase sweeps", flush=True)
    R["phases"] = {}
    for speed in (150.0, 50.0):
        ck = f"{speed:g}Hz_500gmm"
        ens = {f"full_tol{ref_tol:g}": [runs.full(speed, 500.0, p, D, ref_tol) for p in cfg.phases],
               f"reduced_{M}_{S}": [runs.red(speed, 500.0, p, D, M, S) for p in cfg.phases]}
        if (M, S) != (16, 10):
            ens["reduced_16_10"] = [runs.red(speed, 500.0, p, D, 16, 10) for p in cfg.phases]
        if speed == 150.0 and cfg.sweep_second_tol:
            ens[f"full_tol{cfg.sweep_second_tol:g}"] = [runs.full(speed, 500.0, p, D, cfg.sweep_second_tol) for p in cfg.phases]
        out = {}
        for name, all_runs in ens.items():
            complete = [r for r in all_runs if not r["diverged"]]  # statistics over complete drops only
            out[name] = {
                "per_phase": [{"phase_deg": p, **summary(r)} for p, r in zip(cfg.phases, all_runs)],
                "n_complete": len(complete),
                "diverged_phases_deg": [p for p, r in zip(cfg.phases, all_runs) if r["diverged"]],
                "peak_force_n": {n: stats3([r["tdb"][n]["peak_force_n"] for r in complete]) for n in TDBS},
                "impacts": {n: stats3([r["tdb"][n]["impacts_over_10kn"] for r in complete]) for n in TDBS},
                "max_peak_any_tdb_n": float(max(max(peaks(r)) for r in complete)),
                "total_impacts": {n: int(sum(r["tdb"][n]["impacts_over_10kn"] for r in complete)) for n in TDBS},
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


def growth(cfg: Config, runs: Runs, R: dict) -> None:
    """5. Growth check at 150 Hz / 500 g mm, phase 0: force envelopes, whirl and sliding (R['growth'])."""
    D, ref_tol = cfg.duration, cfg.ref_tol
    M, S = R["choice"]["modes"], R["choice"]["substeps"]
    print("5. growth check", flush=True)
    G = runs.growth(150.0, 500.0, 0.0, cfg.growth_duration, M, S)
    Gf = runs.full(150.0, 500.0, 0.0, cfg.growth_duration, ref_tol)
    # the Simulation-API loop must reproduce drop() (same start, same steps)
    dchk = runs.red(150.0, 500.0, 0.0, D, M, S)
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
    t_from = WHIRL_FROM_S
    R["growth"]["whirl_reduced"] = {n: whirl_metrics(G["x"][j], G["y"][j], G["t"], G["vr"][j], G["pen"][j],
                                                     radius=runs.rotor.tdbs[j]["radius"], t_from=t_from)
                                    for j, n in enumerate(TDBS)}
    R["growth"]["whirl_full"] = {n: whirl_metrics(Gf["x"][j], Gf["y"][j], Gf["t"], t_from=t_from)
                                 for j, n in enumerate(TDBS)}
    # whirl over the 150 Hz phase sweep (full reference), TDB-ES
    R["growth"]["whirl_phase_sweep_full_es_hz"] = [
        whirl_metrics(r["x"][2], r["y"][2], r["t"], t_from=t_from)["mean_whirl_hz_overall"]
        for r in [runs.full(150.0, 500.0, p, D, ref_tol) for p in cfg.phases]]
    R["growth"]["whirl_phase_sweep_reduced_es_hz"] = [
        whirl_metrics(r["x"][2], r["y"][2], r["t"], t_from=t_from)["mean_whirl_hz_overall"]
        for r in [runs.red(150.0, 500.0, p, D, M, S) for p in cfg.phases]]
    # friction work rate vs support damping dissipation is not observable from Python; the ratio
    # friction / contact normal force tells whether contacts slide at mu_d
    c = G["pen"][2] > 5e-6
    R["growth"]["es_friction_ratio_when_pen_over_5um"] = stats3(np.abs(G["fric"][2][c]) / G["fcn"][2][c]) if c.any() else None
    R["growth"]["max_penetration_um"] = {n: float(G["pen"][j].max() * 1e6) for j, n in enumerate(TDBS)}


def growth_variants(cfg: Config, runs: Runs, R: dict) -> None:
    """5b. What bounds the forces: the same drop (reduced, phase 0) with friction or support damping
    changed in every TDB (R['growth']['variants']); optionally the 3x-friction drop with the full model."""
    ref_tol = cfg.ref_tol
    M, S = R["choice"]["modes"], R["choice"]["substeps"]
    t_from = WHIRL_FROM_S
    R["growth"]["variants"] = {}
    for name, var in VARIANTS.items():
        r = runs.run(150.0, 500.0, 0.0, cfg.growth_duration, "reduced", modes=M, substeps=S, variant=var)
        tb_v, env_v = envelope(r["t"], r["f"])
        h = len(tb_v) // 2
        over = np.nonzero(r["f"].max(axis=0) > 1e5)[0]
        R["growth"]["variants"][name] = {
            **summary(r), "simulated_time_s": r["simulated_time_s"],
            "max_first_half_n": env_v[:, :h].max(axis=1).tolist(), "max_second_half_n": env_v[:, h:].max(axis=1).tolist(),
            "es_mean_whirl_hz": whirl_metrics(r["x"][2], r["y"][2], r["t"], t_from=t_from)["mean_whirl_hz_overall"],
            "es_net_revolutions": whirl_metrics(r["x"][2], r["y"][2], r["t"], t_from=t_from)["net_revolutions"],
            "time_force_first_over_100kn_s": float(r["t"][over[0]]) if len(over) else None}
    # optional (slow: the adaptive steps shrink as the forces escalate, > 100 s for 0.1 s): the
    # escalation at 3x friction with the full model, one decade looser than the reference
    if cfg.full_escalation_check:
        rf = runs.run(150.0, 500.0, 0.0, min(0.1, cfg.growth_duration), "full", tol=10 * ref_tol,
                      variant=VARIANTS["3x friction (mu_d 0.3, mu_s 0.6)"])
        R["growth"]["variant_3x_friction_full"] = {
            **summary(rf), "simulated_time_s": rf["simulated_time_s"], "tolerance": 10 * ref_tol,
            "es_mean_whirl_hz": whirl_metrics(rf["x"][2], rf["y"][2], rf["t"], t_from=t_from)["mean_whirl_hz_overall"],
            "time_force_first_over_100kn_s": (float(rf["t"][np.nonzero(rf["f"].max(axis=0) > 1e5)[0][0]])
                                              if (rf["f"] > 1e5).any() else None)}


def cost(cfg: Config, runs: Runs, R: dict) -> None:
    """6. Cost: fresh repeats of the 50 Hz drop without unbalance (R['cost'])."""
    D, ref_tol = cfg.duration, cfg.ref_tol
    M, S = R["choice"]["modes"], R["choice"]["substeps"]
    print("6. cost (fresh repeats, 50 Hz no unbalance)", flush=True)
    R["cost"] = {}
    for label, kw in {f"reduced_{M}_{S}": dict(model="reduced", modes=M, substeps=S),
                      "reduced_16_10": dict(model="reduced", modes=16, substeps=10),
                      f"full_tol{ref_tol:g}": dict(model="full", tol=ref_tol),
                      "full_tol1e-09": dict(model="full", tol=1e-9)}.items():
        walls, steps, pk = [], None, None
        for i in range(cfg.repeats):
            ckey = ("cost", label, D, i)
            if ckey not in runs.cache:
                r = runs.run(50.0, 0.0, 0.0, D, fresh=True, **kw)
                runs.cache[ckey] = {"wall_time_s": r["wall_time_s"], "steps": r["steps"], "peaks": peaks(r)}
            c = runs.cache[ckey]
            walls.append(c["wall_time_s"])
            steps = c["steps"]
            pk = c["peaks"]
        cached = runs.run(50.0, 0.0, 0.0, D, **kw)
        R["cost"][label] = {"wall_times_s": walls, "median_wall_s": statistics.median(walls),
                            "wall_per_simulated_s": statistics.median(walls) / D,
                            "real_time_factor": D / statistics.median(walls),
                            "steps": steps, "us_per_step": 1e6 * statistics.median(walls) / steps,
                            "deterministic": None if pk is None else pk == peaks(cached)}
