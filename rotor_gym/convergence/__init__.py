"""Convergence study of the rotor drop (``rotor-gym convergence``, docs/convergence.md): the
full-order reference vs its tolerance, the Craig-Bampton reduced model vs modes and substeps,
the four paper cases, unbalance-phase statistics in the chaotic regime, a growth check of the
TDB forces, and the cost.

    rotor-gym convergence --out docs/convergence   # the study of docs/convergence.md (~16 min, 1 core)
    rotor-gym convergence --quick                  # smoke run: short drops, few phases (~40 s)
    rotor-gym convergence --cache C.pkl --choice 32 10 --out docs/convergence  # a given reduced configuration

Writes ``results.json`` (the numbers of every table in docs/convergence.md) and the figures
``*.png`` into ``--out`` and prints the markdown tables of docs/convergence.md. Simulations run
one at a time (the machine is shared); ``--cache FILE`` pickles every run so that figures and
tables can be redone without simulating again.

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

Modules: ``settings`` (cases, thresholds, `Config` of the full and the quick run), ``runs``
(the cached drops), ``metrics`` (figures of merit of a run or a pair of runs), ``study`` (one
function per section of the document), ``tables``, ``figures`` and ``cli``.
"""

from rotor_gym.convergence.cli import add_parser, run

__all__ = ["add_parser", "run"]
