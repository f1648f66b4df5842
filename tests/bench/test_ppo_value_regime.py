"""Tests of bench/ppo_value_regime.py: spinup_lite's PPO with SB3's value-function regime."""
import os
import os.path as osp
import subprocess
import sys

import gymnasium as gym
import torch

from bench_scripts import load_bench_script

REPO = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))


def _load():
    return load_bench_script("ppo_value_regime")


def test_the_value_function_takes_exactly_the_policy_steps_at_the_policy_learning_rate(tmp_path, monkeypatch):
    """A known answer: Adam's first step moves every parameter with a non-zero gradient by the learning rate
    (times g / (|g| + eps), within 1e-3 of 1 here). With one policy step allowed, the critic therefore moves
    by at most pi_lr = 3e-4 per weight: one step at the policy's rate, not ppo's 80 at vf_lr = 1e-3."""
    regime = _load()
    torch.manual_seed(0)
    before = {}

    from spinup_lite.algos.ppo import core
    original = core.MLPActorCritic.__init__

    def remember(self, *args, **kwargs):   # keep the critic's initial weights
        original(self, *args, **kwargs)
        before.update({name: p.detach().clone() for name, p in self.v.named_parameters()})

    monkeypatch.setattr(core.MLPActorCritic, "__init__", remember)
    ac = regime.ppo_sb3_value(lambda: gym.make("CartPole-v1"), ac_kwargs=dict(hidden_sizes=(16,)), seed=0,
                              steps_per_epoch=200, epochs=1, train_pi_iters=1, pi_lr=3e-4,
                              logger_kwargs=dict(output_dir=str(tmp_path)))
    moved = max(float((p.detach() - before[name]).abs().max()) for name, p in ac.v.named_parameters())
    assert 3e-4 * 0.999 < moved <= 3e-4 * 1.001
    with open(tmp_path / "progress.txt") as f:
        header, row = f.read().splitlines()[:2]
    assert float(row.split("\t")[header.split("\t").index("StopIter")]) == 1.0


def test_the_regime_runs_through_the_suite_command(tmp_path):
    result = subprocess.run([sys.executable, osp.join(REPO, "bench", "ppo_value_regime.py"), "--budget", "smoke",
                             "--envs", "CartPole-v1", "--data_dir", str(tmp_path)],
                            capture_output=True, text=True, env=dict(os.environ, SPINUP_LITE_WAIT="0"))
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    progress = tmp_path / "ppo-sb3-value_cartpole-v1" / "ppo-sb3-value_cartpole-v1_s0" / "progress.txt"
    lines = progress.read_text().splitlines()
    assert len(lines) == 3 and "StopIter" in lines[0]
