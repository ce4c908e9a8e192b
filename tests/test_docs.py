"""Every Python example in the README and in docs/ runs, with its printed output checked.

Each ```python block is a doctest; the blocks of one file run in order and share their
names, as a reader following the page would. A block whose first line is
``>>> # needs: <module> ...`` runs only where those modules import (the RLlib example runs
in CI's RLlib environment, the others in the main one).
"""

import doctest
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def _importable(name: str) -> bool:
    try:
        importlib.import_module(name)
    except ImportError:
        return False
    return True


@pytest.mark.parametrize("path", FILES, ids=[f.name for f in FILES])
def test_python_examples_run_and_print_what_they_say(path, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # an example that writes files writes them here
    text = path.read_text()
    globs: dict = {}
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    for m in BLOCK.finditer(text):
        line = text[: m.start()].count("\n") + 2
        code = m.group(1)
        assert ">>>" in code, f"{path.name}:{line}: a Python example must be a doctest (>>>)"
        needs = re.match(r">>> # needs: (.*)", code)
        if needs and not all(_importable(n) for n in needs.group(1).split()):
            continue
        test = doctest.DocTestParser().get_doctest(code, globs, f"{path.name}:{line}",
                                                   str(path), line - 1)
        runner.run(test, clear_globs=False)
        globs = test.globs  # the next block goes on from here
    assert runner.failures == 0, f"{path.name}: {runner.failures} example(s) failed (see above)"


def test_the_readme_is_short():
    assert len((ROOT / "README.md").read_text()) <= 10_000


def test_the_env_docstrings_match_the_envs():
    """The general Gymnasium env's Arguments table names every option (the gantry-only
    env refers to it); gantry_v0's property table gives the shapes the env has."""
    from dataclasses import fields

    from cable_envs.envs.config import EnvConfig
    from cable_envs.envs.gantry import GantryTransportEnv
    from cable_envs.envs.transport import CableTransportEnv
    from cable_envs.multi import gantry_v0

    assert "CableTransportEnv" in GantryTransportEnv.__doc__
    doc = CableTransportEnv.__doc__
    for section in ("Description", "Action Space", "Observation Space", "Rewards",
                    "Starting State", "Episode End", "Arguments", "Version History"):
        assert f"## {section}" in doc
    args = doc[doc.index("## Arguments"):doc.index("## Info")]
    for f in fields(EnvConfig):
        if f.init and f.name != "who":  # who: the env's name, set by the env itself
            assert f"``{f.name}``" in args, f.name
    table = gantry_v0.__doc__
    local, glob = gantry_v0.parallel_env(), gantry_v0.parallel_env(obs_mode="global")
    a = local.possible_agents[0]
    assert f"``{local.observation_space(a).shape}`` local" in table
    assert f"``{glob.observation_space(a).shape}`` global" in table
    local.reset(seed=0)
    assert f"State Shape           ``{local.state().shape}``" in table
    assert f"``agents = {local.possible_agents}``" in table
