"""Video and snapshots of a simulation run: MuJoCo's off-screen renderer (OSMesa here, so
no display is needed) with a camera that follows the pelvis; frames are encoded to MP4 with
PyAV (FFmpeg's libraries), one PNG per landed step with Pillow."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from .world import SimWorld


class Recorder:
    def __init__(self, world: SimWorld, video: Path | None = None, snapshots: Path | None = None,
                 size: tuple[int, int] = (640, 480), fps: int = 25, control_rate: float = 200.0):
        self.world = world
        self.width, self.height = size
        self.renderer = mujoco.Renderer(world.model, self.height, self.width)
        self.cam = mujoco.MjvCamera()
        self.cam.distance = 6.0 * max(0.15, world.standing_height or 0.3)
        self.cam.azimuth, self.cam.elevation = 135.0, -18.0
        self.every = max(1, int(round(control_rate / fps)))
        self.ticks = 0
        self.frames = 0
        self.snapshots = snapshots
        self._landings = 0
        self.container = self.stream = None
        if video is not None:
            import av

            video.parent.mkdir(parents=True, exist_ok=True)
            self.container = av.open(str(video), "w")
            self.stream = self.container.add_stream("mpeg4", rate=fps)
            self.stream.width, self.stream.height = self.width, self.height
            self.stream.pix_fmt = "yuv420p"
            self.stream.bit_rate = 2_000_000
        if snapshots is not None:
            snapshots.mkdir(parents=True, exist_ok=True)

    def render(self) -> np.ndarray:
        d = self.world.data
        self.cam.lookat[:] = [d.xpos[self.world.root_body][0], d.xpos[self.world.root_body][1],
                              0.9 * max(0.15, self.world.standing_height or 0.3)]
        self.renderer.update_scene(d, self.cam)
        return self.renderer.render()

    def __call__(self, runner) -> None:
        """Per control tick (SimRunner.on_tick)."""
        self.ticks += 1
        if self.container is not None and self.ticks % self.every == 0:
            import av

            frame = av.VideoFrame.from_ndarray(self.render(), format="rgb24")
            for packet in self.stream.encode(frame):
                self.container.mux(packet)
            self.frames += 1
        landings = runner.referee.landings
        if self.snapshots is not None and len(landings) > self._landings:
            from PIL import Image

            self._landings = len(landings)
            Image.fromarray(self.render()).save(self.snapshots / f"step-{self._landings:03d}.png")

    def close(self) -> None:
        if self.container is not None:
            for packet in self.stream.encode():
                self.container.mux(packet)
            self.container.close()
            self.container = None
        self.renderer.close()   # explicitly, or OSMesa complains at exit
