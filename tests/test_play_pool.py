"""anima.studio.play: a session's environment is reused by the next session of the same
policy, and that session starts as a fresh one would (seed 0, nothing held)."""

import numpy as np
import pytest

from anima.studio import play

from _runs import make_run


@pytest.fixture
def pol(tmp_path):
    return play.policy_for(make_run(tmp_path / "run"))


@pytest.mark.slow
def test_a_closed_session_gives_its_env_to_the_next(pol):
    first = play.PlaySession(pol)
    fresh = [first.advance() for _ in range(5)]
    env = first.env
    first.submit(play.parse_message('{"type": "set", "label": "CoMVelX", "value": 1.9}'))
    first.submit(play.parse_message('{"type": "push", "force": [900, 0, 0]}'))
    for _ in range(10):
        first.advance()
    first.close()
    assert first.env is None
    with pytest.raises(RuntimeError):
        first.advance()
    second = play.PlaySession(pol)
    assert second.env is env  # reused
    again = [second.advance() for _ in range(5)]
    assert again[-1]["held"] == [] and again[-1]["step"] == 5
    for a, b in zip(fresh, again):  # the same start as a new environment's
        assert a["t"] == b["t"]
        np.testing.assert_allclose(a["bodies"]["pelvis"], b["bodies"]["pelvis"], atol=1e-5)
    other = play.PlaySession(pol)  # the pool is empty now: a new one
    assert other.env is not env
    pooled = {id(env), id(other.env)}
    second.close()
    other.close()
    third = play.PlaySession(pol)
    assert id(third.env) in pooled
    third.close()


def test_the_pool_is_bounded(monkeypatch):
    closed = []

    class FakeEnv:
        def close(self):
            closed.append(self)

        def hold_targets(self, values):
            pass

    class Pol:
        pass

    monkeypatch.setattr(play, "_ENV_POOL", {})
    monkeypatch.setattr(play, "POOL_MAX", 3)
    pols = [Pol() for _ in range(3)]
    envs = [[FakeEnv() for _ in range(3)] for _ in pols]
    for p, es in zip(pols, envs):
        for e in es:
            play._give_env(p, e)
    # two per policy at most, three in all: the oldest returned were closed
    assert sum(len(e[1]) for e in play._ENV_POOL.values()) == 3
    assert envs[0][2] in closed and envs[1][2] in closed and envs[2][2] in closed  # over 2 per policy
    assert envs[0][0] in closed and envs[0][1] in closed and envs[1][0] in closed
    kept = {id(e) for _, es in play._ENV_POOL.values() for e in es}
    assert kept == {id(envs[1][1]), id(envs[2][0]), id(envs[2][1])}
    assert play._take_env(pols[2]) is envs[2][1]


@pytest.mark.slow
def test_a_push_shoves_the_character_in_its_direction(pol):
    still, pushed = play.PlaySession(pol), play.PlaySession(pol)
    pushed.submit(play.parse_message('{"type": "push", "force": [0, 900, 0]}'))
    for _ in range(10):
        calm, shoved = still.advance(), pushed.advance()
    assert shoved["bodies"]["pelvis"][1] - calm["bodies"]["pelvis"][1] > 0.05
    still.close()
    pushed.close()
