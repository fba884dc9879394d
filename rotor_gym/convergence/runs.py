"""Running the drops of the study, each once: `Runs` caches every run (optionally in a pickle,
``--cache FILE``) so that tables and figures can be redone without simulating again."""

from __future__ import annotations

import time
from typing import Any, Optional

import numpy as np

import rotor_gym as rg
from rotor_gym.simulation import simulation_defaults
from rotor_gym.convergence.settings import TDBS


def key_of(speed, unb, phase, duration, model, modes=16, substeps=10, tol=1e-9, integrator="hht"):
    if model == "full":
        return ("full", speed, unb, phase, round(duration, 6), tol)
    key = ("reduced", speed, unb, phase, round(duration, 6), modes, substeps)
    return key if integrator == "hht" else key + (integrator,)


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


class Runs:
    """The paper preset and the cache of every run of one study (keys: `key_of`)."""

    def __init__(self, cache: Optional[dict] = None, integrator: str = "hht"):
        self.rotor = rg.Rotor.preset("paper")
        self.cache: dict = {} if cache is None else cache
        #: The reduced model's contact-period integrator ("hht" or "modal").
        self.integrator = integrator

    def run(self, speed, unb, phase, duration, model, modes=16, substeps=10, tol=1e-9, fresh=False, variant=None):
        """One drop (cached). Returns a dict: tdb metrics, steps, wall time, traces as arrays.
        variant: None (paper preset) or a dict of TDB entries to override (see variant_rotor)."""
        key = key_of(speed, unb, phase, duration, model, modes, substeps, tol, self.integrator)
        if variant:
            key = key + tuple(sorted(variant.items()))
        if key in self.cache and not fresh:
            return self.cache[key]
        d = rg.drop(variant_rotor(**variant) if variant else self.rotor, speed_hz=speed, unbalance_gmm=unb,
                    phase_deg=phase, duration=duration, model=model, modes=modes, substeps=substeps, tolerance=tol,
                    integrator=self.integrator)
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
            self.cache[key] = out
        return out

    def full(self, speed, unb, phase, duration, tol):
        return self.run(speed, unb, phase, duration, "full", tol=tol)

    def red(self, speed, unb, phase, duration, modes, substeps):
        return self.run(speed, unb, phase, duration, "reduced", modes=modes, substeps=substeps)

    def growth(self, speed, unb, phase, duration, modes, substeps) -> dict[str, Any]:
        """The reduced drop through the Simulation API, sampled per control period, with the
        contact state (penetration, sliding velocity, friction, normal force) that drop() does not trace."""
        key = ("growth", speed, unb, phase, duration, modes, substeps, self.integrator)
        if key in self.cache:
            return self.cache[key]
        t0 = time.perf_counter()
        sim = rg.Simulation(self.rotor, speed_hz=speed, model="reduced", modes=modes, substeps=substeps,
                            unbalance_gmm=unb, phase_deg=phase, integrator=self.integrator)
        sim.levitate_static()
        sim.fault = "power_loss"
        nodes = [t["node"] for t in self.rotor.tdbs]
        n = int(round(duration / simulation_defaults()["control_period"]))  # samples, one per control period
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
        self.cache[key] = out
        return out
