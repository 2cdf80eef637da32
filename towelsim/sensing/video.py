"""Recording a try from a side camera: a GIF of the motion and a PNG strip of key frames."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np


class SideCamera:
    """Renders the scene from the side at a fixed rate of simulated time.

    Args:
        model, data: the scene.
        lookat: world point the camera looks at (the workspace centre).
        fps: frames per simulated second to keep.
        size: (width, height) of the frames.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        lookat,
        fps: float = 20.0,
        size: tuple[int, int] = (480, 360),
        distance: float = 1.3,
        azimuth: float = 35.0,
        elevation: float = -22.0,
    ):
        self.data = data
        self.renderer = mujoco.Renderer(model, size[1], size[0])
        self.camera = mujoco.MjvCamera()
        self.camera.lookat[:] = lookat
        self.camera.distance, self.camera.azimuth, self.camera.elevation = (
            distance,
            azimuth,
            elevation,
        )
        self.period = 1.0 / fps
        self.frames: list[np.ndarray] = []
        self.labels: list[str] = []
        self._next = -np.inf

    def __call__(self, label: str = "") -> None:
        """Keep a frame if one is due, or if the phase changed (called by the picker)."""
        changed = not self.labels or self.labels[-1] != label
        if self.data.time + 1e-9 < self._next and not changed:
            return
        self._next = self.data.time + self.period
        self.snap(label)

    def snap(self, label: str = "") -> None:
        """Keep a frame now."""
        self.renderer.update_scene(self.data, camera=self.camera)
        self.frames.append(self.renderer.render().copy())
        self.labels.append(label)

    def save_gif(self, path: Path, fps: float = 20.0) -> Path:
        import imageio.v3 as iio

        iio.imwrite(path, np.stack(self.frames), duration=1000.0 / fps, loop=0)
        return path

    def save_strip(self, path: Path, count: int = 6) -> Path:
        """A row of ``count`` evenly spaced frames (one per phase where labels allow)."""
        import imageio.v3 as iio

        picks = np.linspace(0, len(self.frames) - 1, count).round().astype(int)
        iio.imwrite(path, np.concatenate([self.frames[i] for i in picks], axis=1))
        return path

    def close(self) -> None:
        self.renderer.close()
