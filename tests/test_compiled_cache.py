"""numba's on-disk cache never runs a kernel stale after an in-place change of a module it
calls into (``envs/parts.py`` calls ``model/kernels.py``'s winch map)."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# TF of one mixed configuration by envs/parts.py's compiled _tf_at (cached on disk), which
# calls kernels.winch_map_of and inlines kernels.winch_at
PROBE = """
import numpy as np, cable_envs
from cable_envs.envs import parts
s = cable_envs.load_scenario("mixed")
m = s.num_cables
q, pose = s.q_mid, np.array([0.05, -0.02, 0.1])
print(repr(parts._tf_at(pose, q, s.winch_map, s.attachments, s.inverse_length_scale,
                        np.empty((3, m)), np.empty(m), np.empty(m), np.empty(m))))
"""


def _tf(copy: Path) -> float:
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=copy, capture_output=True, text=True,
                         env={"PYTHONPATH": str(copy), "PATH": "/usr/bin:/bin"}, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return float(out.stdout.strip().splitlines()[-1])


def test_a_kernel_changed_in_another_module_is_recompiled_not_loaded_stale(tmp_path):
    copy = tmp_path / "project"
    for pkg in ("cable_envs", "agents"):
        shutil.copytree(ROOT / pkg, copy / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    before = _tf(copy)
    assert before == _tf(copy)  # the second run loads the cache: same number
    kernels = copy / "cable_envs" / "model" / "kernels.py"
    src = kernels.read_text()
    # move every winch 5 cm in x, in kernels.py alone (parts.py, the cached caller, unchanged)
    old = "    wx, wy = origin[j, 0], origin[j, 1]\n    for c in range(ncol[j]):"
    assert old in src
    kernels.write_text(src.replace(old, "    wx, wy = origin[j, 0] + 0.05, origin[j, 1]\n"
                                        "    for c in range(ncol[j]):"))
    after = _tf(copy)
    assert after != before
    # and it is the value a fresh compile gives: no cache left to load
    for cache in copy.rglob("__pycache__"):
        shutil.rmtree(cache)
    assert _tf(copy) == after
