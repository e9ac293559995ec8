import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

from anima import spec as spec_lib
from anima.adapters import SingleEnv, VectorEnv

SPEC = """
realtime_info: [{label: CoMVelX, min: 0, max: 2, generation: sweep}]
rewards: [{label: HeadHeightRelFeet, objective: maximize, tol_min: 0, tol_max: 1.5, priority: 0.5}]
termination: {max_seconds: 0.5}
"""


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value")
@pytest.mark.slow
def test_single_env_passes_gymnasiums_checker():
    env = SingleEnv(spec_lib.loads(SPEC))
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)


@pytest.mark.slow
def test_vector_env_steps_and_autoresets_in_the_same_step():
    env = VectorEnv(spec_lib.loads(SPEC), num_envs=4, seed=0)
    assert isinstance(env, gym.vector.VectorEnv)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, env.single_observation_space.shape[0])
    done_seen = False
    for _ in range(25):  # 0.5 s episodes at 40 decisions/s end by step 20
        obs, reward, terminated, truncated, infos = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and reward.shape == (4,)
        if (terminated | truncated).any():
            done_seen = True
            assert infos["_final_obs"].tolist() == (terminated | truncated).tolist()
            assert infos["final_obs"].shape == obs.shape
    assert done_seen
    env.close()
