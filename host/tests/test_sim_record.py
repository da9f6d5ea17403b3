"""`stride sim --record/--snapshot`: an MP4 rendered off-screen (OSMesa) and a PNG per
landed step, showing the robot (checked by content: frames decode, the robot's light grey
stands out against the dark floor in the middle of the picture)."""

from __future__ import annotations

import json
import subprocess
import sys

import av
import numpy as np
from PIL import Image


def test_record_and_snapshots(tmp_path, ref_robot):
    L, w = ref_robot.gait["step_length"], ref_robot.gait["step_width"] / 2
    script = tmp_path / "two_steps.txt"
    script.write_text("\n".join(["torque on", "stand", "wait-idle 10", f"step {L} {w} 0 --foot left",
                                 f"step {2 * L} {-w} 0 --foot right", "wait-idle 10"]))
    video, snaps = tmp_path / "run.mp4", tmp_path / "snaps"
    res = subprocess.run([sys.executable, "-m", "stride", "sim", "--script", str(script), "--json", "--record", str(video),
                          "--snapshot", str(snaps), "--record-size", "160x120"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert not summary["fell"] and summary["steps_landed"] >= 2
    with av.open(str(video)) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) >= int(summary["sim_seconds"] * 25) - 2
    assert frames[-1].shape == (120, 160, 3)
    pngs = sorted(snaps.glob("step-*.png"))
    assert len(pngs) == summary["steps_landed"]
    img = np.asarray(Image.open(pngs[-1]).convert("RGB")).astype(int)

    def grey(a):   # the robot's neutral grey, unlike the blue-grey floor and the black sky
        return ((a.max(axis=2) - a.min(axis=2) < 10) & (a.min(axis=2) > 50)).mean()

    robot, border = grey(img[20:100, 50:110]), grey(img[:, :15])
    assert robot > 0.1 and robot > 5 * border, (robot, border)
