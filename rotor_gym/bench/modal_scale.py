"""Section ``modal``: the damped modal analysis at scale (issue 13, item 4) — ``Rotor.modal`` on a
uniform 1.5 m, Ø 80 mm steel shaft on three damped supports, subdivided into 250 and 500
Timoshenko elements (2 008 / 4 008 first-order states), at 100 Hz, against SciPy's sparse
shift-invert Arnoldi (ARPACK, ``scipy.sparse.linalg.eigs(sigma=0)``, what ROSS's ``sparse=True``
path calls) on the same pencil from ``Rotor.matrices()``, in the same worker.

Both return the lowest modes; the row records their wall times (median of the repeats) and the
largest relative difference of the damped frequencies of the modes both found."""

from __future__ import annotations

from typing import Any

from rotor_gym.bench.settings import Settings
from rotor_gym.bench.workers import median, run_worker

#: The benchmark rotor as a rotor file (docs/rotor-file.md): ``{count}`` elements of 1.5 m / count.
ROTOR_TOML = """name = "uniform-{count}"
[material]
youngs_modulus = 2.11e11
shear_modulus = 8.12e10
density = 7810.0
[[shaft]]
length = {length!r}
outer_diameter = 0.08
inner_diameter = 0.0
count = {count}
[damping]
rayleigh_alpha = 0.0
rayleigh_beta = 2.0e-5
{supports}"""

_SUPPORT = """[[support]]
node = {node}
kxx = 1.0e7
kyy = 1.0e7
cxx = 2.0e3
cyy = 2.0e3
"""


def rotor_toml(count: int) -> str:
    """The benchmark rotor with ``count`` elements (supports at 10 %, 50 % and 90 % of its length)."""
    supports = "".join(_SUPPORT.format(node=n) for n in (count // 10, count // 2, count - count // 10))
    return ROTOR_TOML.format(count=count, length=1.5 / count, supports=supports)


_WORKER = r"""
import json, sys, time
import numpy as np, scipy.sparse as sp, scipy.sparse.linalg as sla
from rotor_gym import Rotor
spec = json.loads(sys.argv[1])
rotor = Rotor.from_toml_str(spec["toml"], "bench")
omega = 2 * np.pi * spec["speed_hz"]
ours, theirs = [], []
for _ in range(spec["repeats"]):
    t = time.perf_counter(); result = rotor.modal(speed_hz=spec["speed_hz"], modes=spec["modes"]); ours.append(time.perf_counter() - t)
for _ in range(spec["repeats"]):
    t = time.perf_counter()
    m = rotor.matrices()
    n = m["M"].shape[0]
    M, K, D = sp.csc_matrix(m["M"]), sp.csc_matrix(m["K"]), sp.csc_matrix(m["C"] + omega * m["G"])
    I = sp.identity(n, format="csc")
    # First-order pencil A x = lambda B x, x = [q; q'] (as ROSS builds it).
    A = sp.bmat([[None, I], [-K, -D]], format="csc")
    B = sp.bmat([[I, None], [None, M]], format="csc")
    values = sla.eigs(A, k=2 * spec["modes"] + 4, M=B, sigma=0.0, which="LM", return_eigenvectors=False)
    theirs.append(time.perf_counter() - t)
damped_hz = np.sort(np.abs(values.imag[values.imag > 1e-6]) / (2 * np.pi))
mine = sorted(mode.damped_frequency_hz for mode in result.modes)
k = min(len(mine), len(damped_hz))
worst = max(abs(a - b) / b for a, b in zip(mine[:k], damped_hz[:k])) if k else float("nan")
print(json.dumps({"ours_s": ours, "scipy_s": theirs, "modes": len(mine), "compared": k, "worst_relative_difference": worst,
                  "states": 2 * n}))
"""


def modal_section(s: Settings) -> dict[str, Any]:
    rows = []
    for count in s.modal_elements:
        out = run_worker(_WORKER, {"toml": rotor_toml(count), "speed_hz": 100.0, "modes": s.modal_modes, "repeats": s.modal_repeats},
                         threads=1)
        ours, theirs = median(out["ours_s"]), median(out["scipy_s"])
        rows.append({"elements": count, "states": out["states"], "modes": s.modal_modes, "median_s": ours,
                     "scipy_sparse_shift_invert_s": theirs, "speedup_vs_scipy": theirs / ours,
                     "modes_compared": out["compared"], "worst_relative_frequency_difference": out["worst_relative_difference"],
                     "runs_s": out["ours_s"], "scipy_runs_s": out["scipy_s"]})
    return {"workload": "Rotor.modal (damped) at 100 Hz, uniform shaft on 3 supports, 1 thread, vs SciPy ARPACK shift-invert "
                        "on the same pencil", "rows": rows}
