"""Docstring sections shared by the environment classes (one text, used by both); the argument
tables are generated from the core's schema of the arguments."""

import re

def _observation_rows() -> str:
    """The observation table of the paper rotor (p = 6), generated from the core's layout."""
    from rotor_gym.observation import layout

    rows = [("Index", "Observation", "Unit", "Normalised by"), ("-" * 7, "-" * 11, "-" * 4, "-" * 13)]
    for b in layout(6, 1, True):
        last = b["start"] + b["len"] - 1
        if b["name"] == "state_q":     # n generalised coordinates: the length depends on the model
            index = f"{b['start']}-..."
        elif b["name"] == "state_v":
            index = "..."
        else:
            index = f"{b['start']}-{last}" if b["len"] > 1 else str(b["start"])
        rows.append((index, b["description"], b["unit"], b["normalised_by"]))
    return "\n".join(f"    | {a} | {o} | {u} | {n} |" for a, o, u, n in rows)


OBSERVATION = """
    ## Observation Space

    ``Box(-10, 10, (21,), float32)`` for the paper rotor (3 AMBs, p = 6 axes); every entry is
    normalised and clipped to +-10. c = smallest TDB clearance (0.2 mm for ``paper``).

""" + _observation_rows() + """

    Sensor signals include Gaussian noise (``sensor_noise_m``, default 0.1 um). Observations are
    never non-finite: a diverging integration ends the episode and repeats the last finite one.
"""

ACTION = """
    ## Action Space

    ``Box(-1, 1, (6,), float32)``: one value per AMB axis (AMB-CD1 x, y, AMB-CD2 x, y, AMB-ES x, y).
    Values outside [-1, 1] are clipped. The currents are held over the control period T (zero-order
    hold; default T = 1 ms, ``control_period_s``) and saturate at +-i_max.

    | ``action_mode`` | current of axis j (A)                                            |
    |-----------------|------------------------------------------------------------------|
    | ``"direct"``    | a_j * i_max                                                      |
    | ``"residual"``  | i_LQR,j + a_j * ``residual_scale`` * i_max (default scale 0.2)   |

    i_LQR is the baseline LQR with integral action and Kalman filter (``rotor_gym.lqr``), designed
    for the same period T at the middle of the speed range; it restarts when the power returns.
    A zero action in residual mode therefore reproduces the baseline.
"""

REWARDS = """
    ## Rewards

    Per step (r_j radial sensor displacement of AMB j, F_k peak force of TDB k during the step,
    F_ref = 10 kN, i applied currents)::

        r_displacement = -w_d * mean_j min((r_j / c)^2, 4)
        r_force        = -w_f * sum_k F_k / F_ref
        r_current      = -w_u * mean_i (i_i / i_max)^2
        r_levitated    = +w_l * [levitated]
        reward = r_displacement + r_force + r_current + r_levitated (- penalty on a catastrophic end)

    Defaults w_d = 1, w_f = 1, w_u = 0.1, w_l = 1, penalty 100 (``reward_weights``). *Levitated*:
    power on, no TDB contact during the step, every sensor's radial displacement below
    ``levitated_tolerance`` * c (default 0.25 c = 50 um).

    ``info`` holds each term (``reward_displacement``, ``reward_force``, ``reward_current``,
    ``reward_levitated``, ``reward_termination``), ``tdb_force_n`` (peak per TDB in the step),
    ``tdb_x_m``/``tdb_y_m`` (rotor centre at each TDB), ``impacts`` (rising crossings of 10 kN per
    TDB since the first observation), ``impacts_after_power``, ``currents_a``, ``levitated``,
    ``levitated_time_s`` (uninterrupted), ``power_on``, ``time_since_power_s``, ``diverged``,
    ``is_success``, the episode's ``speed_hz``, ``unbalance_gmm``, ``phase_deg``, ``power_loss_s``,
    ``reset_bank_entry`` (the reset-bank entry the episode started from, -1 for a direct reset),
    and the episode's simulated plant (domain randomisation; nominal by default):
    ``amb_current_stiffness_scale``, ``amb_negative_stiffness_scale`` and ``amb_max_current_scale``
    (per AMB), ``sensor_bias_m`` (per
    sensor channel, m), ``sensor_noise_m`` (m), ``tdb_support_stiffness_scale``,
    ``tdb_support_damping_scale`` and ``tdb_friction_dynamic`` (mu_d; per TDB).
"""

EPISODE_END = """
    ## Episode End

    1. Termination (catastrophic): the integration diverged (``info["diverged"]``), or a TDB force
       exceeded ``force_limit_n`` (default 100 kN). The penalty is subtracted once.
    2. Truncation: ``max_episode_steps`` steps (registered default: {steps} steps = {seconds} s at T = 1 ms).

    There is no termination on success: ``info["is_success"]`` is true while the rotor has been
    levitated without interruption for ``success_hold_time_s`` (default 50 ms), so at the end
    of an episode it says whether the rotor was re-levitated and held.
"""

#: Rows of the Python-side arguments (objects, not core options).
PYTHON_ROWS = [
    ("rotor", '``"paper"``', "preset name, rotor file path or ``rotor_gym.Rotor``"),
    ("lqr_weights", "``LqrWeights()``", "weights of the baseline design (``rotor_gym.lqr``)"),
    ("render_mode", "None", '``"rgb_array"``: TDB orbits with force indicators; ``"human"``: the same in a live '
                            'matplotlib window (needs a display). ``metadata["render_fps"]``: control rate / 20 (50 at 1 ms)'),
]


def _default(value: object) -> str:
    if isinstance(value, list):
        return "(" + ", ".join(_default(v) for v in value) + ")"
    if isinstance(value, dict):
        return "see Rewards"
    if isinstance(value, str):
        return f'``"{value}"``'
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _description(text: str) -> str:
    """A schema description (a Rust doc comment) as one line, rustdoc links unwrapped."""
    return re.sub(r"\[`([^`]*)`\]", r"\1", " ".join(text.split()))


def argument_rows(task: str) -> list[tuple[str, str, str]]:
    """(argument, default, meaning) of every constructor argument of the task's env: the
    core's schema (rust/rotor-core/src/env/config.rs) in its field order, then the Python-side
    arguments."""
    from rotor_gym.envs.config import env_schema, task_defaults

    props = env_schema()["properties"]
    defs = env_schema().get("$defs", {})
    rows = []
    for name, default in task_defaults(task).items():
        prop = props[name]
        text = prop.get("description") or defs.get(prop.get("$ref", "").split("/")[-1], {}).get("description", "")
        rows.append((name, _default(default), _description(text)))
    return rows + PYTHON_ROWS


def arguments_table(task: str, indent: str = "    ", code: str = "``") -> str:
    """The markdown argument table of the task's env (docstrings; docs/environments.md with
    ``code="`"``)."""
    rows = [(code + a + code, d.replace("``", code), m.replace("``", code)) for a, d, m in argument_rows(task)]
    header = [("Argument", "Default", "Meaning"), ("-" * 8, "-" * 7, "-" * 7)]
    return "\n".join(f"{indent}| {a} | {d} | {m} |" for a, d, m in header + rows) + "\n"

