"""Matplotlib renderer shared by the environments (arena, rails, cables, payload, path)."""

from __future__ import annotations

import numpy as np

from ..plotting import draw_configuration, draw_spatial_configuration


class Renderer:
    """Draws one configuration with the path ahead; ``rgb_array`` or an on-screen window."""

    def __init__(self, scenario, render_mode: str, size_px: int = 480) -> None:
        if render_mode == "rgb_array":
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(size_px / 100, size_px / 100), dpi=100)
            FigureCanvasAgg(self.fig)
        else:
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=(size_px / 100, size_px / 100), dpi=100)
        self.spatial = scenario.pose_dim == 6
        if self.spatial:  # a top and a side view, side by side
            self.fig.set_size_inches(2 * size_px / 100, size_px / 100)
            self.axes = (self.fig.add_subplot(121), self.fig.add_subplot(122))
            self.ax = self.axes[0]
        else:
            self.ax = self.fig.add_subplot(111)
        self.scenario, self.mode = scenario, render_mode

    def draw(self, pose, l1, path, step: int, tf: float):
        if self.spatial:
            for ax in self.axes:
                ax.clear()
            for ax, (i, j) in zip(self.axes, ((0, 1), (0, 2))):
                ax.plot(path[:, i], path[:, j], color="tab:blue", lw=1, alpha=0.6)
            draw_spatial_configuration(self.axes, self.scenario, pose, l1, title=f"step {step}")
            return self._show()
        self.ax.clear()
        self.ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=1, alpha=0.6)
        draw_configuration(self.ax, self.scenario, pose, l1, show_tf=False)
        label = f"TF = {tf:.3f}" if tf > 0 else "TF = -1 (no wrench closure)"
        self.ax.set_title(f"step {step}: {label}", fontsize=9)
        return self._show()

    def _show(self):
        self.fig.canvas.draw()
        if self.mode == "rgb_array":
            buf = np.asarray(self.fig.canvas.buffer_rgba())
            return np.ascontiguousarray(buf[..., :3])
        import matplotlib.pyplot as plt

        plt.pause(0.001)
        return None

    def draw_env(self, core, i: int = 0):
        """Draw environment ``i`` of a :class:`~cable_envs.envs.core.TransportCore`."""
        k = int(core.k[i])
        path = core.traj[i, k: core.t_len[i]]
        return self.draw(path[0], core.q[i], path, k, float(core.tf[i]))

    def close(self) -> None:
        if self.mode != "rgb_array":
            import matplotlib.pyplot as plt

            plt.close(self.fig)
