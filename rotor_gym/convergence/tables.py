"""The markdown tables of docs/convergence.md, from the results dict."""

from __future__ import annotations

from rotor_gym.convergence.metrics import fmt_time
from rotor_gym.convergence.settings import TDBS, Config


def tables(cfg: Config, R: dict) -> str:
    """The markdown tables of docs/convergence.md (copied there unchanged)."""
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
