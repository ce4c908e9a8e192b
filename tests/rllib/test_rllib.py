"""RLlib trains the envs for a few iterations: the Gymnasium env single-agent, and the
PettingZoo env multi-agent with one shared policy and with one policy per agent.

RLlib's ``rllib`` extra pins gymnasium 1.2.2, so this runs in its own virtual environment
(``pip install "torch==2.13.0" -e ".[rllib]"``; ``.ci/run`` builds it); elsewhere it is
skipped.
"""

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

import ray  # noqa: E402
from ray.rllib.algorithms.ppo import PPOConfig  # noqa: E402
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec  # noqa: E402
from ray.rllib.core.rl_module.rl_module import RLModuleSpec  # noqa: E402
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv  # noqa: E402
from ray.tune.registry import register_env  # noqa: E402

import cable_envs  # noqa: E402, F401  (registers cable_envs/GantryTransport-v0)
from cable_envs.multi import gantry_v0  # noqa: E402

KW = {"trajectory_length": 12}
AGENTS = gantry_v0.parallel_env().possible_agents


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    register_env("cable_envs_gantry_v0",
                 lambda cfg: ParallelPettingZooEnv(gantry_v0.parallel_env(**cfg)))
    yield
    ray.shutdown()


def _ppo() -> PPOConfig:
    return (PPOConfig()
            .env_runners(num_env_runners=0, rollout_fragment_length=32)
            .training(train_batch_size_per_learner=64, minibatch_size=32, num_epochs=1)
            .debugging(seed=0))


def _train(config: PPOConfig, iterations: int = 2) -> dict:
    algo = config.build_algo()
    try:
        for _ in range(iterations):
            result = algo.train()
    finally:
        algo.stop()
    return result["env_runners"]


def test_rllib_trains_the_gymnasium_env_single_agent():
    r = _train(_ppo().environment("cable_envs/GantryTransport-v0", env_config=KW))
    assert r["num_env_steps_sampled_lifetime"] >= 128
    assert r["episode_len_max"] <= KW["trajectory_length"]
    # a TF in [-1, 1] per step, 11 steps an episode
    assert -11.0 <= r["episode_return_min"] <= r["episode_return_max"] <= 11.0


def test_rllib_trains_the_pettingzoo_env_with_one_shared_policy():
    cfg = (_ppo().environment("cable_envs_gantry_v0", env_config=KW)
           .multi_agent(policies={"shared"}, policy_mapping_fn=lambda aid, *a, **k: "shared")
           .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={"shared": RLModuleSpec()})))
    r = _train(cfg)
    assert r["num_agent_steps_sampled_lifetime"]["gantry_0"] >= 128
    assert set(r["module_episode_returns_mean"]) == {"shared"}


def test_rllib_trains_the_pettingzoo_env_with_one_policy_per_agent():
    cfg = (_ppo().environment("cable_envs_gantry_v0", env_config=KW)
           .multi_agent(policies=set(AGENTS), policy_mapping_fn=lambda aid, *a, **k: aid)
           .rl_module(rl_module_spec=MultiRLModuleSpec(
               rl_module_specs={a: RLModuleSpec() for a in AGENTS})))
    r = _train(cfg)
    assert set(r["module_episode_returns_mean"]) == set(AGENTS)
    # the team reward is shared: every agent's return is the same
    returns = list(r["agent_episode_returns_mean"].values())
    np.testing.assert_allclose(returns, returns[0])
