"""The atlas's computations on hand-made numbers and on a hand-made run folder."""
import json

import numpy as np
import pytest

from spinup_lite.debug import atlas


def test_envelope_is_median_min_max_cut_to_the_shortest_run():
    median, low, high = atlas.envelope([np.array([1.0, 5.0, 9.0]), np.array([3.0, 1.0]), np.array([2.0, 3.0, 4.0])])
    np.testing.assert_allclose(median, [2.0, 3.0])
    np.testing.assert_allclose(low, [1.0, 1.0])
    np.testing.assert_allclose(high, [3.0, 5.0])
    with pytest.raises(ValueError):
        atlas.envelope([])


def test_q_ratio_is_one_for_a_critic_that_matches_an_endless_constant_reward():
    columns = dict(AverageQ1Vals=np.array([200.0, 50.0]), AverageEpRet=np.array([2000.0, 2000.0]),
                   EpLen=np.array([1000.0, 1000.0]))
    np.testing.assert_allclose(atlas.q_to_return_ratio(columns, gamma=0.99), [1.0, 0.25])


def test_load_signature_reads_seeds_bugs_and_columns(tmp_path):
    for seed, bug in ((10, "done_ignored"), (0, "done_ignored")):
        run = tmp_path / "sac_done_ignored" / f"sac_done_ignored_s{seed}"
        run.mkdir(parents=True)
        (run / "bug.json").write_text(json.dumps({"bug": bug}))
        (run / "progress.txt").write_text("Epoch\tAverageEpRet\n0\t1.5\n1\t%d\n" % seed)
        (run / "config.json").write_text(json.dumps({"epochs": 2}))
    unfinished = tmp_path / "sac_done_ignored" / "sac_done_ignored_s20"
    unfinished.mkdir()
    (unfinished / "bug.json").write_text(json.dumps({"bug": "done_ignored"}))
    (unfinished / "config.json").write_text(json.dumps({"epochs": 2}))
    (unfinished / "progress.txt").write_text("Epoch\tAverageEpRet\n0\t1.5\n")
    runs = atlas.load_signature(str(tmp_path), "sac_done_ignored")
    assert [(seed, bug) for seed, bug, _ in runs] == [(0, "done_ignored"), (10, "done_ignored")]
    np.testing.assert_allclose(runs[1][2]["AverageEpRet"], [1.5, 10.0])
