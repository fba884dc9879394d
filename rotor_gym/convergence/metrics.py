"""Figures of merit of one run or of a pair of runs (see the definitions in the package docstring)."""

from __future__ import annotations

import numpy as np

from rotor_gym.convergence.settings import CLEARANCE, SEP_THRESHOLD, TDBS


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
    """The acceptance test of docs/convergence.md: every TDB peak within tol_pct % and equal impact counts."""
    return all(abs(e) <= tol_pct for e in rel_err(a, ref)) and impacts(a) == impacts(ref)


def fmt_time(t):
    return "never" if t is None else f"{1e3 * t:.1f} ms"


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
