"""Tests of ExperimentGrid, call_experiment and setup_logger_kwargs: names, folders, subprocesses."""
import json
import os
import os.path as osp
import re
import sys

import pytest
import torch

import spinup_lite.user_config as user_config
from spinup_lite.utils import experiment, grid_runner, run_utils
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.run_utils import (ExperimentFailed, ExperimentGrid, call_experiment, default_shorthand,
                                         read_launch_file, setup_logger_kwargs, value_to_str)


def _recording_thunk(fail=False):
    """A fake training function: writes its kwargs to ``output_dir/kwargs.json`` (one file per rank)."""
    def thunk(env_fn=None, logger_kwargs=None, **kwargs):
        if fail:
            raise RuntimeError("this fake run breaks")
        try:   # whether the parent process has torch's library loaded (None where /proc cannot tell)
            with open("/proc/%d/maps" % os.getppid()) as f:
                parent_loaded_torch = "libtorch" in f.read()
        except OSError:
            parent_loaded_torch = None
        record = dict(kwargs, logger_kwargs=logger_kwargs,
                      env_id=env_fn().spec.id if env_fn is not None else None,
                      rank=os.environ.get("RANK"), world_size=os.environ.get("WORLD_SIZE"),
                      parent_loaded_torch=parent_loaded_torch)
        record = {key: (value.__name__ if isinstance(value, type) else value) for key, value in record.items()}
        os.makedirs(logger_kwargs["output_dir"], exist_ok=True)
        name = "kwargs%s.json" % (os.environ.get("RANK") or "")
        with open(osp.join(logger_kwargs["output_dir"], name), "w") as f:
            json.dump(record, f, default=str)
    return thunk


def _read(run_dir, name="kwargs.json"):
    with open(osp.join(run_dir, name)) as f:
        return json.load(f)


# ----------------------------------------------------------------------------------------------------------
# Shorthands and value strings
# ----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("key, shorthand", [
    ("clip_ratio", "cli"),
    ("ac_kwargs:activation", "ac-act"),
    ("ac_kwargs:hidden_sizes", "ac-hid"),
    ("steps_per_epoch", "ste"),
    ("pi_lr", "pi"),
    ("a:bcde:fg", "a-bcd-fg"),
])
def test_default_shorthand(key, shorthand):
    assert default_shorthand(key) == shorthand


@pytest.mark.parametrize("value, text", [
    (0.1, "0-1"),
    ([32, 32], "32-32"),
    ((32,), "32"),
    (torch.nn.ReLU, "relu"),
    (torch.nn.Tanh, "tanh"),
    ("CartPole-v1", "cartpole-v1"),
    (-0.5, "neg0-5"),
    (True, "true"),
    (3e-4, "0-0003"),
])
def test_value_to_str(value, text):
    assert value_to_str(value) == text


# ----------------------------------------------------------------------------------------------------------
# setup_logger_kwargs: where results go
# ----------------------------------------------------------------------------------------------------------

def test_setup_logger_kwargs_without_datestamp(tmp_path):
    data = str(tmp_path)
    assert setup_logger_kwargs("exp", data_dir=data) == dict(output_dir=osp.join(data, "exp"), exp_name="exp")
    assert setup_logger_kwargs("exp", seed=3, data_dir=data) == dict(
        output_dir=osp.join(data, "exp", "exp_s3"), exp_name="exp")


def test_setup_logger_kwargs_with_datestamp(tmp_path):
    kwargs = setup_logger_kwargs("exp", seed=3, data_dir=str(tmp_path), datestamp=True)
    relative = osp.relpath(kwargs["output_dir"], str(tmp_path))
    match = re.fullmatch(r"(\d\d-\d\d-\d\d)_exp/(\d\d-\d\d-\d\d)_\d\d-\d\d-\d\d-exp_s3", relative)
    assert match is not None, relative
    assert match.group(1) == match.group(2)
    no_seed = setup_logger_kwargs("exp", data_dir=str(tmp_path), datestamp=True)
    assert re.fullmatch(r"\d\d-\d\d-\d\d_exp", osp.relpath(no_seed["output_dir"], str(tmp_path)))


def test_user_config_data_dir_and_force_datestamp(tmp_path, monkeypatch):
    monkeypatch.setattr(user_config, "DEFAULT_DATA_DIR", str(tmp_path / "default"))
    assert setup_logger_kwargs("e", seed=0)["output_dir"] == str(tmp_path / "default" / "e" / "e_s0")
    monkeypatch.setattr(user_config, "FORCE_DATESTAMP", True)
    forced = osp.relpath(setup_logger_kwargs("e", seed=0)["output_dir"], str(tmp_path / "default"))
    assert re.fullmatch(r"\d\d-\d\d-\d\d_e/\d\d-\d\d-\d\d_\d\d-\d\d-\d\d-e_s0", forced), forced


def test_seed_worked_example_full_path(tmp_path):
    """data_dir/YY-MM-DD_ppo_ant_cli0-1_h32-32/YY-MM-DD_HH-MM-SS-ppo_ant_cli0-1_h32-32_s10 from the seed."""
    grid = ExperimentGrid("ppo_ant")
    grid.add("env_name", "Ant-v5")
    grid.add("clip_ratio", [0.1, 0.2])
    grid.add("ac_kwargs:hidden_sizes", [[32, 32], [64, 32]], "h")
    grid.add("ac_kwargs:activation", torch.nn.Tanh)
    grid.add("seed", [0, 10, 20])
    variant = [v for v in grid.variants()
               if v["clip_ratio"] == 0.1 and v["ac_kwargs"]["hidden_sizes"] == [32, 32] and v["seed"] == 10][0]
    name = grid.variant_name(variant)
    assert name == "ppo_ant_cli0-1_h32-32"
    output_dir = setup_logger_kwargs(name, seed=10, data_dir=str(tmp_path), datestamp=True)["output_dir"]
    assert re.fullmatch(r"\d\d-\d\d-\d\d_ppo_ant_cli0-1_h32-32/\d\d-\d\d-\d\d_\d\d-\d\d-\d\d-ppo_ant_cli0-1_h32-32_s10",
                        osp.relpath(output_dir, str(tmp_path)))


# ----------------------------------------------------------------------------------------------------------
# ExperimentGrid: variants and names
# ----------------------------------------------------------------------------------------------------------

def test_variants_are_every_combination_with_colons_nested():
    grid = ExperimentGrid("g")
    grid.add("base:param:a", [1, 2])
    grid.add("base:param:b", 3)
    grid.add("seed", [0, 10, 20])
    variants = grid.variants()
    assert len(variants) == 6
    assert variants[0] == {"base": {"param": {"a": 1, "b": 3}}, "seed": 0}
    assert [v["base"]["param"]["a"] for v in variants] == [1, 1, 1, 2, 2, 2]  # first added varies slowest
    assert [v["seed"] for v in variants] == [0, 10, 20, 0, 10, 20]


def test_a_whole_dict_and_its_entries_combine_without_changing_the_value():
    shared = dict(hidden_sizes=[64], activation=torch.nn.Tanh)
    grid = ExperimentGrid("g")
    grid.add("ac_kwargs:activation", [torch.nn.ReLU, torch.nn.ELU])
    grid.add("ac_kwargs", shared)
    variants = grid.variants()
    assert [v["ac_kwargs"] for v in variants] == [dict(hidden_sizes=[64], activation=torch.nn.ReLU),
                                                  dict(hidden_sizes=[64], activation=torch.nn.ELU)]
    assert shared == dict(hidden_sizes=[64], activation=torch.nn.Tanh)  # not changed in place


def test_an_entry_of_something_that_is_not_a_dict_is_an_error():
    grid = ExperimentGrid("g")
    grid.add("ac_kwargs", 5)
    grid.add("ac_kwargs:activation", torch.nn.ReLU)
    with pytest.raises(UserError, match="not a dict"):
        grid.variants()


def test_variant_names_follow_the_suffix_rules():
    grid = ExperimentGrid("ppo-bench")
    grid.add("env_name", "CartPole-v1", "", True)             # in_name, no shorthand: the value alone
    grid.add("seed", [0, 10])                                  # never in the name
    grid.add("epochs", 10)                                     # one value: not in the name
    grid.add("ac_kwargs:hidden_sizes", [(32,), (64, 64)], "hid")
    grid.add("ac_kwargs:activation", [torch.nn.Tanh, torch.nn.ReLU], "")
    names = [grid.variant_name(v) for v in grid.variants()]
    assert sorted(set(names)) == ["ppo-bench_cartpole-v1_hid32_relu", "ppo-bench_cartpole-v1_hid32_tanh",
                                  "ppo-bench_cartpole-v1_hid64-64_relu", "ppo-bench_cartpole-v1_hid64-64_tanh"]
    assert len(names) == 8  # each name once per seed


def test_variant_name_without_grid_name_and_with_flat_keys():
    grid = ExperimentGrid()
    grid.add("clip_ratio", [0.1, 0.2])
    assert grid.variant_name({"clip_ratio": 0.2}) == "cli0-2"


def test_default_shorthand_off_uses_the_full_key(monkeypatch):
    monkeypatch.setattr(user_config, "DEFAULT_SHORTHAND", False)
    grid = ExperimentGrid("g")
    grid.add("ac_kwargs:activation", [torch.nn.Tanh, torch.nn.ReLU])
    assert grid.variant_name(grid.variants()[0]) == "g_ac_kwargs-activationtanh"


@pytest.mark.parametrize("add_calls, words", [
    ([("seed", [0]), ("seed", [1])], "added twice"),
    ([("num_cpu", [2])], "run()"),
    ([("gamma", [])], "no values"),
    ([("", [1])], "non-empty"),
])
def test_add_errors(add_calls, words):
    grid = ExperimentGrid("g")
    with pytest.raises(UserError, match=re.escape(words)):
        for key, vals in add_calls:
            grid.add(key, vals)


def test_print_shows_keys_shorthands_and_values(capsys):
    grid = ExperimentGrid("shown")
    grid.add("clip_ratio", [0.1, 0.2])
    grid.add("ac_kwargs:activation", torch.nn.ReLU)
    grid.print()
    out = capsys.readouterr().out
    assert "'shown'" in out and "2 run(s)" in out
    assert re.search(r"clip_ratio\s+\[cli\]\s+0.1, 0.2", out)
    assert re.search(r"ac_kwargs:activation\s+\[ac-act\]\s+torch.nn.ReLU", out)


# ----------------------------------------------------------------------------------------------------------
# ExperimentGrid.run and call_experiment (each run is a real subprocess)
# ----------------------------------------------------------------------------------------------------------

def test_grid_run_launches_each_variant(tmp_path):
    grid = ExperimentGrid("grid")
    grid.add("env_name", "CartPole-v1")
    grid.add("gamma", [0.9, 0.99])
    grid.add("ac_kwargs:activation", torch.nn.ReLU)
    grid.run(_recording_thunk(), data_dir=str(tmp_path))
    for gamma, folder in [(0.9, "grid_gam0-9"), (0.99, "grid_gam0-99")]:
        run_dir = osp.join(str(tmp_path), folder, folder + "_s0")
        record = _read(run_dir)
        assert record["gamma"] == gamma and record["seed"] == 0
        assert record["env_id"] == "CartPole-v1"  # env_name became env_fn, inside the subprocess
        assert "env_name" not in record
        assert record["ac_kwargs"] == {"activation": "<class 'torch.nn.modules.activation.ReLU'>"}
        assert record["logger_kwargs"] == dict(output_dir=run_dir, exp_name=folder)


def test_grid_run_with_a_parameter_of_functions(tmp_path):
    first, second = _recording_thunk(), _recording_thunk()
    first.__name__, second.__name__ = "first", "second"
    grid = ExperimentGrid("fns")
    grid.add("algo", [first, second], "")
    grid.add("epochs", 2)
    grid.run("algo", data_dir=str(tmp_path))
    assert _read(osp.join(str(tmp_path), "fns_first", "fns_first_s0"))["epochs"] == 2
    assert _read(osp.join(str(tmp_path), "fns_second", "fns_second_s0"))["epochs"] == 2
    with pytest.raises(UserError, match="not a grid parameter"):
        grid.run("missing")


def test_grid_run_waits_as_configured(tmp_path, monkeypatch):
    slept = []
    monkeypatch.setattr(grid_runner.time, "sleep", slept.append)
    grid = ExperimentGrid("wait")
    grid.add("seed", [0, 1])
    monkeypatch.setenv("SPINUP_LITE_WAIT", "2.5")
    grid.run(_recording_thunk(), data_dir=str(tmp_path))
    assert slept == [2.5]
    monkeypatch.delenv("SPINUP_LITE_WAIT")
    monkeypatch.setattr(user_config, "WAIT_BEFORE_LAUNCH", 4)
    grid.run(_recording_thunk(), data_dir=str(tmp_path))
    assert slept == [2.5, 4.0]


def test_grid_refuses_runs_that_would_share_a_folder(tmp_path):
    grid = ExperimentGrid("same")
    grid.add("ac_kwargs:hidden_sizes", [[32], (32,)], "h")
    with pytest.raises(UserError, match="same folder"):
        grid.run(_recording_thunk(), data_dir=str(tmp_path))
    assert not osp.exists(osp.join(str(tmp_path), "same_h32"))


def test_grid_refuses_shared_shorthands_only_when_both_are_in_names(tmp_path):
    grid = ExperimentGrid("sh")
    grid.add("train_pi_iters", [40, 80])
    grid.add("train_v_iters", [40, 80])
    with pytest.raises(UserError, match="'tra'"):
        grid.run(_recording_thunk(), data_dir=str(tmp_path))
    single = ExperimentGrid("sh")
    single.add("train_pi_iters", 40)
    single.add("train_v_iters", [40, 80])
    single.run(_recording_thunk(), data_dir=str(tmp_path))  # only one of them is in the names: fine
    assert osp.exists(osp.join(str(tmp_path), "sh_tra80", "sh_tra80_s0", "kwargs.json"))


def test_a_failing_run_stops_the_grid(tmp_path, capfd):
    grid = ExperimentGrid("broken")
    grid.add("seed", [0, 1])
    with pytest.raises(ExperimentFailed) as caught:
        grid.run(_recording_thunk(fail=True), data_dir=str(tmp_path))
    assert caught.value.code == 1 and caught.value.returncode == 1
    assert caught.value.output_dir == osp.join(str(tmp_path), "broken", "broken_s0")
    err = capfd.readouterr().err
    assert "RuntimeError: this fake run breaks" in err           # the child's traceback is shown
    assert "spinup_lite: error: experiment broken failed" in err
    assert "1 run(s) after it" in err
    assert not osp.exists(osp.join(str(tmp_path), "broken", "broken_s1"))


def test_call_experiment_writes_launch_json_and_returns_the_folder(tmp_path):
    def unsaveable():
        return None
    output_dir = call_experiment("one", _recording_thunk(), seed=4, data_dir=str(tmp_path), env_name="CartPole-v1",
                                 epochs=3, ac_kwargs=dict(hidden_sizes=(8, 8), activation=torch.nn.ELU),
                                 helper=unsaveable)
    assert output_dir == osp.join(str(tmp_path), "one", "one_s4")
    with open(osp.join(output_dir, "launch.json")) as f:
        raw = json.load(f)
    assert raw["algo"] == "thunk" and raw["thunk"].endswith("_recording_thunk.<locals>.thunk")
    assert raw["exp_name"] == "one" and raw["seed"] == 4 and raw["num_cpu"] == 1
    assert raw["env_name"] == "CartPole-v1"
    assert raw["kwargs"] == dict(epochs=3, ac_kwargs=dict(hidden_sizes=[8, 8],
                                                          activation={"__callable__": "torch.nn.ELU"}))
    assert list(raw["not_saved"]) == ["helper"]
    decoded = read_launch_file(output_dir)
    assert decoded["kwargs"]["ac_kwargs"]["activation"] is torch.nn.ELU


def test_call_experiment_keeps_given_logger_kwargs(tmp_path):
    chosen = dict(output_dir=str(tmp_path / "here"), exp_name="mine", resume=True)
    assert call_experiment("ignored", _recording_thunk(), logger_kwargs=chosen) == chosen["output_dir"]
    assert _read(chosen["output_dir"])["logger_kwargs"] == chosen


def test_call_experiment_with_two_processes(tmp_path):
    output_dir = call_experiment("two", _recording_thunk(), num_cpu=2, data_dir=str(tmp_path), epochs=1)
    ranks = sorted(_read(output_dir, "kwargs%d.json" % rank)["rank"] for rank in (0, 1))
    assert ranks == ["0", "1"]
    assert _read(output_dir, "kwargs0.json")["world_size"] == "2"
    # The process that started the two (run_entrypoint's, which only waits for them) never imported torch.
    if sys.platform.startswith("linux"):
        assert _read(output_dir, "kwargs0.json")["parent_loaded_torch"] is False


def test_num_cpu_auto_and_bad_values(monkeypatch):
    monkeypatch.setattr(experiment.os, "cpu_count", lambda: 6)
    assert run_utils.resolve_num_cpu("auto") == 6
    assert run_utils.resolve_num_cpu(3) == 3
    for bad in (0, -1, 2.0, "two", True):
        with pytest.raises(UserError, match="num_cpu"):
            run_utils.resolve_num_cpu(bad)


def test_read_launch_file_errors(tmp_path):
    with pytest.raises(UserError, match="no launch.json"):
        read_launch_file(str(tmp_path))
    (tmp_path / "launch.json").write_text("{not json")
    with pytest.raises(UserError, match="damaged"):
        read_launch_file(str(tmp_path))
