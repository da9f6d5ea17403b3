"""The MuJoCo simulation: the world built from a robot description, the servo backend that
lets the mock Dynamixel bus drive it, scenarios, and the lockstep runner."""

import os

# Off-screen rendering without a display (Debian's libosmesa6); set before mujoco is
# imported, which is when it picks its GL back end. A user's own MUJOCO_GL wins.
os.environ.setdefault("MUJOCO_GL", "osmesa")
