"""Video and snapshots of a simulation run: MuJoCo's off-screen renderer (OSMesa here, so
no display is needed) with a camera that follows the pelvis; frames are encoded to MP4 with
PyAV (FFmpeg's libraries), one PNG per landed step with Pillow. With the run's session, the robot is coloured as the
paper's users saw it (stride.viz.colour): each joint's child link from white through blue as
its latest JointTorque ratio grows, red beyond strength; each load declared to the board as
a translucent cube sized by its mass; each declared external force as an arrow sized by its
magnitude."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from ..viz.colour import load_edge, torque_colour
from ..viz.log import Payload
from .world import SimWorld

FORCE_ARROW_PER_WEIGHT = 3.0   # force arrow: 0.3 standing heights plus this many per body weight


class Recorder:
    def __init__(self, world: SimWorld, video: Path | None = None, snapshots: Path | None = None,
                 size: tuple[int, int] = (640, 480), fps: int = 25, control_rate: float = 200.0,
                 session=None):
        self.world = world
        self.session = session
        m = world.model
        # per joint: the geoms of the body it moves (its child link)
        self.joint_geoms = []
        for j in world.robot.joints:
            bid = m.jnt_bodyid[m.joint(j.name).id]
            self.joint_geoms.append(np.flatnonzero(m.geom_bodyid == bid))
        self.base_rgba = m.geom_rgba.copy()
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
        if self.session is not None:
            self._colour_joints()
        self.renderer.update_scene(d, self.cam)
        if self.session is not None:
            self._draw_payload()
        return self.renderer.render()

    def _colour_joints(self) -> None:
        latest = self.session.client.latest
        rgba = self.world.model.geom_rgba
        for j, geoms in enumerate(self.joint_geoms):
            msg = latest.get(("JointTorque", j))
            if msg is None or len(geoms) == 0:
                continue
            rgba[geoms, :3] = torque_colour(float(msg["ratio"]))

    def payload(self) -> Payload:
        p = Payload()
        for t, name, s in self.session.sent:
            p.apply({"t": t, "msg": name, **s})
        return p

    def _add(self, kind, size, pos, mat, rgba):
        scn = self.renderer.scene
        if scn.ngeom >= scn.maxgeom:
            return None
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float),
                            np.asarray(mat, float).reshape(9), np.asarray(rgba, np.float32))
        scn.ngeom += 1
        return g

    def _draw_payload(self) -> None:
        w, d = self.world, self.world.data
        bodies = w.robot.bodies
        p = self.payload()
        for load in p.loads.values():
            bid = w.model.body(bodies[load["link"]].name).id
            R = d.xmat[bid].reshape(3, 3)
            pos = d.xpos[bid] + R @ np.asarray(load["offset"])
            e = load_edge(load["mass"])
            self._add(mujoco.mjtGeom.mjGEOM_BOX, [e / 2] * 3, pos, R, [0.9, 0.5, 0.1, 0.45])
        weight = 9.81 * w.robot.total_mass
        h = max(0.15, w.standing_height or 0.3)
        for force in p.forces.values():
            bid = w.model.body(bodies[force["link"]].name).id
            R = d.xmat[bid].reshape(3, 3)
            a = d.xpos[bid] + R @ np.asarray(force["point"])
            f = np.asarray(force["force"], float)
            n = float(np.linalg.norm(f))
            if n < 1e-9:
                continue
            b = a + f / n * h * (0.3 + FORCE_ARROW_PER_WEIGHT * n / weight)
            g = self._add(mujoco.mjtGeom.mjGEOM_ARROW, [0.01, 0.01, 0.01], a, np.eye(3), [0.85, 0.1, 0.6, 1])
            if g is not None:
                mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.008, a, b)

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
