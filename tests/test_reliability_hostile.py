"""Issue 16, reliability against hostile-but-realistic use: a regression test per reported item.

Hangs and aborts are tested in child processes with a generous timeout, so a regression fails
the test instead of hanging or killing pytest. Those timeouts are hang detectors, not speed
targets: each is ≥ 10x the measured time, which is written next to it.
"""

from __future__ import annotations

import math
import os
import pickle
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import rotor_gym
from rotor_gym import Rotor, RotorFileError
from rotor_gym.envs.drop import RotorDropEnv

DATA = Path(__file__).parent / "data"
MINIMAL = 'name = "t"\n[material]\nyoungs_modulus = 2.11e11\nshear_modulus = 8.12e10\ndensity = 7810.0\n'
SHAFT = "[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\n"


def run_child(code: str, timeout: float, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


# --- 1. deadlock: one env used from several Python threads -------------------------------------

THREADS_CHILD = """
    import pickle, threading
    import gymnasium as gym, numpy as np
    import rotor_gym
    from rotor_gym.envs.drop import RotorDropEnv

    env = RotorDropEnv(action_mode="residual", power_loss_range_s=0.02)
    env.reset(seed=0)
    errors = []
    def stepper():
        try:
            for _ in range(40):
                env.step(np.zeros(6, np.float32))
        except Exception as e:
            errors.append(repr(e))
    def pickler():
        try:
            for _ in range(10):
                pickle.loads(pickle.dumps(env))
        except Exception as e:
            errors.append(repr(e))
    threads = [threading.Thread(target=stepper), threading.Thread(target=stepper), threading.Thread(target=pickler)]
    [t.start() for t in threads]; [t.join() for t in threads]
    # Serialised and atomic: every step of both threads happened, one after the other.
    obs, r, term, trunc, info = env.step(np.zeros(6, np.float32))
    assert info["elapsed_steps"] == 81 or term, info["elapsed_steps"]

    venv = gym.make_vec("RotorDrop-v0", num_envs=2, action_mode="residual", power_loss_range_s=0.02)
    venv.reset(seed=1)
    def vstep():
        try:
            for _ in range(30):
                venv.step(np.zeros((2, 6), np.float32))
        except Exception as e:
            errors.append(repr(e))
    threads = [threading.Thread(target=vstep) for _ in range(2)]
    [t.start() for t in threads]; [t.join() for t in threads]

    sim = rotor_gym.Simulation(rotor_gym.Rotor.preset("paper"), speed_hz=50.0)
    sim.levitate_static()
    def srun():
        try:
            for _ in range(5):
                sim.run(20); _ = sim.time
        except Exception as e:
            errors.append(repr(e))
    threads = [threading.Thread(target=srun) for _ in range(2)]
    [t.start() for t in threads]; [t.join() for t in threads]
    assert abs(sim.time - 200 * 1e-4) < 1e-12, sim.time
    print("OK", errors)
"""


def test_an_env_used_from_several_threads_is_serialised_not_deadlocked():
    # Measured: ~6 s on 2 cores (2026-12-16); before the fix it hung forever.
    r = run_child(THREADS_CHILD, timeout=240)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "OK []" in r.stdout, r.stdout + r.stderr[-2000:]


# --- 2. abort: a tiny file asking for an enormous model ----------------------------------------

def test_a_huge_element_count_is_a_rotor_file_error_not_an_abort():
    text = MINIMAL + "[[shaft]]\nlength = 0.1\nouter_diameter = 0.05\ncount = 100000\n"
    assert len(text) < 200
    code = f"""
        import rotor_gym
        try:
            rotor_gym.Rotor.from_toml_str({text!r}, "evil.toml")
        except rotor_gym.RotorFileError as e:
            print("ERR", e)
    """
    r = run_child(code, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "ERR evil.toml: [[shaft]] entry 0: key 'count'" in r.stdout and "at most 1000" in r.stdout, r.stdout


# --- 3. modal that never returned ----------------------------------------------------------------

def call_with_deadline(f, seconds: float):
    """f() on a daemon thread; fails (instead of hanging) if it has not returned in time."""
    out: dict = {}

    def target():
        try:
            out["value"] = f()
        except BaseException as e:  # noqa: BLE001 - reported below
            out["error"] = e

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f"did not return within {seconds} s (hang)"
    if "error" in out:
        raise out["error"]
    return out["value"]


def test_damped_modal_returns_on_the_rotor_it_hung_on():
    rotor = Rotor.from_toml(DATA / "modal-hang" / "rotor.toml")
    # Measured: 1.1 s (release build, 2026-12-16); it never returned before.
    result = call_with_deadline(lambda: rotor.modal(speed_hz=0.0, modes=8), 120)
    undamped = rotor.undamped_modal(modes=8)
    got = sorted(m.frequency_hz for m in result.modes)
    np.testing.assert_allclose(got, undamped.frequencies_hz[:8], rtol=1e-8)


def random_supported_rotor(rng: np.random.Generator) -> str:
    n = int(rng.integers(3, 40))
    shafts = "".join(
        f"[[shaft]]\nlength = {rng.uniform(0.01, 0.2):.6g}\nouter_diameter = {rng.uniform(0.02, 0.3):.6g}\n" for _ in range(n))
    nodes = sorted(rng.choice(n + 1, size=int(rng.integers(2, 4)), replace=False))
    supports = "".join(f"[[support]]\nnode = {k}\nkxx = {rng.uniform(1e5, 1e9):.6g}\nkyy = {rng.uniform(1e5, 1e9):.6g}\n"
                       f"cxx = {rng.choice([0.0, rng.uniform(0, 1e4)]):.6g}\ncyy = {rng.choice([0.0, rng.uniform(0, 1e4)]):.6g}\n"
                       for k in nodes)
    damping = "" if rng.random() < 0.5 else f"[damping]\nrayleigh_alpha = {rng.uniform(0, 5):.6g}\nrayleigh_beta = {rng.uniform(0, 1e-5):.6g}\n"
    disc = f"[[disc]]\nnode = {int(rng.integers(0, n + 1))}\nmass = {rng.uniform(1, 500):.6g}\npolar_inertia = {rng.uniform(0, 10):.6g}\ndiametral_inertia = {rng.uniform(0, 5):.6g}\n"
    return MINIMAL + shafts + supports + damping + disc


@pytest.mark.parametrize("seed", range(24))
def test_damped_modal_terminates_on_random_supported_rotors(seed):
    rng = np.random.default_rng(1000 + seed)
    rotor = Rotor.from_toml_str(random_supported_rotor(rng), f"random-{seed}")
    speed = float(rng.choice([0.0, rng.uniform(0, 300)]))
    # Measured: ≤ 0.3 s per case; the bound only detects a hang.
    result = call_with_deadline(lambda: rotor.modal(speed_hz=speed, modes=6), 120)
    assert all(math.isfinite(m.frequency_hz) for m in result.modes)


# --- 4. Ctrl-C reaches long Rust work ---------------------------------------------------------

INTERRUPT_CHILD = """
    import sys, time, json
    import numpy as np, gymnasium as gym
    import rotor_gym
    from rotor_gym.envs.drop import RotorDropEnv
    case = sys.argv[1] if len(sys.argv) > 1 else {case!r}
    def work():
        if case == "reset":
            env = RotorDropEnv(action_mode="residual")
            return env, lambda: env.reset(seed=0, options={{"power_loss_s": 9.0, "speed_hz": 150.0, "unbalance_gmm": 1000.0}})
        if case == "vector":
            env = gym.make_vec("RotorDrop-v0", num_envs=8, action_mode="residual")
            return env, lambda: env.reset(seed=0, options={{"power_loss_s": 9.0}})
        if case == "simulation":
            sim = rotor_gym.Simulation(rotor_gym.Rotor.preset("paper"), speed_hz=50.0)
            sim.levitate_static(); sim.fault = "power_loss"
            return sim, lambda: sim.step(10**8)
        if case == "drop":
            return None, lambda: rotor_gym.drop(rotor_gym.Rotor.preset("paper"), speed_hz=150.0, duration=900.0)
        if case == "modal":
            text = open({hang!r}).read()
            rotor = rotor_gym.Rotor.from_toml_str(text.replace("count = 6", "count = 300"), "big")
            # Many speeds: minutes of eigen solves even with the shift-invert Krylov path.
            return rotor, lambda: rotor.campbell([float(s) for s in range(0, 2000, 5)], modes=8)
    obj, f = work()
    print("READY", flush=True)
    try:
        f()
        print("FINISHED")
    except KeyboardInterrupt:
        print("INTERRUPTED", time.time(), flush=True)
    if case in ("reset", "vector"):
        # The env is clearly retired until a reset: stepping says so, a reset works again.
        shape = (8, 6) if case == "vector" else (6,)
        try:
            obj.step(np.zeros(shape, np.float32))
            print("STEPPED")
        except gym.error.ResetNeeded as e:
            print("RESET_NEEDED")
        obj.reset(seed=1, options={{"power_loss_s": 0.02}})
        obj.step(np.zeros(shape, np.float32))
        print("USABLE")
    if case == "simulation":
        t = obj.time
        obj.step(1)
        print("USABLE", abs(obj.time - t - 1e-4) < 1e-12)
"""


@pytest.mark.parametrize("case", ["reset", "vector", "simulation", "drop", "modal"])
def test_ctrl_c_interrupts_long_rust_work(case):
    code = textwrap.dedent(INTERRUPT_CHILD.format(case=case, hang=str(DATA / "modal-hang" / "rotor.toml")))
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = child.stdout.readline()
        assert line.startswith("READY"), line + child.stderr.read()
        time.sleep(1.5)  # well inside the work (each case runs for minutes uninterrupted)
        sent = time.time()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
    finally:
        child.kill()
    assert "INTERRUPTED" in out, out + err[-3000:]
    latency = float(out.split("INTERRUPTED", 1)[1].split()[0]) - sent
    # Measured: 1-30 ms (2026-12-16); 5 s only tells an interruption from a run to completion.
    assert latency < 5.0, latency
    if case in ("reset", "vector"):
        assert "RESET_NEEDED" in out and "USABLE" in out, out + err[-2000:]
    if case == "simulation":
        assert "USABLE True" in out, out + err[-2000:]
    assert child.returncode == 0, err[-2000:]


# --- 8. no leak from envs built on rotor objects ------------------------------------------------

def test_envs_on_fresh_rotor_objects_do_not_accumulate_designs():
    code = """
        import gc, resource
        from rotor_gym import Rotor
        from rotor_gym.envs.drop import RotorDropEnv
        def rss():
            return int(open("/proc/self/statm").read().split()[1]) * 4096
        for i in range(30):
            env = RotorDropEnv(rotor=Rotor.preset("paper")); env.close(); del env; gc.collect()
            if i == 9:
                start = rss()
        print("GROWTH", (rss() - start) / 20)
    """
    r = run_child(code, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    per_env = float(r.stdout.split("GROWTH")[1])
    # Before: 3.6 MB per env (every rotor and design kept). Measured after: ~0 (±0.1 MB noise).
    assert per_env < 0.5e6, per_env


# --- 9. Gymnasium's order: no step before reset; a terminated episode stays ended ---------------

def test_step_before_reset_is_refused():
    env = RotorDropEnv()
    with pytest.raises(ResetNeeded):
        env.step(np.zeros(6, np.float32))
    venv = gym.make_vec("RotorDrop-v0", num_envs=2)
    with pytest.raises(ResetNeeded):
        venv.step(np.zeros((2, 6), np.float32))


def test_stepping_after_termination_returns_the_frozen_terminal_state_with_the_penalty_once():
    env = RotorDropEnv(force_limit_n=1.0, action_mode="direct")  # any contact force ends the episode
    env.reset(seed=0, options={"power_loss_s": 0.05})
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(np.ones(6, np.float32))
        if terminated:
            break
    assert terminated
    assert info["reward_termination"] == -100.0
    t_end = info["time_s"]
    with pytest.warns(UserWarning, match="already returned terminated = True"):
        obs2, reward2, terminated2, _, info2 = env.step(np.zeros(6, np.float32))
    assert terminated2 and reward2 == 0.0
    np.testing.assert_array_equal(obs2, obs)
    assert info2["time_s"] == t_end  # the simulation did not go on


# --- 10. extreme numbers ----------------------------------------------------------------------

@pytest.mark.parametrize("extra, key", [
    ("[[shaft]]\nlength = 1e308\nouter_diameter = 0.05\n", "length"),
    ("[[shaft]]\nlength = 0.1\nouter_diameter = 1e308\n", "outer_diameter"),
    (SHAFT + "[[disc]]\nnode = 1\nmass = 1e200\npolar_inertia = 0.0\ndiametral_inertia = 0.0\n", "mass"),
    (SHAFT + '[[tdb]]\nname = "A"\nnode = 1\nradius = 0.02\n[[tdb]]\nname = "B"\nnode = 1\nradius = 0.02\n', "node"),
])
def test_extreme_values_are_refused_naming_the_key(extra, key):
    with pytest.raises(RotorFileError, match=f"key '{key}'"):
        Rotor.from_toml_str(MINIMAL + extra, "t.toml")


def test_overflowing_reward_weights_are_an_argument_error():
    with pytest.raises(ValueError, match="reward_weights.force"):
        RotorDropEnv(reward_weights={"force": 1e300})


# --- 11. clear errors ----------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, match", [
    ({"modes": -1}, "'modes': invalid value: integer `-1`"),
    ({"modes": 0}, "'modes': expected an integer from 1 to 1000"),
    ({"modes": 2.5}, "'modes': invalid type: floating point `2.5`"),
    ({"power_loss_in_reset": "no"}, "'power_loss_in_reset': invalid type: string \"no\", expected a boolean"),
    ({"settle_time_s": True}, "'settle_time_s': invalid type: boolean `true`, expected f64"),
    ({"sensor_noise_m": float("nan")}, "'sensor_noise_m': expected a finite number"),
    ({"lqr_weights": {}}, "lqr_weights: expected None or a rotor_gym.lqr.LqrWeights"),
    ({"control_period_s": 0.1}, "'control_period_s': expected a period from"),
    ({"control_period_s": 1e-9}, "'control_period_s': expected a period from"),
    ({"power_loss_range_s": (0.02, 1e4)}, "power_loss_range"),
])
def test_bad_env_arguments_name_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RotorDropEnv(**kwargs)


def test_unknown_env_argument_is_pythons_type_error():
    with pytest.raises(TypeError, match="got an unexpected keyword argument 'frameskip'"):
        RotorDropEnv(frameskip=4)


def test_float32_control_period_is_accepted():
    env = RotorDropEnv(control_period_s=np.float32(1e-3))
    assert env.control_period == pytest.approx(1e-3)


@pytest.mark.parametrize("seed", [-1, 2**64, 2.5, True])
def test_bad_seeds_are_clear_errors(seed):
    venv = gym.make_vec("RotorDrop-v0", num_envs=2)
    with pytest.raises((ValueError, gym.error.Error)):
        venv.reset(seed=seed)


def test_seeds_do_not_wrap_around():
    env = RotorDropEnv()
    with pytest.raises(ValueError, match="seed: expected an integer from 0 to"):
        env.reset(seed=2**64 + 3)


def test_modal_and_run_argument_errors():
    rotor = Rotor.preset("paper")
    with pytest.raises(ValueError, match="modes: expected an integer from 1 to 10000"):
        rotor.modal(modes=-1)
    sim = rotor_gym.Simulation(rotor, speed_hz=50.0)
    with pytest.raises(ValueError, match="periods: expected an integer number of control periods"):
        sim.run(-1)


@pytest.mark.parametrize("table", ["unbalance", "material"])
def test_array_syntax_for_a_plain_table_names_the_table(table):
    text = f'name = "t"\n[[{table}]]\nnode = 0\n' + SHAFT
    with pytest.raises(RotorFileError, match=rf"a single \[{table}\] table"):
        Rotor.from_toml_str(text, "t.toml")


def test_a_drop_longer_than_memory_allows_is_refused_before_running():
    rotor = Rotor.preset("paper")
    with pytest.raises(ValueError, match="duration"):
        rotor_gym.drop(rotor, speed_hz=50.0, duration=1e9)


def test_a_spin_the_fixed_steps_cannot_resolve_is_refused():
    with pytest.raises(ValueError, match="spin"):
        rotor_gym.Simulation(Rotor.preset("paper"), speed_hz=1e6)


def test_masked_resets_work_from_the_start_and_unreset_envs_block_stepping():
    venv = gym.make_vec("RotorDrop-v0", num_envs=2, power_loss_range_s=0.02)
    venv.reset(seed=0, options={"reset_mask": np.array([True, False])})
    with pytest.raises(ResetNeeded):
        venv.step(np.zeros((2, 6), np.float32))
    venv.reset(seed=0, options={"reset_mask": np.array([False, True])})
    venv.step(np.zeros((2, 6), np.float32))
