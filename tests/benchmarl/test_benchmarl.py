"""BenchMARL's experiment runner trains MAPPO and IPPO on the cable-transport tasks for a
few iterations, and the trained actors leave torch for the project's policy-file format
with the same actions.

BenchMARL pins its own torchrl, so this runs in its own virtual environment
(``pip install "torch==2.13.0" -e ".[benchmarl]"``; ``.ci/run`` builds it); elsewhere it
is skipped.
"""

import numpy as np
import pytest

pytest.importorskip("benchmarl")

import torch  # noqa: E402
from torchrl.envs import Compose  # noqa: E402
from torchrl.envs.utils import ExplorationType, set_exploration_type  # noqa: E402

from agents.learned import NumpyPolicy  # noqa: E402
from cable_envs.multi.benchmarl_task import (  # noqa: E402
    CableTransportTask,
    actor_layers,
    register,
)
from cable_envs.multi.torchrl import TorchTransportEnv  # noqa: E402
from training.base.policy_file import load_bundle  # noqa: E402
from training.runs.benchmarl_run import export_bundle, make_experiment  # noqa: E402

SMALL = {"frames": 2400, "frames_per_batch": 1200, "n_envs": 20, "minibatch_size": 200,
         "minibatch_iters": 2, "cells": (32, 32)}


def _params(exp) -> dict[str, torch.Tensor]:
    return {g: torch.cat([p.detach().flatten().clone()
                          for p in exp.algorithm.get_policy_for_loss(g).parameters()])
            for g in exp.group_map}


@pytest.mark.parametrize("algorithm,task", [("mappo", "paper"), ("ippo", "mixed")])
def test_benchmarl_trains_a_few_iterations_and_exports_the_same_actor(algorithm, task, tmp_path):
    exp = make_experiment(algorithm, task, seed=0, folder=tmp_path, **SMALL)
    before = _params(exp)
    exp.run()
    assert exp.n_iters_performed == 2 and exp.total_frames == 2400
    after = _params(exp)
    for g in exp.group_map:  # the optimiser moved every group's actor
        assert after[g].shape == before[g].shape and not torch.equal(after[g], before[g])
    # the exported numpy actor, on raw observations, is the torch policy's deterministic
    # action on the task's normalised ones
    env = TorchTransportEnv(num_envs=8, **exp.task.env_options())
    env.set_seed(3)
    td = env.reset()
    transforms = exp.task.get_env_transforms(env)
    assert len(transforms) == (2 if task == "paper" else 3)  # normalize_obs: every group + state
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        out = exp.policy(Compose(*transforms)(td.clone()))
    bundle = export_bundle(exp, f"{task}_{algorithm}_test", algorithm, 1.0, tmp_path / "p.zip")
    actors = {g: bundle.actors["shared" if task == "paper" else names[0]]
              for g, names in exp.group_map.items()}
    for g, actor in actors.items():
        n_act = exp.action_spec[g, "action"].shape[-1]
        obs = td[g, "observation"].numpy().reshape(-1, td[g, "observation"].shape[-1])
        want = out[g, "action"].numpy().reshape(-1, n_act)
        np.testing.assert_allclose(actor.reference(obs), want, atol=1e-5)
        np.testing.assert_allclose(actor(obs), want, atol=1e-4)  # the float32 kernel
        plain = NumpyPolicy(actor_layers(exp.algorithm.get_policy_for_loss(g), g, n_act), True)
        z = Compose(*transforms)(td.clone())[g, "observation"].numpy().reshape(obs.shape)
        np.testing.assert_allclose(plain.reference(z), want, atol=1e-5)
    assert bundle.mode == ("shared" if task == "paper" else "independent")
    v = bundle.meta["validation"]
    assert -1.0 <= v["mean_tf"] <= 1.0 and 0.0 <= v["closure_fraction"] <= 1.0
    loaded = load_bundle(tmp_path / "p.zip")
    assert loaded.meta["models"] == bundle.meta["models"] and loaded.meta["trainer"] == "benchmarl"
    rng = np.random.default_rng(0)
    for key, actor in bundle.actors.items():
        x = rng.uniform(-1, 1, (5, actor.packed.obs_dim))
        np.testing.assert_array_equal(loaded.actors[key](x), actor(x))


def test_task_specs_split_the_global_state_from_the_agents_observations():
    task = CableTransportTask.MIXED.get_from_yaml()
    env = task.get_env_fun(num_envs=4, continuous_actions=True, seed=0, device="cpu")()
    assert task.group_map(env) == {"gantry": ["gantry_0", "gantry_1"], "mobile": ["mobile_0"]}
    obs = task.observation_spec(env)
    assert "state" not in obs.keys() and set(obs.keys()) == {"gantry", "mobile"}
    assert task.state_spec(env)["state"].shape == env.batch.state_space.shape
    assert task.max_steps(env) == task.config["trajectory_length"] - 1
    stats = task.observation_stats()
    assert set(stats) == {("gantry", "observation"), ("mobile", "observation"), "state"}
    mean, std = stats["mobile", "observation"]
    assert mean.shape == std.shape == env.batch.observation_spaces["mobile"].shape[-1:]
    assert np.all(std > 0) and task.observation_stats() is stats  # computed once
    assert task.action_spec(env)["mobile", "action"].shape == (1, 2)


def test_bad_task_options_and_discrete_actions_get_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="continuous"):
        CableTransportTask.PAPER.get_from_yaml().get_env_fun(4, False, 0, "cpu")
    bad = CableTransportTask.PAPER.get_task({"scenario": "paper", "horizont": 3})
    with pytest.raises(TypeError, match="horizont"):
        bad.get_env_fun(4, True, 0, "cpu")()
    f = tmp_path / "t.yaml"
    f.write_text("- a list\n")
    with pytest.raises(ValueError, match="mapping of env options"):
        CableTransportTask.PAPER.get_from_yaml(str(f))
    with pytest.raises(ValueError, match="algorithm must be one of"):
        make_experiment("maddpg", "paper", frames=10)
    with pytest.raises(ValueError, match="multiple of n_envs"):
        make_experiment("mappo", "paper", frames=10, frames_per_batch=100, n_envs=30)


def test_register_puts_the_tasks_in_benchmarls_registry():
    from benchmarl.environments import task_config_registry

    register()
    assert task_config_registry["cable_envs/paper"] is CableTransportTask.PAPER
    assert task_config_registry["cable_envs/mixed"] is CableTransportTask.MIXED
