"""Step results in fixed rows: Gymnasium's batched-info format, by hand."""

import numpy as np
import pytest
from gymnasium.vector import VectorEnv

from mjcov.stepbuffers import InfoSchema, StepBuffers

STEP_INFO = {"coverage": 0.25, "collisions": 3, "unstable": False,
             "ranges": np.array([1.0, 2.0]), "reward_time": -0.05}
RESET_INFO = {"coverage": 0.0, "collisions": 0, "unstable": False, "ranges": np.zeros(2)}


def _gymnasium(infos):
    """What Gymnasium's own VectorEnv._add_info makes of the same infos."""
    env = VectorEnv()
    env.num_envs = len(infos)
    out: dict = {}
    for i, info in enumerate(infos):
        out = env._add_info(out, info, i)
    return out


def test_schema_follows_gymnasiums_dtypes():
    schema = InfoSchema(STEP_INFO)
    assert schema.keys == tuple(STEP_INFO)
    dtypes = {k: (d, s) for k, d, s in schema.fields}
    assert dtypes["coverage"] == (np.float64, ()) and dtypes["collisions"] == (np.int64, ())
    assert dtypes["unstable"] == (np.bool_, ()) and dtypes["ranges"] == (np.float64, (2,))
    with pytest.raises(TypeError, match="info\\['name'\\] is a str"):
        InfoSchema({"name": "x"})


def test_rows_batch_like_add_info_with_missing_keys_and_any_key_order():
    buffers = StepBuffers(3, 4, InfoSchema(STEP_INFO))
    low, high = buffers.rows(0, 1), buffers.rows(1, 3)
    shuffled = dict(reversed(list(STEP_INFO.items())))  # same keys, another order
    infos = [STEP_INFO, RESET_INFO, shuffled]
    low.write(0, np.full(4, 1.0), 1.5, True, False, infos[0])
    high.write(0, np.full(4, 2.0), 0.0, False, False, infos[1])
    high.write(1, np.full(4, 3.0), -2.0, False, True, infos[2])
    a = buffers.arrays
    np.testing.assert_array_equal(a["obs"][:, 0], [1.0, 2.0, 3.0])
    assert a["reward"].tolist() == [1.5, 0.0, -2.0]
    assert a["terminated"].tolist() == [True, False, False]
    assert a["truncated"].tolist() == [False, False, True]
    got, want = buffers.batched_infos(), _gymnasium(infos)
    assert got.keys() == want.keys()
    for key in want:
        np.testing.assert_array_equal(got[key], want[key])
        assert got[key].dtype == want[key].dtype, key
    assert got["_reward_time"].tolist() == [True, False, True]
    high.write(0, np.zeros(4), 0.0, False, False, STEP_INFO)  # a stale value is replaced
    high.write(0, np.zeros(4), 0.0, False, False, RESET_INFO)
    assert buffers.batched_infos()["reward_time"][1] == 0.0


def test_a_key_outside_the_schema_is_an_error_and_unseen_keys_are_left_out():
    buffers = StepBuffers(2, 1, InfoSchema(STEP_INFO))
    with pytest.raises(KeyError, match="'extra' is not in the vector env's schema"):
        buffers.rows(0, 2).write(0, np.zeros(1), 0.0, False, False, {"extra": 1})
    rows = buffers.rows(0, 2)
    for i in range(2):
        rows.write(i, np.zeros(1), 0.0, False, False, RESET_INFO)
    assert "reward_time" not in buffers.batched_infos()  # no world has it: as Gymnasium


def test_two_buffers_over_the_same_memory_see_each_others_rows():
    schema = InfoSchema(STEP_INFO)
    one = StepBuffers(2, 3, schema)
    other = StepBuffers(2, 3, schema, raws=one.raws)  # as a worker process views them
    other.rows(1, 2).write(0, np.arange(3.0), 4.0, False, False, STEP_INFO)
    np.testing.assert_array_equal(one.arrays["obs"][1], [0.0, 1.0, 2.0])
    assert one.batched_infos()["collisions"].tolist() == [0, 3]
