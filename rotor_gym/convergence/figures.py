"""The figures of docs/convergence.md, from the results dict and the cached runs (needs matplotlib)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rotor_gym.convergence.metrics import dr_series, fmt_time
from rotor_gym.convergence.runs import Runs
from rotor_gym.convergence.settings import CASES, CLEARANCE, SEP_THRESHOLD, TDBS, Config
from rotor_gym.convergence.study import case_key


def figures(cfg: Config, runs: Runs, R: dict, out: Path) -> None:
    """Write the figures of docs/convergence.md (``*.png``) into `out`."""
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
    for sweep, xkey, xlabel in [("modes", "modes", "fixed-interface modes (substeps 10)"),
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
        ck = case_key(case)
        ref = runs.full(*case, 0.0, D, ref_tol)
        r = runs.red(*case, 0.0, D, M, S)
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
        t2, dr2 = dr_series(runs.full(*case, 0.0, cfg.check_duration.get(case, cfg.check_duration_default), cfg.check_tol), ref)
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
    G = runs.growth(150.0, 500.0, 0.0, cfg.growth_duration, M, S)
    Gf = runs.full(150.0, 500.0, 0.0, cfg.growth_duration, ref_tol)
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
    ax[2].axhline(2 * np.pi * 150 * runs.rotor.tdbs[2]["radius"], color="k", lw=0.8, ls=":", label="spin surface speed omega R")
    ax[2].set(xlabel="time (s)", ylabel="m/s", title="sliding velocity at the ES (reduced): always sliding, never rolling")
    ax[2].legend(fontsize=7)
    ax[2].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "growth_150Hz_500gmm.png", dpi=120)
    plt.close(fig)
