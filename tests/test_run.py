"""Tests of the command line ``python -m spinup_lite.run``: parsing, checks, launching, resuming, errors.

No training happens here. The algorithms are replaced by fake training functions with the same kind of
signature; a fake writes how it was called to ``output_dir/call.json``, and the tests read that file.
"""
import json
import os
import os.path as osp
import signal
import subprocess
import sys
import textwrap
import time

import pytest

import spinup_lite
from spinup_lite import run
from spinup_lite.utils.errors import UserError

TESTS_DIR = osp.dirname(osp.abspath(__file__))
REPO_ROOT = osp.dirname(TESTS_DIR)


def _fake_algorithm(name, fail=None):
    """A stand-in for ``spinup_lite.<name>``: same kind of keyword arguments, no training.

    ``fail='bug'`` makes it raise a RuntimeError (a bug: the user should see the traceback),
    ``fail='user'`` a UserError (a problem the user can fix: one line).
    """
    def algorithm(env_fn, actor_critic=object, ac_kwargs=dict(), seed=0, steps_per_epoch=4000, epochs=50,
                  gamma=0.99, clip_ratio=0.2, train_pi_iters=80, train_v_iters=80, algo="ppo", render=False,
                  logger_kwargs=dict(), save_freq=10):
        """Fake training function: records its arguments in output_dir/call.json."""
        from spinup_lite.utils.errors import UserError as ChildUserError
        from spinup_lite.utils.logx import convert_json

        if fail == "bug":
            raise RuntimeError("boom from the fake algorithm")
        if fail == "user":
            raise ChildUserError("the fake algorithm refuses this\nenvironment")
        env = env_fn()
        record = dict(algorithm=name, env_id=env.spec.id, ac_kwargs=convert_json(ac_kwargs), seed=seed,
                      epochs=epochs, gamma=gamma, clip_ratio=clip_ratio, algo=algo, render=render,
                      logger_kwargs=logger_kwargs, rank=os.environ.get("RANK"))
        os.makedirs(logger_kwargs["output_dir"], exist_ok=True)
        with open(osp.join(logger_kwargs["output_dir"], "call.json"), "w") as f:
            json.dump(record, f)

    algorithm.__name__ = algorithm.__qualname__ = name
    return algorithm


@pytest.fixture
def fakes(monkeypatch):
    """Replace every algorithm of spinup_lite by a fake; returns a function to swap in a failing one."""
    # setitem on the module's namespace: setattr would first read the attribute, which imports the real one.
    for name in spinup_lite.ALGOS:
        monkeypatch.setitem(vars(spinup_lite), name, _fake_algorithm(name))

    def use(name, fail):
        monkeypatch.setitem(vars(spinup_lite), name, _fake_algorithm(name, fail))
    return use


def write_stand_in_checkpoint(run_dir):
    """A small but whole torch.save file as pyt_save/checkpoint.pt (the fakes write no checkpoint)."""
    import torch

    os.makedirs(osp.join(run_dir, "pyt_save"), exist_ok=True)
    torch.save({"epoch": 0}, osp.join(run_dir, "pyt_save", "checkpoint.pt"))


def read_call(run_dir):
    with open(osp.join(run_dir, "call.json")) as f:
        return json.load(f)


# A command line with the fakes in place of the algorithms, run in a fresh interpreter.
_CLI_WITH_FAKES = textwrap.dedent("""
    import sys
    sys.path.insert(0, %r)
    import spinup_lite
    import test_run
    for name in spinup_lite.ALGOS:
        setattr(spinup_lite, name, test_run._fake_algorithm(name))
    from spinup_lite.run import main
    sys.exit(main(sys.argv[1:]))
""" % TESTS_DIR)


def run_cli(args, fake_algorithms=True, cwd=None):
    """Run the command line in a subprocess; returns (exit code, stdout, stderr)."""
    prefix = ["-c", _CLI_WITH_FAKES] if fake_algorithms else ["-m", "spinup_lite.run"]
    env = dict(os.environ, SPINUP_LITE_WAIT="0", PYTHONPATH=REPO_ROOT)
    done = subprocess.run([sys.executable] + prefix + list(args), capture_output=True, text=True, env=env,
                          cwd=cwd or REPO_ROOT, timeout=120)
    return done.returncode, done.stdout, done.stderr


# ----------------------------------------------------------------------------------------------------------
# parse_flags
# ----------------------------------------------------------------------------------------------------------

def test_parse_flags_reads_every_kind_of_flag_in_order():
    flags = run.parse_flags(["--env", "CartPole-v1", "--hid[h]", "[32,32]", "[64,32]", "--act", "nn.ReLU",
                             "--ac_kwargs:foo", "1", "--cpu=2", "--dt", "--seed", "0", "10", "20"])
    assert list(flags) == ["env_name", "ac_kwargs:hidden_sizes", "ac_kwargs:activation", "ac_kwargs:foo",
                           "num_cpu", "datestamp", "seed"]
    assert flags["ac_kwargs:hidden_sizes"].shorthand == "h"
    assert flags["ac_kwargs:hidden_sizes"].values == ["[32,32]", "[64,32]"]
    assert flags["ac_kwargs:activation"].shorthand is None
    assert flags["num_cpu"].values == ["2"]
    assert flags["datestamp"].values == []
    assert flags["seed"].values == ["0", "10", "20"]
    assert flags["env_name"].text == "--env"


def test_parse_flags_keeps_negative_numbers_as_values():
    assert run.parse_flags(["--gamma", "-0.5"])["gamma"].values == ["-0.5"]


@pytest.mark.parametrize("tokens, words", [
    (["0.1", "--gamma", "0.9"], "not after a flag"),
    (["--env", "A-v0", "--env_name", "B-v0"], "given twice"),
    (["--hid[h", "[32]"], "not a valid flag"),
    (["---x", "1"], "not a valid flag"),
])
def test_parse_flags_errors(tokens, words):
    with pytest.raises(UserError, match=words):
        run.parse_flags(tokens)


# ----------------------------------------------------------------------------------------------------------
# build_grid: checks against the algorithm's signature
# ----------------------------------------------------------------------------------------------------------

def test_build_grid_turns_flags_into_a_grid(fakes):
    grid, fn, run_kwargs = run.build_grid("ppo", [
        "--env", "CartPole-v1", "--clip_ratio", "0.1", "0.2", "--hid[h]", "[32,32]", "[64,32]",
        "--act", "torch.nn.Tanh", "--seed", "0", "10", "--cpu", "auto", "--data_dir", "some/dir", "--dt"])
    import torch

    assert fn is spinup_lite.ppo
    assert grid.name == "cmd_ppo"
    assert grid.keys == ["env_name", "clip_ratio", "ac_kwargs:hidden_sizes", "ac_kwargs:activation", "seed"]
    assert grid.vals[2] == [[32, 32], [64, 32]]
    assert grid.vals[3] == [torch.nn.Tanh]
    assert grid.shorthands[2] == "h" and grid.shorthands[3] == "ac-act"
    assert run_kwargs == dict(num_cpu="auto", data_dir="some/dir", datestamp=True, incremental=False)
    names = sorted({grid.variant_name(v) for v in grid.variants()})
    assert names == ["cmd_ppo_cli0-1_h32-32", "cmd_ppo_cli0-1_h64-32", "cmd_ppo_cli0-2_h32-32",
                     "cmd_ppo_cli0-2_h64-32"]


def test_seed_example_ddpg_suffixes(fakes):
    """The seed's example: --hid[h] [300] [128,128] --act tanh relu gives exactly these four suffixes."""
    grid, _, _ = run.build_grid("ddpg", ["--env", "Pendulum-v1", "--exp_name", "x", "--hid[h]", "[300]",
                                         "[128,128]", "--act", "torch.nn.Tanh", "torch.nn.ReLU"])
    suffixes = sorted(grid.variant_name(v)[len("x"):] for v in grid.variants())
    assert suffixes == ["_h128-128_ac-actrelu", "_h128-128_ac-acttanh", "_h300_ac-actrelu", "_h300_ac-acttanh"]


def test_named_values_are_accepted_where_the_algorithm_knows_them():
    grid, _, _ = run.build_grid("sac", ["--env", "Pendulum-v1", "--alpha", "auto", "0.1"])
    assert grid.vals[grid.keys.index("alpha")] == ["auto", 0.1]
    with pytest.raises(UserError, match="--alpha expects a number or 'auto'"):
        run.build_grid("sac", ["--env", "Pendulum-v1", "--alpha", "high"])
    with pytest.raises(UserError, match="--gamma expects a number \\(its default"):
        run.build_grid("sac", ["--env", "Pendulum-v1", "--gamma", "auto"])


def test_whole_floats_count_as_ints(fakes):
    grid, _, _ = run.build_grid("ppo", ["--env", "CartPole-v1", "--steps_per_epoch", "4e3", "--gamma", "1"])
    (variant,) = grid.variants()
    assert variant["steps_per_epoch"] == 4000 and isinstance(variant["steps_per_epoch"], int)
    assert variant["gamma"] == 1  # an int is a fine value for a float argument


def test_build_grid_accepts_dict_values_and_sub_keys(fakes):
    grid, _, _ = run.build_grid("ppo", ["--env", "CartPole-v1", "--ac_kwargs", "dict(hidden_sizes=[8])",
                                        "--ac_kwargs:activation", "nn.ELU", "--hid", "16"])
    import torch

    (variant,) = grid.variants()
    # --hid (a sub-key) wins over the same entry of the whole dict; a bare int is one layer.
    assert variant["ac_kwargs"] == dict(hidden_sizes=[16], activation=torch.nn.ELU)


@pytest.mark.parametrize("tokens, words", [
    (["--env", "CartPole-v1", "--clip", "0.1"], ["--clip", "--clip_ratio", "--help"]),
    (["--env", "CartPole-v1", "--epochs", "ten"], ["--epochs", "whole number", "'ten'"]),
    (["--env", "CartPole-v1", "--epochs", "2.5"], ["--epochs", "whole number"]),
    (["--env", "CartPole-v1", "--gamma", "high"], ["--gamma", "a number"]),
    (["--env", "CartPole-v1", "--render", "1"], ["--render", "True or False"]),
    (["--env", "CartPole-v1", "--algo", "3"], ["--algo", "a string"]),
    (["--env", "CartPole-v1", "--ac_kwargs", "[1]"], ["--ac_kwargs", "dict"]),
    (["--env", "CartPole-v1", "--actor_critic", "MyNet"], ["--actor_critic", "script"]),
    (["--env", "CartPole-v1", "--epochs"], ["--epochs", "no value"]),
    (["--env", "CartPole-v1", "--hid", "[32,", "32]"], ["--hid", "[64,64]"]),
    (["--env", "CartPole-v1", "--act", "relu"], ["--act", "torch.nn.ReLU"]),
    (["--env", "CartPole-v1", "--act", "tf.nn.relu"], ["TensorFlow", "torch.nn.ReLU"]),
    (["--env", "CartPole-v1", "--gamma:x", "1"], ["--gamma:x", "not a dict"]),
    (["--env", "CartPole-v1", "--env_fn", "x"], ["--env_fn", "--env ENV_ID"]),
    (["--env", "CartPole-v1", "--logger_kwargs:output_dir", "x"], ["--data_dir"]),
    (["--env", "CartPole-v1", "--exp_name", "a", "b"], ["--exp_name", "exactly one"]),
    (["--env", "CartPole-v1", "--cpu", "0"], ["--cpu", "1 or more"]),
    (["--env", "CartPol-v1"], ["CartPol-v1", "CartPole-v1", "MuJoCo", "Box2D"]),
    (["--env", "LunarLander-v2"], ["LunarLander-v2", "LunarLander-v3"]),
    (["--epochs", "3"], ["--env"]),
])
def test_build_grid_errors_name_the_problem(fakes, tokens, words):
    with pytest.raises(UserError) as caught:
        run.build_grid("ppo", tokens)
    for word in words:
        assert word in str(caught.value)


@pytest.mark.parametrize("algo, env_id", [("ddpg", "Pendulum-v1"), ("td3", "Pendulum-v1"), ("sac", "Pendulum-v1"),
                                         ("dqn", "CartPole-v1")])
def test_single_process_algorithms_refuse_several_cpus(fakes, algo, env_id):
    with pytest.raises(UserError) as caught:
        run.build_grid(algo, ["--env", env_id, "--cpu", "4"])
    message = str(caught.value)
    assert algo in message and "vpg, trpo, ppo" in message
    run.build_grid(algo, ["--env", env_id, "--cpu", "1"])  # one process is fine


def test_unknown_algorithm_suggests_the_closest():
    with pytest.raises(UserError) as caught:
        run.load_algorithm("ppp")
    message = str(caught.value)
    assert "did you mean ppo?" in message
    for name in spinup_lite.ALGOS:
        assert name in message


# ----------------------------------------------------------------------------------------------------------
# main: help, subcommands, launching, resuming, failures
# ----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [[], ["--help"], ["-h"]])
def test_usage_lists_algorithms_and_subcommands(argv, capsys):
    assert run.main(argv) == 0
    out = capsys.readouterr().out
    for word in list(spinup_lite.ALGOS) + ["test_policy", "plot", "--resume", "--hid", "--act"]:
        assert word in out


def test_algorithm_help_prints_its_docstring(fakes, capsys):
    assert run.main(["ppo", "--help"]) == 0
    out = capsys.readouterr().out
    assert "Fake training function: records its arguments" in out
    assert "clip_ratio=0.2" in out  # the signature


def test_subcommands_are_dispatched_with_their_arguments(tmp_path, monkeypatch):
    module = tmp_path / "fake_plot_command.py"
    module.write_text("received = []\ndef main(argv):\n    received.append(list(argv))\n    return 3\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(run.SUBCOMMANDS, "plot", "fake_plot_command")
    assert run.main(["plot", "data/a", "--smooth", "5"]) == 3
    import fake_plot_command

    assert fake_plot_command.received == [["data/a", "--smooth", "5"]]


def test_missing_subcommand_module_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.setitem(run.SUBCOMMANDS, "plot", "spinup_lite.utils.no_such_module")
    assert run.main(["plot", "x"]) == 2
    assert "plot command is not part of this installation" in capsys.readouterr().err


def test_a_grid_runs_every_variant_in_its_folder(fakes, tmp_path):
    data = str(tmp_path / "data")
    code = run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "e2e", "--seed", "0", "10", "--epochs", "3",
                     "--act", "nn.ReLU", "--hid[h]", "[8]", "--gamma", "0.9", "--data_dir", data])
    assert code == 0
    for seed in (0, 10):
        run_dir = osp.join(data, "e2e", "e2e_s%d" % seed)
        call = read_call(run_dir)
        assert call["env_id"] == "CartPole-v1"
        assert call["seed"] == seed and call["epochs"] == 3 and call["gamma"] == 0.9
        assert call["ac_kwargs"] == dict(hidden_sizes=[8], activation="torch.nn.modules.activation.ReLU")
        assert call["logger_kwargs"] == dict(output_dir=run_dir, exp_name="e2e")
        with open(osp.join(run_dir, "launch.json")) as f:
            launch = json.load(f)
        assert launch["algo"] == "ppo" and launch["env_name"] == "CartPole-v1"
        assert launch["seed"] == seed and launch["num_cpu"] == 1 and launch["exp_name"] == "e2e"
        assert launch["kwargs"] == dict(epochs=3, gamma=0.9,
                                        ac_kwargs=dict(hidden_sizes=[8], activation={"__callable__": "torch.nn.ReLU"}))
        assert launch["not_saved"] == {}


def test_resume_rebuilds_the_same_call(fakes, tmp_path):
    data = str(tmp_path / "data")
    assert run.main(["trpo", "--env", "CartPole-v1", "--exp_name", "long", "--epochs", "2", "--act", "nn.Tanh",
                     "--algo", "npg", "--data_dir", data]) == 0
    run_dir = osp.join(data, "long", "long_s0")
    write_stand_in_checkpoint(run_dir)

    assert run.main(["--resume", run_dir, "--epochs", "7"]) == 0
    call = read_call(run_dir)
    assert call["algorithm"] == "trpo" and call["env_id"] == "CartPole-v1" and call["algo"] == "npg"
    assert call["epochs"] == 7
    assert call["ac_kwargs"]["activation"] == "torch.nn.modules.activation.Tanh"
    assert call["logger_kwargs"] == dict(output_dir=run_dir, exp_name="long", resume=True)
    with open(osp.join(run_dir, "launch.json")) as f:
        assert json.load(f)["kwargs"]["epochs"] == 7  # a second resume starts from the new total

    assert run.main(["trpo", "--resume", run_dir]) == 0  # naming the algorithm is allowed too
    assert read_call(run_dir)["epochs"] == 7


def test_resume_errors(fakes, tmp_path, capsys):
    data = str(tmp_path / "data")
    assert run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "r", "--data_dir", data]) == 0
    run_dir = osp.join(data, "r", "r_s0")
    capsys.readouterr()

    def error_of(argv):
        assert run.main(argv) == 2
        return capsys.readouterr().err

    assert "no launch.json" in error_of(["--resume", str(tmp_path)])
    assert "no such folder" in error_of(["--resume", str(tmp_path / "nowhere")])
    # No checkpoint (stopped before its first epoch ended): --resume starts it again, with resume off.
    assert run.main(["--resume", run_dir]) == 0
    assert "starts again from the beginning" in capsys.readouterr().out
    with open(osp.join(run_dir, "call.json")) as f:
        assert json.load(f)["logger_kwargs"]["resume"] is False
    write_stand_in_checkpoint(run_dir)
    assert "only --epochs" in error_of(["--resume", run_dir, "--gamma", "0.5"])
    assert "whole number" in error_of(["--resume", run_dir, "--epochs", "many"])
    assert "trained with ppo, not sac" in error_of(["sac", "--resume", run_dir])


def test_a_failing_run_stops_the_grid_with_a_clear_message(fakes, tmp_path, capfd):
    fakes("ppo", "bug")
    data = str(tmp_path / "data")
    code = run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "bad", "--seed", "0", "1", "--data_dir", data])
    err = capfd.readouterr().err
    assert code == 1
    assert "Traceback" in err and "RuntimeError: boom from the fake algorithm" in err  # the child's own
    assert "spinup_lite: error: experiment bad failed" in err
    assert "1 run(s) after it in the grid were not started" in err
    assert not osp.exists(osp.join(data, "bad", "bad_s1"))
    # The traceback is the child's: the parent adds no traceback of its own.
    assert err.count("Traceback") == 1


def test_a_user_error_inside_the_run_is_one_line_and_exit_2(fakes, tmp_path, capfd):
    fakes("ppo", "user")
    code = run.main(["ppo", "--env", "CartPole-v1", "--data_dir", str(tmp_path)])
    err = capfd.readouterr().err
    assert code == 2
    assert "spinup_lite: error: the fake algorithm refuses this environment\n" in err
    assert "Traceback" not in err


# ----------------------------------------------------------------------------------------------------------
# The command line's errors: each one is one line on stderr, exit code 2, no traceback. The first case runs
# the real command in a subprocess (the process boundary: `python -m spinup_lite.run`'s exit code and stderr,
# as are test_cli_refuses_code_in_values_without_running_it and
# test_the_real_command_line_refuses_sac_on_cartpole_in_one_line below); the others call the same main() in
# this process, with the fake algorithms, where an uncaught exception would fail the test just as a traceback
# on the subprocess's stderr would, without starting an interpreter that imports torch for each.
# ----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("args, words, in_a_subprocess", [
    (["ppp", "--env", "CartPole-v1"], ["unknown algorithm 'ppp'", "did you mean ppo?", "vpg", "sac"], True),
    (["ppo", "--env", "CartPole-v1", "--clip", "0.1"], ["--clip", "did you mean --clip_ratio?", "--help"], False),
    (["ppo", "--env", "CartPol-v1"], ["unknown environment 'CartPol-v1'", "CartPole-v1", "MuJoCo"], False),
    (["ppo", "--env", "CartPole-v1", "--epochs", "ten"], ["--epochs expects a whole number", "'ten'"], False),
    (["ddpg", "--env", "Pendulum-v1", "--cpu", "4"], ["ddpg runs in a single process", "vpg, trpo, ppo"], False),
    (["ppo", "--env", "CartPole-v1", "--epochs"], ["--epochs was given no value"], False),
    (["ppo", "--epochs", "3"], ["--env ENV_ID"], False),
])
def test_cli_errors_are_one_line(args, words, in_a_subprocess, request, capsys):
    if in_a_subprocess:
        code, out, err = run_cli(args, fake_algorithms=False)
    else:
        request.getfixturevalue("fakes")
        code = run.main(args)
        out, err = capsys.readouterr()
    assert code == 2, (out, err)
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("spinup_lite: error: ")
    for word in words:
        assert word in lines[0]


def test_cli_refuses_code_in_values_without_running_it(tmp_path):
    marker = tmp_path / "was_run"
    code, out, err = run_cli(["ppo", "--env", "CartPole-v1", "--act",
                              "__import__('os').system('touch %s')" % marker])
    assert code == 2
    assert "looks like code" in err and len(err.strip().splitlines()) == 1
    assert not marker.exists()


def test_real_algorithm_signatures_are_understood():
    """With the real algorithms, the launcher reads all six signatures."""
    available = [name for name in spinup_lite.ALGOS if run.load_algorithm(name)]
    assert available == list(spinup_lite.ALGOS)
    for name in available:
        grid, fn, _ = run.build_grid(name, ["--env", "CartPole-v1" if name in run.PARALLEL_ALGORITHMS + ("dqn",)
                                            else "Pendulum-v1", "--epochs", "1", "--seed", "0", "1",
                                            "--hid", "[8]", "--act", "nn.ReLU"])
        assert fn is getattr(spinup_lite, name)
        assert len(grid.variants()) == 2
        with pytest.raises(UserError, match="--epochs"):
            run.build_grid(name, ["--env", "CartPole-v1", "--epochs", "ten"])


def test_real_ppo_run_and_resume_through_the_command_line(tmp_path):
    """One tiny real run (1 epoch of 200 steps), then --resume extends it to 2 epochs in the same folder."""
    try:
        run.load_algorithm("ppo")
    except UserError:
        pytest.skip("spinup_lite.ppo is not importable yet")
    data = str(tmp_path / "data")
    assert run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "tiny", "--epochs", "1", "--steps_per_epoch",
                     "200", "--hid", "[8]", "--act", "nn.ReLU", "--train_pi_iters", "2", "--train_v_iters", "2",
                     "--data_dir", data]) == 0
    run_dir = osp.join(data, "tiny", "tiny_s0")
    for name in ("config.json", "progress.txt", "launch.json", "pyt_save/checkpoint.pt", "pyt_save/model.pt"):
        assert osp.isfile(osp.join(run_dir, name)), name
    assert not osp.exists(osp.join(run_dir, "run.lock"))  # a run that ended gives its folder back
    # A crash while the row of epoch 1 was written left its first cells and no newline.
    with open(osp.join(run_dir, "progress.txt"), "a") as f:
        f.write("1\t12")
    assert run.main(["--resume", run_dir, "--epochs", "2"]) == 0
    with open(osp.join(run_dir, "progress.txt")) as f:
        text = f.read()
    assert text.endswith("\n")
    rows = [line.split("\t") for line in text.splitlines()]
    assert all(len(row) == len(rows[0]) for row in rows)
    epoch_column = rows[0].index("Epoch")
    assert [row[epoch_column] for row in rows[1:]] == ["0", "1"]


def test_real_dqn_run_resume_test_policy_and_plot_through_the_command_line(tmp_path, capsys):
    """dqn from the command line: 1 epoch, then --resume to 2 (a continuation of the same run), the greedy
    policy with test_policy, and plot."""
    data = str(tmp_path / "data")
    common = ["--env", "CartPole-v1", "--exp_name", "q", "--steps_per_epoch", "150", "--learning_starts", "50",
              "--hid", "[8]", "--num_test_episodes", "1", "--double", "True", "--max_grad_norm", "None",
              "--data_dir", data]
    assert run.main(["dqn", "--epochs", "1"] + common) == 0
    run_dir = osp.join(data, "q", "q_s0")
    assert not osp.exists(osp.join(run_dir, "run.lock"))
    with open(osp.join(run_dir, "config.json")) as f:
        config = json.load(f)
    assert config["double"] is True and config["max_grad_norm"] is None
    assert run.main(["--resume", run_dir, "--epochs", "2"]) == 0
    with open(osp.join(run_dir, "progress.txt")) as f:
        rows = [line.rstrip("\n").split("\t") for line in f]
    assert [row[rows[0].index("Epoch")] for row in rows[1:]] == ["1", "2"]
    assert [row[rows[0].index("TotalEnvInteracts")] for row in rows[1:]] == ["150", "300"]
    capsys.readouterr()
    assert run.main(["test_policy", run_dir, "-n", "2", "--norender", "--seed", "0"]) == 0
    assert capsys.readouterr().out.count("EpRet") >= 2
    figure = str(tmp_path / "curve.png")
    assert run.main(["plot", run_dir, "--save", figure]) == 0
    assert osp.getsize(figure) > 0


def test_two_process_ppo_run_resumes_with_both_processes(tmp_path):
    """--cpu 2 for one epoch, then --resume to two: the resumed run is again two processes, same folder.

    Each process steps its own two environments (--num_envs 2), and the resume keeps that too.
    """
    data = str(tmp_path / "data")
    assert run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "pair", "--epochs", "1", "--steps_per_epoch",
                     "400", "--hid", "[8]", "--train_pi_iters", "2", "--train_v_iters", "2", "--cpu", "2",
                     "--num_envs", "2", "--data_dir", data]) == 0
    run_dir = osp.join(data, "pair", "pair_s0")
    with open(osp.join(run_dir, "launch.json")) as f:
        launch = json.load(f)
    assert launch["num_cpu"] == 2 and launch["kwargs"]["num_envs"] == 2
    assert run.main(["--resume", run_dir, "--epochs", "2"]) == 0
    with open(osp.join(run_dir, "progress.txt")) as f:
        rows = [line.split("\t") for line in f.read().splitlines()]
    header = rows[0]
    assert [int(float(row[header.index("Epoch")])) for row in rows[1:]] == [0, 1]
    # Both epochs count the steps of both processes (2 x 200 each), so the second resumed with two as well.
    assert [int(float(row[header.index("TotalEnvInteracts")])) for row in rows[1:]] == [400, 800]


# ----------------------------------------------------------------------------------------------------------
# Runs die with their launcher, and one run folder has one writer
# ----------------------------------------------------------------------------------------------------------

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads process states in /proc")


def _alive(pid):
    """True while process ``pid`` runs (a zombie, dead but not yet reaped by its new parent, does not count)."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


def _children(pid):
    """The pids of the processes whose parent is ``pid``."""
    found = []
    for entry in os.listdir("/proc"):
        try:
            with open("/proc/%s/stat" % entry) as f:
                if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                    found.append(int(entry))
        except (OSError, ValueError, IndexError):
            continue
    return found


def _wait_for(condition, timeout, what):
    """Poll ``condition()`` until it is truthy and return its value; fail after ``timeout`` seconds."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError("waited %gs for %s" % (timeout, what))


# A launcher whose runs only write their pid (one file per seed and rank) and sleep: the real
# ExperimentGrid, call_experiment and run_entrypoint, without the cost of training.
_SLEEPING_GRID = textwrap.dedent("""
    import os, sys, time
    from spinup_lite.utils.run_utils import ExperimentGrid

    def sleeper(seed, logger_kwargs, marker_dir):
        path = os.path.join(marker_dir, "pid_s%s_r%s" % (seed, os.environ.get("RANK", "0")))
        with open(path + ".tmp", "w") as f:
            f.write(str(os.getpid()))
        os.replace(path + ".tmp", path)
        time.sleep(300)

    marker_dir, data_dir, num_cpu = sys.argv[1], sys.argv[2], int(sys.argv[3])
    grid = ExperimentGrid("sleep")
    grid.add("seed", [int(seed) for seed in sys.argv[4:]])
    grid.add("marker_dir", marker_dir)
    grid.run(sleeper, num_cpu=num_cpu, data_dir=data_dir)
""")


def _start(args, tmp_path, name):
    """Start a process with its output in tmp_path/name.out|err (so a full pipe can never block it)."""
    env = dict(os.environ, SPINUP_LITE_WAIT="0", PYTHONPATH=REPO_ROOT)
    out, err = open(tmp_path / (name + ".out"), "w"), open(tmp_path / (name + ".err"), "w")
    return subprocess.Popen([sys.executable] + args, stdout=out, stderr=err, env=env, cwd=str(tmp_path))


def _read_pid(path):
    return int(open(path).read()) if osp.exists(path) else None


def _stop(processes, pids=()):
    """Clean-up after a test, also when it failed: SIGKILL what may still run.

    A pid is killed only while it still runs one of this file's commands (a pid can be reused)."""
    for process in processes:
        process.kill()
        process.wait(timeout=30)
    for pid in pids:
        try:
            with open("/proc/%d/cmdline" % pid, "rb") as f:
                command = f.read()
        except OSError:
            continue
        if _alive(pid) and (b"run_entrypoint" in command or b"_watch_parent" in command):
            os.kill(pid, signal.SIGKILL)


@linux_only
def test_kill_9_on_the_launcher_stops_its_training(tmp_path):
    data = str(tmp_path / "data")
    launcher = _start(["-m", "spinup_lite.run", "ppo", "--env", "CartPole-v1", "--exp_name", "orphan", "--epochs",
                       "1000", "--steps_per_epoch", "2000", "--hid", "[8]", "--data_dir", data], tmp_path, "cli")
    training = []
    try:
        _wait_for(lambda: osp.exists(osp.join(data, "orphan", "orphan_s0", "config.json")), 180,
                  "the training to start")
        training = _children(launcher.pid)
        assert len(training) == 1 and _alive(training[0])
        os.kill(launcher.pid, signal.SIGKILL)
        launcher.wait(timeout=30)
        _wait_for(lambda: not _alive(training[0]), 10, "the training (pid %d) to end with its launcher" % training[0])
    finally:
        _stop([launcher], training)


@linux_only
def test_kill_9_on_a_grid_stops_every_process_of_its_run_and_starts_no_other(tmp_path):
    """A grid of two runs, each in two processes (--cpu 2): killing the grid ends all three processes of the
    first run (the one started by the launcher and its two ranks), and the second run never starts."""
    markers, data = tmp_path / "markers", str(tmp_path / "data")
    markers.mkdir()
    grid = _start(["-c", _SLEEPING_GRID, str(markers), data, "2", "0", "1"], tmp_path, "grid")
    pids = []
    try:
        ranks = _wait_for(lambda: [_read_pid(markers / ("pid_s0_r%d" % rank)) for rank in (0, 1)]
                          if all(osp.exists(markers / ("pid_s0_r%d" % rank)) for rank in (0, 1)) else None,
                          180, "both ranks of the first run")
        pids = _children(grid.pid) + ranks  # the run's first process, which started the two ranks
        assert len(pids) == 3 and all(_alive(pid) for pid in pids)
        os.kill(grid.pid, signal.SIGKILL)
        grid.wait(timeout=30)
        for pid in pids:
            _wait_for(lambda: not _alive(pid), 10, "process %d to end with the grid" % pid)
        time.sleep(1.0)
        assert not any(name.startswith("pid_s1") for name in os.listdir(markers))
        assert not osp.exists(osp.join(data, "sleep", "sleep_s1"))
    finally:
        _stop([grid], pids)


@linux_only
def test_the_parent_watch_ends_a_process_whose_parent_died(tmp_path):
    """The fallback for systems without prctl: the watching thread ends the child once its parent is gone."""
    child_code = ("import os, sys; from spinup_lite.utils.run_entrypoint import _watch_parent; "
                  "open(sys.argv[1], 'w').write(str(os.getpid())); _watch_parent(int(sys.argv[2]), 0.1)")
    parent_code = ("import os, subprocess, sys, time; subprocess.Popen([sys.executable, '-c', sys.argv[1], "
                   "sys.argv[2], str(os.getpid())]); time.sleep(300)")
    pid_file = tmp_path / "child.pid"
    parent = _start(["-c", parent_code, child_code, str(pid_file)], tmp_path, "parent")
    child = []
    try:
        child = [_wait_for(lambda: _read_pid(pid_file) if osp.exists(pid_file) else None, 60, "the child")]
        assert _alive(child[0])
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=30)
        _wait_for(lambda: not _alive(child[0]), 10, "the watched child to end")
    finally:
        _stop([parent], child)


def test_the_entrypoint_refuses_to_start_when_its_launcher_is_gone(tmp_path):
    env = dict(os.environ, SPINUP_LITE_PARENT_PID="999999999", PYTHONPATH=REPO_ROOT)
    done = subprocess.run([sys.executable, "-m", "spinup_lite.utils.run_entrypoint", "unused"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert "launcher of this run (process 999999999) has already exited" in done.stderr


def test_a_second_writer_is_refused_with_the_pid_and_a_stale_lock_is_taken_over(fakes, tmp_path, capfd):
    from spinup_lite.utils.logx import EpochLogger

    markers, data = tmp_path / "markers", str(tmp_path / "data")
    markers.mkdir()
    holder = _start(["-c", _SLEEPING_GRID, str(markers), data, "1", "0"], tmp_path, "holder")
    run_dir = osp.join(data, "sleep", "sleep_s0")
    try:
        _wait_for(lambda: osp.exists(markers / "pid_s0_r0"), 180, "the first run to start")
        capfd.readouterr()
        in_use = "%s is in use: process %d" % (run_dir, holder.pid)

        # A second training into the same folder (the same exp_name and seed) ...
        assert run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "sleep", "--data_dir", data]) == 2
        out, err = capfd.readouterr()
        assert err.count("\n") == 1 and in_use in err and "kill %d" % holder.pid in err
        assert "Running experiment" not in out and not osp.exists(osp.join(run_dir, "call.json"))
        # ... a --resume of it ...
        write_stand_in_checkpoint(run_dir)
        assert run.main(["--resume", run_dir]) == 2
        assert in_use in capfd.readouterr().err
        # ... and a training function called from Python are all refused.
        with pytest.raises(UserError, match=in_use):
            EpochLogger(output_dir=run_dir)

        os.kill(holder.pid, signal.SIGKILL)
        holder.wait(timeout=30)
        with open(osp.join(run_dir, "run.lock")) as f:
            assert f.readline().strip() == str(holder.pid)  # killed: it could not clean up
        # The kernel dropped the dead launcher's lock, so the next writer takes the folder over.
        assert run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "sleep", "--data_dir", data]) == 0
        assert "was left by process %d, which is no longer running" % holder.pid in capfd.readouterr().err
        assert read_call(run_dir)["algorithm"] == "ppo"
        assert not osp.exists(osp.join(run_dir, "run.lock"))
    finally:
        _stop([holder], [pid for pid in [_read_pid(markers / "pid_s0_r0")] if pid])


# ----------------------------------------------------------------------------------------------------------
# Errors found before anything starts: one line, exit 2, no folder
# ----------------------------------------------------------------------------------------------------------

def _error_line(capfd):
    out, err = capfd.readouterr()
    assert "Running experiment" not in out and "ExperimentGrid" not in out, out
    assert err.count("\n") == 1 and err.startswith("spinup_lite: error: "), err
    return err


@pytest.mark.parametrize("argv, words", [
    (["vpg", "--env", "CartPole-v1", "--epochs", "-1"], "vpg: epochs must be a whole number >= 1, got -1"),
    (["trpo", "--env", "CartPole-v1", "--epochs", "0"], "trpo: epochs must be a whole number >= 1, got 0"),
    (["ppo", "--env", "CartPole-v1", "--steps_per_epoch", "-4000"], "ppo: steps_per_epoch must be"),
    (["ppo", "--env", "CartPole-v1", "--epochs", "2", "0"], "ppo: epochs must be a whole number >= 1, got 0"),
    (["ddpg", "--env", "Pendulum-v1", "--epochs", "0"], "ddpg: epochs must be"),
    (["td3", "--env", "Pendulum-v1", "--batch_size", "-100"], "td3: batch_size must be"),
    (["sac", "--env", "Pendulum-v1", "--gamma", "1.5"], "sac: gamma must be a number >= 0 and <= 1"),
    (["sac", "--env", "CartPole-v1"], "sac needs a continuous (Box) action space"),
    (["ddpg", "--env", "CartPole-v1", "--seed", "0", "1"], "ddpg needs a continuous (Box) action space"),
    (["dqn", "--env", "Pendulum-v1"], "dqn needs a discrete (Discrete) action space but the environment's is Box"),
    (["dqn", "--env", "CartPole-v1", "--loss", "l2"], "dqn: loss must be 'huber' or 'mse', got 'l2'"),
    (["dqn", "--env", "CartPole-v1", "--n_step", "0"], "dqn: n_step must be a whole number >= 1, got 0"),
    (["dqn", "--env", "CartPole-v1", "--eps_end", "0.01", "2"], "dqn: eps_end must be a number >= 0 and <= 1"),
])
def test_argument_and_space_errors_come_before_the_folder_and_the_banner(tmp_path, capfd, argv, words):
    data = tmp_path / "data"
    assert run.main(argv + ["--data_dir", str(data)]) == 2
    assert words in _error_line(capfd)
    assert not data.exists()


def test_the_real_command_line_refuses_sac_on_cartpole_in_one_line(tmp_path):
    data = tmp_path / "data"
    code, out, err = run_cli(["sac", "--env", "CartPole-v1", "--epochs", "1", "--data_dir", str(data)],
                             fake_algorithms=False)
    assert code == 2 and out == "" and "Traceback" not in err
    assert err.strip().count("\n") == 0 and "sac needs a continuous (Box) action space" in err
    assert not data.exists()


def test_a_data_dir_or_an_exp_name_that_is_a_file(fakes, tmp_path, capfd):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("not a folder")
    assert run.main(["ppo", "--env", "CartPole-v1", "--data_dir", str(a_file)]) == 2
    assert "%s is a file, not a folder" % a_file in _error_line(capfd)
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "taken").write_text("a file named like the experiment")
    assert run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "taken", "--data_dir", str(tmp_path / "data")]) == 2
    assert "%s is a file, not a folder" % (tmp_path / "data" / "taken") in _error_line(capfd)


def test_a_data_dir_below_a_file_is_refused_too(fakes, tmp_path, capfd):
    (tmp_path / "f").write_text("")
    assert run.main(["ppo", "--env", "CartPole-v1", "--data_dir", str(tmp_path / "f" / "deeper")]) == 2
    assert "is a file, not a folder" in _error_line(capfd)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root may write into read-only folders (test_read_only_data_dir_as_seen_by_access runs)")
def test_read_only_data_dir(fakes, tmp_path, capfd):
    data = tmp_path / "data"
    data.mkdir()
    data.chmod(0o555)
    try:
        assert run.main(["ppo", "--env", "CartPole-v1", "--data_dir", str(data)]) == 2
        assert "the folder %s is not writable by you" % data in _error_line(capfd)
        assert os.listdir(data) == []
    finally:
        data.chmod(0o755)


def test_read_only_data_dir_as_seen_by_access(fakes, tmp_path, capfd, monkeypatch):
    """The same check where the tests run as root, for whom every folder is writable: os.access says no."""
    data = tmp_path / "data"
    data.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: False if str(path) == str(data) else real_access(path, mode))
    assert run.main(["ppo", "--env", "CartPole-v1", "--data_dir", str(data)]) == 2
    assert "the folder %s is not writable by you" % data in _error_line(capfd)
    assert os.listdir(data) == []


@pytest.mark.parametrize("how", ["truncated", "garbage"])
def test_resume_from_a_damaged_checkpoint_is_one_line(fakes, tmp_path, capfd, how):
    data = str(tmp_path / "data")
    assert run.main(["ppo", "--env", "CartPole-v1", "--exp_name", "dmg", "--data_dir", data]) == 0
    run_dir = osp.join(data, "dmg", "dmg_s0")
    write_stand_in_checkpoint(run_dir)
    path = osp.join(run_dir, "pyt_save", "checkpoint.pt")
    whole = open(path, "rb").read()
    with open(path, "wb") as f:
        f.write(whole[:len(whole) // 2] if how == "truncated" else b"garbage" * 20)
    capfd.readouterr()
    assert run.main(["--resume", run_dir]) == 2
    err = _error_line(capfd)
    assert path + " is damaged" in err and "start it over" in err
