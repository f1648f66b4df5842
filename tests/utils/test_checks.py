"""Tests for spinup_lite.utils.checks: the argument table, the space checks, and that every training
function and the launcher apply them before anything is created."""
import os.path as osp

import gymnasium as gym
import numpy as np
import pytest

import spinup_lite
from spinup_lite.utils import checks
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.run_utils import ExperimentGrid, call_experiment


@pytest.mark.parametrize("name, value", [
    ("epochs", 1), ("epochs", np.int64(3)), ("train_v_iters", 0), ("train_pi_iters", 0), ("start_steps", 0),
    ("num_test_episodes", 0), ("gamma", 0), ("gamma", 1.0), ("lam", 0.97), ("polyak", 0.995),
    ("pi_lr", 3e-4), ("act_noise", 0.0), ("alpha", "auto"), ("alpha", 0), ("algo", "npg"),
    ("backtrack_coeff", 0.8), ("not_in_any_table", -5),
])
def test_good_values_pass(name, value):
    checks.check_value(name, value)


@pytest.mark.parametrize("name, value, words", [
    ("epochs", 0, "whole number >= 1, got 0"),
    ("epochs", -1, "got -1"),
    ("epochs", 2.0, "whole number"),
    ("epochs", True, "whole number"),
    ("epochs", "10", "whole number"),
    ("steps_per_epoch", -4000, ">= 1"),
    ("batch_size", 0, "batch_size must be a whole number >= 1"),
    ("train_v_iters", -1, ">= 0"),
    ("max_ep_len", 0, ">= 1"),
    ("gamma", 1.5, "gamma must be a number >= 0 and <= 1"),
    ("gamma", float("nan"), "got nan"),
    ("lam", -0.1, "<= 1"),
    ("pi_lr", 0, "pi_lr must be a number > 0"),
    ("clip_ratio", -0.2, "> 0"),
    ("backtrack_coeff", 1.0, "< 1"),
    ("alpha", -1, "alpha must be a number >= 0 or 'auto'"),
    ("alpha", "high", "or 'auto'"),
    ("algo", "ppo", "algo must be 'trpo' or 'npg'"),
])
def test_bad_values_say_what_is_allowed(name, value, words):
    with pytest.raises(UserError) as caught:
        checks.check_value(name, value)
    assert words in str(caught.value)


def test_none_is_allowed_only_where_the_default_is_none():
    def algo(epochs=3, update_every=None):
        pass

    checks.check_arguments(algo, dict(update_every=None, epochs=2, unrelated=object()))
    with pytest.raises(UserError, match="algo: epochs must be a whole number >= 1, got None"):
        checks.check_arguments(algo, dict(epochs=None))
    with pytest.raises(UserError, match="update_every must be a whole number >= 1 or None, got 0"):
        checks.check_arguments(algo, dict(update_every=0))


# Each training function, called from Python, refuses before it makes an environment, a logger or a folder.
@pytest.mark.parametrize("algo, bad", [
    ("vpg", dict(epochs=0)), ("vpg", dict(steps_per_epoch=-1)),
    ("trpo", dict(epochs=-1)), ("trpo", dict(cg_iters=0)),
    ("ppo", dict(epochs=0)), ("ppo", dict(train_pi_iters=-3)),
    ("ddpg", dict(epochs=0)), ("ddpg", dict(batch_size=-1)),
    ("td3", dict(epochs=-1)), ("td3", dict(policy_delay=0)),
    ("sac", dict(epochs=0)), ("sac", dict(replay_size=0)),
    # The words-or-numbers arguments have no check of their own in sac.py and trpo.py: the table is the only one.
    ("sac", dict(alpha=True)), ("sac", dict(alpha="high")), ("sac", dict(alpha=-0.1)),
    ("sac", dict(alpha=np.float64(-1.0))), ("sac", dict(alpha=np.bool_(True))), ("sac", dict(alpha=None)),
    ("trpo", dict(algo="ppo")), ("trpo", dict(algo=None)), ("trpo", dict(algo=1)),
])
def test_every_training_function_checks_its_arguments_first(tmp_path, algo, bad):
    made = []

    def env_fn():
        made.append(True)
        return gym.make("Pendulum-v1")

    run_dir = tmp_path / "run"
    with pytest.raises(UserError) as caught:
        getattr(spinup_lite, algo)(env_fn, logger_kwargs=dict(output_dir=str(run_dir)), **bad)
    (name, value), = bad.items()
    assert str(caught.value).startswith("%s: %s must be" % (algo, name))
    assert not made and not run_dir.exists()


def test_space_checks():
    discrete, box = gym.spaces.Discrete(2), gym.spaces.Box(-1.0, 1.0, shape=(3,))
    checks.check_spaces("ppo", box, discrete)
    checks.check_spaces("sac", box, box)
    with pytest.raises(UserError, match="sac needs a continuous \\(Box\\) action space"):
        checks.check_spaces("sac", box, discrete)
    with pytest.raises(UserError, match="td3 needs finite action bounds with low == -high"):
        checks.check_spaces("td3", box, gym.spaces.Box(0.0, 1.0, shape=(2,)))
    image = gym.spaces.Box(0, 255, shape=(8, 8, 3), dtype=np.uint8)
    with pytest.raises(UserError, match="flat Box observation space"):
        checks.check_spaces("vpg", image, discrete)
    checks.check_spaces("vpg", image, discrete, default_actor_critic=False)  # your own network may cope
    checks.check_spaces("dqn", box, discrete)
    with pytest.raises(UserError, match=r"^dqn needs a discrete \(Discrete\) action space but the environment's is Box"):
        checks.check_spaces("dqn", box, box)
    with pytest.raises(UserError, match="^dqn numbers discrete actions from 0"):
        checks.check_spaces("dqn", box, gym.spaces.Discrete(3, start=1))
    with pytest.raises(UserError, match="^dqn needs observations that are flat vectors"):
        checks.check_spaces("dqn", image, discrete)


def test_only_spinup_lite_algorithms_are_checked_by_the_launcher():
    def epochs_mean_something_else(epochs=0):
        pass

    assert checks.is_spinup_algorithm(spinup_lite.ppo) and checks.is_spinup_algorithm(spinup_lite.sac)
    assert not checks.is_spinup_algorithm(epochs_mean_something_else)
    checks.check_training_call(epochs_mean_something_else, dict(epochs=-1))
    with pytest.raises(UserError, match="sac needs a continuous"):
        checks.check_training_call(spinup_lite.sac, dict(env_name="CartPole-v1", epochs=1))


def test_a_grid_checks_every_variant_before_it_prints_or_creates_anything(tmp_path, capsys):
    grid = ExperimentGrid("g")
    grid.add("env_name", "CartPole-v1")
    grid.add("epochs", [1, 0])
    with pytest.raises(UserError, match="ppo: epochs must be a whole number >= 1, got 0"):
        grid.run(spinup_lite.ppo, data_dir=str(tmp_path / "data"))
    assert not (tmp_path / "data").exists()
    assert capsys.readouterr().out == ""


def test_call_experiment_refuses_sac_on_discrete_actions_without_a_folder(tmp_path, capsys):
    with pytest.raises(UserError, match="sac needs a continuous"):
        call_experiment("d", spinup_lite.sac, env_name="CartPole-v1", data_dir=str(tmp_path / "data"))
    assert not osp.exists(tmp_path / "data")
    assert "Running experiment" not in capsys.readouterr().out


def test_the_number_of_processes_is_checked_against_the_algorithm():
    checks.check_training_call(spinup_lite.ppo, dict(steps_per_epoch=8), num_cpu=8)
    with pytest.raises(UserError, match="ppo: steps_per_epoch=3 is smaller than the number of processes \\(4\\)"):
        checks.check_training_call(spinup_lite.ppo, dict(steps_per_epoch=3), num_cpu=4)
    with pytest.raises(UserError, match="td3 runs in one process, so it cannot use 2"):
        checks.check_training_call(spinup_lite.td3, dict(), num_cpu=2)
