import numpy as np
import pytest

from cable_envs.model import Attachment, tension_factor
from cable_envs.model.analysis import (
    PAPER_SWEEP_POSE,
    attachment_sweep,
    base_sweep,
    optimise_design,
    orientation_workspace,
    workspace_map,
)


def test_workspace_map_matches_pointwise(paper):
    xs, ys = np.linspace(-0.6, 0.6, 7), np.linspace(-0.5, 0.5, 5)
    w = workspace_map(paper, xs, ys, phi=0.3)
    assert w.shape == (5, 7)
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            P = paper.pulling_map([x, y, 0.3], paper.mid_base())
            assert w[j, i] == pytest.approx(float(tension_factor(P)), abs=1e-12)
    o = orientation_workspace(paper, xs, ys, [0.0, 0.3])
    assert np.array_equal(o[1], w)


def test_attachment_sweep_matches_moved_payload(paper):
    fa, fb = np.linspace(0, 1, 4), np.linspace(0, 1, 3)
    grid = attachment_sweep(paper, fa, fb)
    specs = list(paper.payload.attachment_specs)
    for j, b in enumerate(fb):
        for i, a in enumerate(fa):
            specs[0], specs[1] = Attachment.edge(1, a), Attachment.edge(2, b)
            moved = paper.with_payload(paper.payload.with_attachments(specs))
            P = moved.pulling_map(PAPER_SWEEP_POSE, moved.mid_base())
            assert grid[j, i] == pytest.approx(float(tension_factor(P)), abs=1e-12)
    # fraction 0 of edge 1 is A's tip, fraction 0 of edge 2 is B's tip: the unmoved payload
    assert grid[0, 0] == pytest.approx(
        float(tension_factor(paper.pulling_map(PAPER_SWEEP_POSE, paper.mid_base()))))


def test_base_sweep_matches_pointwise(paper):
    va, vb = np.linspace(0, 1, 5), np.linspace(0, 1, 4)
    grid = base_sweep(paper, va, vb)
    for j, b in enumerate(vb):
        for i, a in enumerate(va):
            base = np.array([a, b, 0.5, 0.5])
            assert grid[j, i] == pytest.approx(
                float(tension_factor(paper.pulling_map(PAPER_SWEEP_POSE, base))), abs=1e-12)


@pytest.mark.parametrize("over", ["base", "attachments"])
def test_design_optimiser_beats_sweep_and_is_seeded(paper, over):
    r = optimise_design(paper, over=over, n_samples=1024, n_starts=4, seed=3)
    again = optimise_design(paper, over=over, n_samples=1024, n_starts=4, seed=3)
    assert r.tf == again.tf and np.array_equal(r.params, again.params)
    if over == "base":
        grid = base_sweep(paper, np.linspace(0, 1, 21), np.linspace(0, 1, 21))
        assert r.tf >= grid.max() - 1e-9  # all four gantries free: at least the 2-D sweep
        assert paper.tension_factor(PAPER_SWEEP_POSE[None], r.base[None])[0] == pytest.approx(r.tf)
    else:
        assert r.tf > 0.5


def test_design_optimiser_bad_option(paper):
    with pytest.raises(ValueError, match="over must be"):
        optimise_design(paper, over="cables")
