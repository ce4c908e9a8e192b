"""The compiled actor kernel against float64 numpy (no torch needed)."""

import pickle

import numpy as np
import pytest

from agents.actor_kernel import PackedMLP, PackedMLPStack, fast_tanh, is_kernel_array
from agents.learned import NumpyPolicy


def test_fast_tanh_matches_numpy_everywhere():
    x = np.concatenate([np.linspace(-20, 20, 400_001), [0.0, 1e-30, -1e-30, 1e-5, 9.0, -9.0]])
    err = np.abs(fast_tanh(x).astype(np.float64) - np.tanh(x))
    assert err.max() < 1e-6  # float32 resolution near 1 is 6e-8; a few ulp is fine
    np.testing.assert_allclose(fast_tanh(np.array([50.0, -50.0])), [1.0, -1.0], atol=3e-7)
    # odd, and monotone up to float32 rounding (wiggles near +-1 of a few ulp there)
    y = fast_tanh(np.linspace(-10, 10, 20_001))
    assert np.diff(y).min() >= -4e-7
    np.testing.assert_array_equal(y, -y[::-1])


def _random_policy(rng, sizes, act, squash, norm):
    layers = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [("linear", (rng.normal(size=(a, b)) / np.sqrt(a), rng.normal(size=b) * 0.1)),
                   (act, None)]
    layers = layers[:-1]
    if act == "tanh" and not squash:
        layers.append(("tanh", None))  # TD3's actor ends in a Tanh layer
    mean = rng.normal(size=sizes[0]) if norm else None
    var = rng.uniform(0.1, 4.0, size=sizes[0]) if norm else None
    return NumpyPolicy(layers, squash, mean, var, clip_obs=3.0)


@pytest.mark.parametrize("act,squash,norm", [("tanh", False, True), ("relu", True, True),
                                             ("relu", False, False), ("tanh", True, False)])
def test_kernel_matches_float64_reference(act, squash, norm):
    rng = np.random.default_rng(1)
    pol = _random_policy(rng, [13, 64, 32, 5], act, squash, norm)
    obs = rng.normal(size=(300, 13)) * 3  # some clipped by the normalisation
    got = pol(obs)
    assert got.shape == (300, 5) and got.dtype == np.float32
    np.testing.assert_allclose(got, pol.reference(obs), atol=2e-6)
    # one row at a time gives what the batch gives
    np.testing.assert_array_equal(np.vstack([pol(o[None]) for o in obs[:20]]), got[:20])
    assert np.all(np.abs(got) <= 1.0)


def test_kernel_round_trips_through_npz_and_checks_shapes():
    rng = np.random.default_rng(2)
    pol = _random_policy(rng, [7, 16, 2], "tanh", False, True)
    back = NumpyPolicy.from_npz(pol.to_npz())
    obs = rng.normal(size=(10, 7))
    np.testing.assert_array_equal(back(obs), pol(obs))
    with pytest.raises(ValueError, match=r"shape \(N, 7\)"):
        pol(np.zeros(7))
    with pytest.raises(ValueError, match=r"shape \(N, 7\)"):
        pol(np.float32(1.0))
    with pytest.raises(ValueError, match=r"shape \(N, 7\).*\(3, 6\)"):
        pol(np.zeros((3, 6), np.float32))  # the typed kernel's own width check
    # float64, float32 strided and a list all give the float32 contiguous answer
    want = pol(obs.astype(np.float32))
    wide = np.zeros((10, 14), np.float32)
    wide[:, ::2] = obs
    for other in (obs, wide[:, ::2], obs.tolist()):
        np.testing.assert_array_equal(pol(other), want)
    assert pol(np.zeros((0, 7), np.float32)).shape == (0, 2)
    with pytest.raises(ValueError, match="do not chain"):
        PackedMLP([np.zeros((3, 4)), np.zeros((5, 2))], [np.zeros(4), np.zeros(2)],
                  ["tanh", "none"], False)
    with pytest.raises(TypeError, match="must follow a linear layer"):
        NumpyPolicy([("tanh", None), ("linear", (np.zeros((2, 2)), np.zeros(2)))], False)


def test_the_kernel_writes_into_a_callers_buffer_bit_for_bit_and_names_a_bad_one():
    rng = np.random.default_rng(3)
    pol = _random_policy(rng, [9, 32, 32, 3], "tanh", False, True)
    kernel = pol.packed
    obs = rng.normal(size=(4, 9)).astype(np.float32)
    want = kernel(obs)
    out = np.full((4, 3), np.nan, np.float32)
    got = kernel(obs, out)
    assert got is out  # written in place, not a copy
    np.testing.assert_array_equal(out, want)
    np.testing.assert_array_equal(kernel(obs.astype(np.float64), out), want)  # converted obs
    with pytest.raises(ValueError, match=r"out must have shape \(4, 3\), got \(4, 2\)"):
        kernel(obs, np.zeros((4, 2), np.float32))
    with pytest.raises(ValueError, match=r"out must be a C-contiguous float32 array.*float64"):
        kernel(obs, np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"out must be a C-contiguous float32"):
        kernel(obs, np.zeros((3, 4), np.float32).T)
    with pytest.raises(ValueError, match=r"shape \(N, 9\)"):  # the obs's error first
        kernel(np.zeros((4, 8), np.float32), out)
    # a stack of them writes into one too, row n by MLP n
    other = _random_policy(rng, [9, 32, 32, 3], "tanh", False, True).packed
    stack = PackedMLPStack([kernel, other])
    two = np.empty((2, 3), np.float32)
    assert stack(obs[:2], two) is two
    np.testing.assert_array_equal(two, np.vstack([kernel(obs[:1]), other(obs[1:2])]))
    with pytest.raises(ValueError, match=r"out must be a C-contiguous float32 array of shape \(2, 3\)"):
        stack(obs[:2], np.zeros((2, 2), np.float32))


def test_the_entry_point_is_the_checked_call_without_its_checks():
    rng = np.random.default_rng(4)
    # hidden widths that are not multiples of 4: the blocks' remainder rows too
    kernel = _random_policy(rng, [13, 30, 30, 5], "tanh", False, True).packed
    obs = (rng.normal(size=(6, 13)) * 2).astype(np.float32)
    want = kernel(obs)
    # a batch's rows run inside each block of W, one row alone through the plain matvec:
    # every row the same bit for bit either way
    np.testing.assert_array_equal(np.vstack([kernel(obs[n:n + 1]) for n in range(6)]), want)
    out = np.full((6, 5), np.nan, np.float32)
    assert kernel.entry(obs, *kernel.params, out) is True
    np.testing.assert_array_equal(out, want)
    assert kernel.entry(np.ascontiguousarray(obs[:, :12]), *kernel.params, out) is False
    assert kernel.entry(obs, *kernel.params, np.zeros((6, 4), np.float32)) is False
    # what the entry point may be given, and what it may not (it reads these as C arrays)
    assert is_kernel_array(obs) and is_kernel_array(out)
    for bad in (obs.astype(np.float64), np.asfortranarray(obs), obs.T, obs[0], obs.tolist()):
        assert not is_kernel_array(bad)
    others = [_random_policy(rng, [13, 30, 30, 5], "tanh", False, True).packed for _ in range(5)]
    stack = PackedMLPStack([kernel, *others])
    assert stack.entry(obs, *stack.params, out) is True
    np.testing.assert_array_equal(out, stack(obs))
    assert stack.entry(obs[:5], *stack.params, out[:5]) is False  # one row per MLP
    # the entry point is not kept on the object: a kernel still pickles
    back = pickle.loads(pickle.dumps(kernel))
    np.testing.assert_array_equal(back(obs), want)


def test_a_shared_policy_wider_than_the_envs_batch_reads_its_own_padded_batch():
    """A shared actor whose input is wider than the env's observations (padded for a larger
    team) is given each agent's observation zero-padded to its width: with zero weights on
    the extra inputs it plans what the original plans."""
    pytest.importorskip("gymnasium")
    from agents import make_task, rollout
    from agents.learned import LearnedPlanner
    from training.base.policy_file import POLICY_DIR, load_bundle

    bundle = load_bundle(POLICY_DIR / "ma_shared.zip")
    actor = bundle.actors["shared"]
    (kind, (w0, b0)), rest = actor.layers[0], actor.layers[1:]
    extra = 5
    wide = NumpyPolicy([(kind, (np.vstack([w0, np.zeros((extra, w0.shape[1]))]), b0)), *rest],
                       actor.squash, np.concatenate([actor.obs_mean, np.zeros(extra)]),
                       np.concatenate([actor.obs_var, np.ones(extra)]), actor.clip_obs,
                       actor.epsilon)
    task = make_task("fast_eight", scenario="paper", T=20)
    narrow = LearnedPlanner({"shared": actor}, "shared", bundle.meta["env"])
    padded = LearnedPlanner({"shared": wide}, "shared", bundle.meta["env"])
    want, got = rollout(narrow, task), rollout(padded, task)
    assert padded._padded and not narrow._padded
    np.testing.assert_allclose(got.plan.q, want.plan.q, atol=1e-5)
    assert len(got.plan.decision_seconds) == task.T - 1
    # an actor narrower than the team's observations is refused by name
    d = w0.shape[0]
    cut = NumpyPolicy([(kind, (w0[:d - 2], b0)), *rest], actor.squash, actor.obs_mean[:d - 2],
                      actor.obs_var[:d - 2], actor.clip_obs, actor.epsilon)
    with pytest.raises(ValueError, match=rf"reads {d - 2} inputs, but this team's longest "
                                         rf"observation has {d}"):
        rollout(LearnedPlanner({"shared": cut}, "shared", bundle.meta["env"]), task)


def test_a_stack_runs_row_n_through_mlp_n_bit_for_bit_and_refuses_mixed_shapes():
    rng = np.random.default_rng(5)
    pols = [_random_policy(rng, [9, 16, 16, 2], "tanh", False, True) for _ in range(4)]
    stack = PackedMLPStack([p.packed for p in pols])
    obs = rng.normal(size=(4, 9)) * 2
    want = np.vstack([p(obs[n:n + 1]) for n, p in enumerate(pols)])
    np.testing.assert_array_equal(stack(obs), want)  # the same kernel on each row
    np.testing.assert_allclose(stack(obs), np.vstack([p.reference(obs[n:n + 1])
                                                      for n, p in enumerate(pols)]), atol=2e-6)
    with pytest.raises(ValueError, match=r"shape \(4, 9\), got \(3, 9\)"):
        stack(obs[:3])  # one row per MLP
    with pytest.raises(ValueError, match=r"shape \(4, 9\), got \(4, 8\)"):
        stack(obs[:, :8])
    other = _random_policy(rng, [9, 16, 2], "tanh", False, True)
    assert not PackedMLPStack.fits([pols[0].packed, other.packed])
    with pytest.raises(ValueError, match=r"MLP 1 has another architecture \(dims \[9, 16, 2\]\)"):
        PackedMLPStack([pols[0].packed, other.packed])


def test_independent_actors_decide_in_one_call_with_the_same_plan_as_one_call_each():
    pytest.importorskip("gymnasium")
    from agents import make_task, rollout
    from training.base.policy_file import POLICY_DIR, planner_from_file

    task = make_task("fast_eight", scenario="paper", T=60)
    planner = planner_from_file(POLICY_DIR / "ma_independent.zip")
    stacked = rollout(planner, task)
    assert isinstance(planner._kernel, PackedMLPStack)  # the shipped actors share one architecture
    reset = planner.reset

    def one_call_each(t):
        reset(t)
        planner._kernel = None

    planner.reset = one_call_each
    each = rollout(planner, task)
    np.testing.assert_array_equal(stacked.plan.q, each.plan.q)
    assert stacked.metrics.mean_tf == each.metrics.mean_tf


@pytest.mark.parametrize("name", ["ppo_bc", "ma_shared"])
def test_a_learned_planner_refuses_a_state_not_its_own_and_keeps_its_env(name):
    pytest.importorskip("gymnasium")
    from agents import make_task, rollout
    from training.base.policy_file import POLICY_DIR, planner_from_file

    task = make_task("fast_eight", scenario="paper", T=12)
    planner = planner_from_file(POLICY_DIR / f"{name}.zip")
    want = rollout(planner, task).plan.q
    planner.reset(task)
    q1 = planner.act(0, task.q_start.copy())
    np.testing.assert_array_equal(q1, want[1])
    with pytest.raises(RuntimeError, match="step by step"):
        planner.act(2, q1)  # a skipped step
    with pytest.raises(RuntimeError, match="step by step"):
        planner.act(1, q1 + 1e-6)  # not where its env stands
    with pytest.raises(RuntimeError, match="step by step"):
        planner.act(1, np.full_like(q1, np.nan))
    # the refused calls neither stepped its env nor counted as decisions
    np.testing.assert_array_equal(planner.act(1, q1), want[2])
    assert len(planner._decisions) == 2
