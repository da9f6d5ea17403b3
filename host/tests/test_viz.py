"""The displays (stride.viz, `stride plot`, `stride dashboard`, the rendered robot's
colouring), checked by content: red pixels where the log has a violation and none where it
has not, footprint marks at the pixels the log's coordinates map to, ZMP and step matching
from known wrenches, the dashboard's drawn state from known telemetry, and one real short
simulation run through log, plot, dashboard replay and the coloured renderer."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image
from rich.console import Console

from stride.viz import plots
from stride.viz.colour import RED, torque_colour
from stride.viz.dashboard import LiveState, RobotView, centred_bar, render, torque_bar
from stride.viz.log import LogError, read_log, steps, zmp_track


def write_log(path, rows):
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def torque_rows(joint, dyn, pos=2.0, neg=2.0, t0=0.0):
    out = []
    for k, d in enumerate(dyn):
        t = t0 + 0.1 * k
        out.append({"t": t, "msg": "JointTorque", "joint": joint, "dynamic_torque": d, "static_torque": 0.5 * d,
                    "ratio": abs(d) / pos})
        out.append({"t": t, "msg": "JointStrength", "joint": joint, "positive": pos, "negative": neg})
    return out


def red_share(img: np.ndarray, bbox) -> float:
    """Share of pixels of the figure's RED inside a display-space bbox (y up)."""
    h = img.shape[0]
    x0, x1 = int(bbox.x0) + 2, int(bbox.x1) - 2
    y0, y1 = h - int(bbox.y1) + 2, h - int(bbox.y0) - 2
    sub = img[y0:y1, x0:x1, :3].astype(int)
    target = np.array([round(255 * c) for c in RED])
    return float((np.abs(sub - target).max(axis=2) < 30).mean())


def png(fig, path) -> np.ndarray:
    plots.save(fig, path)
    return np.asarray(Image.open(path).convert("RGB"))


@pytest.fixture(scope="module")
def info(ref_robot):
    return plots.RobotInfo.from_robot(ref_robot)


def test_violation_makes_red_pixels_in_its_joint_panel_only(tmp_path, info, ref_robot):
    knee, hip = ref_robot.legs["left"][3], ref_robot.legs["left"][2]
    calm = [0.2, 0.5, -0.3, 0.4, 0.1, 0.0]
    rows = torque_rows(hip, calm) + torque_rows(knee, [0.2, 1.0, 3.5, 3.8, 1.0, 0.2])
    rows.append({"t": 0.3, "msg": "StrengthViolation", "joint": knee, "step": 1, "excess": 1.5, "count": 2})
    log = read_log(write_log(tmp_path / "v.jsonl", rows))
    fig = plots.torque(log, info)
    img = png(fig, tmp_path / "torque.png")
    r = fig.canvas.get_renderer()
    knee_red = red_share(img, fig.axes_by_joint[knee].get_window_extent(r))
    hip_red = red_share(img, fig.axes_by_joint[hip].get_window_extent(r))
    assert knee_red > 0.01, knee_red
    assert hip_red == 0.0, hip_red
    # the same log without the violation: no red anywhere in the knee's panel
    ok = read_log(write_log(tmp_path / "ok.jsonl", torque_rows(hip, calm) + torque_rows(knee, calm)))
    fig = plots.torque(ok, info)
    img = png(fig, tmp_path / "torque-ok.png")
    assert red_share(img, fig.axes_by_joint[knee].get_window_extent(fig.canvas.get_renderer())) == 0.0


def footprint_log(tmp_path):
    rows = [
        {"t": 0.1, "msg": "Footprint", "dir": "host", "seq": 7, "foot": 0, "frame": 0, "x": 0.06, "y": 0.04, "heading": 0.0},
        {"t": 0.1, "msg": "Footprint", "dir": "host", "seq": 8, "foot": 1, "frame": 1, "x": 0.06, "y": -0.08, "heading": 0.0},
        {"t": 0.5, "msg": "StrengthViolation", "joint": 9, "step": 1, "excess": 0.1, "count": 1},
        {"t": 0.8, "msg": "FootprintDone", "seq": 7, "foot": 0, "outcome": 0, "x": 0.05, "y": 0.035, "heading": 0.0},
        {"t": 0.8, "msg": "StrengthViolation", "joint": 4, "step": 2, "excess": 0.1, "count": 1},
        {"t": 0.85, "msg": "SimLanding", "side": 0, "x": 0.052, "y": 0.05, "yaw": 0.0},
        {"t": 1.6, "msg": "FootprintDone", "seq": 8, "foot": 1, "outcome": 0, "x": 0.12, "y": -0.045, "heading": 0.1},
        {"t": 1.65, "msg": "SimLanding", "side": 1, "x": 0.135, "y": -0.06, "yaw": 0.1},
    ]
    return read_log(write_log(tmp_path / "fp.jsonl", rows))


def test_steps_match_requests_landings_and_violations(tmp_path):
    st = steps(footprint_log(tmp_path))
    assert [s.seq for s in st] == [7, 8]
    assert st[0].requested == (0.06, 0.04, 0.0)
    # frame 1: relative to the previous step's reached pose (0.05, 0.035)
    assert st[1].requested == pytest.approx((0.11, -0.045, 0.0))
    assert st[0].measured == (0.052, 0.05, 0.0) and st[1].measured == (0.135, -0.06, 0.1)
    # a violation sent in the tick of a FootprintDone but after it belongs to the next step
    assert st[0].violations == [9] and st[1].violations == [4]


def test_footprint_marks_are_where_the_log_says(tmp_path, info):
    log = footprint_log(tmp_path)
    fig = plots.footprints(log, info)
    img = png(fig, tmp_path / "fp.png").astype(int)
    ax = fig.axes[1]
    h = img.shape[0]

    def colour_at(x, y):
        px, py = ax.transData.transform((x, y))
        return img[int(round(h - py)), int(round(px))]

    def near(c, rgb, tol=40):
        return np.abs(c - np.array([round(255 * v) for v in rgb])).max() < tol
    for s in steps(log):
        assert near(colour_at(*s.reached[:2]), plots.REACHED), s
        assert near(colour_at(*s.measured[:2]), plots.MEASURED), s
    # nothing drawn half-way between the two landed marks, outside both soles
    assert not near(colour_at(0.2, 0.15), plots.REACHED) and not near(colour_at(0.2, 0.15), plots.MEASURED)


def test_zmp_from_balance_and_reaction(tmp_path, info):
    # single support on the left foot at (0, w/2): B = (bx, by) shifts the ZMP by (-by, bx) / Fz
    w = info.stance_width
    rows = [{"t": 1.0, "msg": "Balance", "leg": 0, "support": 1, "bx": 0.2, "by": -0.3, "bz": 0.0},
            {"t": 1.0, "msg": "Reaction", "leg": 0, "fx": 0.0, "fy": 0.0, "fz": 20.0},
            {"t": 1.0, "msg": "Balance", "leg": 1, "support": 0, "bx": 0.0, "by": 0.0, "bz": 0.0},
            {"t": 1.0, "msg": "Reaction", "leg": 1, "fx": 0.0, "fy": 0.0, "fz": 0.0},
            {"t": 2.0, "msg": "Balance", "leg": 0, "support": 1, "bx": 2.0, "by": 0.0, "bz": 0.0},
            {"t": 2.0, "msg": "Reaction", "leg": 0, "fx": 0.0, "fy": 0.0, "fz": 20.0}]
    track = zmp_track(read_log(write_log(tmp_path / "z.jsonl", rows)), info.sole, w)
    assert len(track) == 2
    assert track[0].zmp == pytest.approx([0.3 / 20, w / 2 + 0.2 / 20])
    assert track[0].inside
    assert track[1].zmp == pytest.approx([0.0, w / 2 + 0.1]) and not track[1].inside   # 10 cm out, beyond the sole
    assert len(track[0].polygon) == 4


def test_bad_log_lines_are_named(tmp_path):
    p = tmp_path / "bad.jsonl"
    p.write_text('{"t": 0, "msg": "Heartbeat"}\nnot json\n')
    with pytest.raises(LogError, match="bad.jsonl:2: not a JSON object"):
        read_log(p)
    p.write_text('{"msg": "Heartbeat"}\n')
    with pytest.raises(LogError, match='needs "t" and "msg"'):
        read_log(p)
    res = subprocess.run([sys.executable, "-m", "stride", "plot", str(p), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "bad.jsonl:1" in res.stderr and not (tmp_path / "out").exists()


def test_torque_bar_red_beyond_strength_only():
    def reds(t):
        return sum(1 for span in t.spans for _ in range(span.start, span.end) if "#db1414" in str(span.style))
    over = torque_bar(3.0, 1.0, 2.0, -2.0, 4.0, 41)          # 1 N.m of 4 beyond: 5 of 20 half-cells
    assert 4 <= reds(over) <= 6, over.plain
    assert reds(torque_bar(1.5, 1.0, 2.0, -2.0, 4.0, 41)) == 0
    assert reds(torque_bar(-3.0, 1.0, 2.0, -2.0, 4.0, 41)) >= 4   # extension side too
    # friction limit: fx beyond mu*fz is red, with the limit marked
    f = centred_bar(5.0, 10.0, 41, marks=(-3.0, 3.0), limit=3.0)
    assert reds(f) >= 3 and f.plain.count("┃") == 2
    assert torque_colour(0.0) == (1.0, 1.0, 1.0) and torque_colour(1.5) == RED
    assert torque_colour(0.5)[2] == 1.0 and torque_colour(0.5)[0] < 0.6


def test_dashboard_draws_known_telemetry(ref_robot, ref_core):
    knee = ref_robot.legs["right"][3]
    st = LiveState()
    other = ref_robot.joint_names[ref_robot.legs["left"][3]]
    # the left knee's violation is 2 s old: no longer shown
    rows = [{"t": 3.0, "msg": "StrengthViolation", "joint": ref_robot.legs["left"][3], "step": 1, "excess": 0.2,
             "count": 1},
            {"t": 5.0, "msg": "Heartbeat", "state": 3, "host_ok": 1, "torque_on": 1, "protocol": 1, "errors": 16,
             "queue_depth": 2, "step_count": 7, "worst_ratio": 1.3},
            {"t": 5.0, "msg": "Balance", "leg": 0, "support": 1, "bx": 0.123, "by": -0.045, "bz": 0.006},
            {"t": 5.0, "msg": "Reaction", "leg": 0, "fx": 1.5, "fy": -0.25, "fz": 30.0},
            {"t": 5.0, "msg": "JointTorque", "joint": knee, "dynamic_torque": -4.2, "static_torque": -2.0, "ratio": 1.4},
            {"t": 5.0, "msg": "JointStrength", "joint": knee, "positive": 3.0, "negative": 3.0},
            {"t": 5.0, "msg": "StrengthViolation", "joint": knee, "step": 8, "excess": 1.2, "count": 3},
            {"t": 5.0, "msg": "FootprintDone", "seq": 3, "foot": 1, "outcome": 0, "x": 0.1, "y": -0.035, "heading": 0.0},
            {"t": 5.0, "msg": "Load", "dir": "host", "seq": 4, "slot": 0, "attach": 1, "link": ref_robot.torso_body,
             "mass": 0.5},
            {"t": 5.0, "msg": "ForcePoint", "dir": "host", "seq": 5, "slot": 1, "link": ref_robot.torso_body,
             "px": 0.0, "py": 0.0, "pz": 0.0},
            {"t": 5.0, "msg": "Force", "dir": "host", "seq": 6, "slot": 1, "set": 1, "fx": 0.0, "fy": 2.0, "fz": 0.0}]
    for r in rows:
        st.on_row(r)
    snap = st.snapshot()
    assert snap["loads"][0]["mass"] == 0.5 and snap["feet"][1] == (0.1, -0.035, 0.0)
    con = Console(file=io.StringIO(), width=160, record=True, color_system="truecolor")
    con.print(render(snap, ref_robot, RobotView(ref_robot, ref_core)))
    text = con.export_text(clear=False)
    assert "state walking" in text and "steps 7" in text and "strength" in text.split("errors:")[1].split("\n")[0]
    assert "bx  +0.123" in text and "fx   +1.50" in text and "-4.20" in text
    assert "R" in text.split("footprints")[1]    # the landed right footprint
    assert "■" in text                          # the declared load
    # the force to the robot's left: along the line of sight from the right, to the right seen from ahead
    fig = RobotView(ref_robot, ref_core).views(snap).plain.splitlines()
    side = "\n".join(line[:30] for line in fig)
    front = "\n".join(line[32:] for line in fig)
    assert "⊙" in side and ">" not in side and "─>" in front
    # the knee's name is drawn red (violation), the joint dot in red too
    html = con.export_html(inline_styles=True)
    name = ref_robot.joint_names[knee][:14]
    assert re.search(f"#db1414[^>]*>{name} *<", html), "the violating joint's name is not red"
    assert other in text and not re.search(f"#db1414[^>]*>{other} *<", html)
    assert html.count("#db1414") >= 3


def test_real_sim_run_log_plot_replay_and_colours(tmp_path, ref_robot, ref_core):
    """One short real simulation: the firmware walks two steps with a load and a force;
    its log feeds the plots and the dashboard replay, and the renderer colours the links."""
    from stride.sim.record import Recorder
    from stride.sim.session import Session

    L, w = ref_robot.gait["step_length"], ref_robot.gait["step_width"] / 2
    torso = ref_robot.torso_body
    lines = ["torque on", "stand", "wait-idle 10", f"load 0 {torso} 0.3 --offset 0.08 0 0.05",
             f"force 1 {torso} 0 0.5 0", f"step {L} {w} 0 --foot left", f"step {2 * L} {-w} 0 --foot right",
             "wait-idle 10"]
    with Session(ref_robot, lines, name="viz") as sess:
        sess.run()
        rec = Recorder(sess.world, None, None, (160, 120), session=sess)
        try:
            img = rec.render()
            scene_geoms = rec.renderer.scene.ngeom
            payload = rec.payload()
            base = rec.base_rgba
            rgba = sess.world.model.geom_rgba.copy()
            ratios = {j: float(sess.client.latest[("JointTorque", j)]["ratio"]) for j in range(len(ref_robot.joints))
                      if ("JointTorque", j) in sess.client.latest}
            geoms = rec.joint_geoms
        finally:
            rec.close()
        path = tmp_path / "run.jsonl"
        sess.write_log(path)
        # the dashboard's figure (firmware FK, base on the stance footprint) where MuJoCo has the robot
        live = LiveState()
        for r in sess.log_rows():
            live.on_row(r)
        P, _, _ = RobotView(ref_robot, ref_core).pose(live.snapshot())
        world = sess.world
        foot = ref_robot.bodies.index(ref_robot.joints[ref_robot.legs["left"][5]].body)
        for b in (0, foot):
            truth = world.data.xpos[world.model.body(ref_robot.bodies[b].name).id]
            assert np.linalg.norm(P[b] - truth) < 0.02, (ref_robot.bodies[b].name, P[b], truth)
    assert img.shape == (120, 160, 3)
    assert payload.loads[0]["mass"] == pytest.approx(0.3) and payload.forces[1]["force"][1] == pytest.approx(0.5)
    assert scene_geoms > 0
    j = max(ratios, key=ratios.get)
    assert ratios[j] > 0.05
    assert np.allclose(rgba[geoms[j], :3], torque_colour(ratios[j]), atol=1e-6)
    assert not np.allclose(rgba[geoms[j], :3], base[geoms[j], :3])
    log = read_log(path)
    st = steps(log)
    assert len(st) == 2 and all(s.requested is not None and s.measured is not None for s in st)
    assert st[0].requested == pytest.approx((L, w, 0.0), abs=1e-3)
    out = tmp_path / "plots"
    res = subprocess.run([sys.executable, "-m", "stride", "plot", str(path), str(path), "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    for name in ("footprints", "balance", "zmp", "torque", "robot"):
        assert (out / f"0-run-{name}.png").stat().st_size > 10_000
    assert (out / "loads.png").exists()
    # the firmware sends Comfort at each step end: figure 7 from a real run
    comfort = log.of("Comfort")
    assert len(comfort) == 2 and (out / "comfort.png").exists()
    fig = plots.comfort([log])
    assert list(fig.axes[0].lines[0].get_ydata()) == [r["step_length"] for r in comfort]
    res = subprocess.run([sys.executable, "-m", "stride", "dashboard", "--replay", str(path), "--once", "--width", "150"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "state standing" in res.stdout and "■" in res.stdout


def test_comfort_figure_plots_the_comfort_rows(tmp_path):
    rows = [{"t": 1.0 + k, "msg": "Comfort", "step": k + 1, "violations": v, "step_length": sl, "foot_angle": 0.1,
             "lateral_width": 0.07, "pelvis_height": ph}
            for k, (v, sl, ph) in enumerate([(5, 0.05, 0.28), (3, 0.045, 0.285), (0, 0.04, 0.29)])]
    rows.append({"t": 0.5, "msg": "Load", "dir": "host", "seq": 1, "slot": 0, "attach": 1, "link": 15, "mass": 1.2})
    fig = plots.comfort([read_log(write_log(tmp_path / "c.jsonl", rows))])
    ax_len, _, ax_w, ax_pel, ax_v = fig.axes
    assert list(ax_w.lines[0].get_ydata()) == [0.07, 0.07, 0.07]
    assert list(ax_len.lines[0].get_ydata()) == [0.05, 0.045, 0.04]
    assert list(ax_pel.lines[0].get_ydata()) == [0.28, 0.285, 0.29]
    assert "load 1.20 kg" in ax_len.get_legend().get_texts()[0].get_text()
    assert plots.comfort([read_log(write_log(tmp_path / "n.jsonl", rows[-1:]))]) is None


@pytest.mark.timeout(120)
def test_dashboard_live_against_the_firmware(ref_robot, ref_core):
    """`stride sim --realtime` (the firmware on its clock against MuJoCo): the dashboard's
    state follows the link while it redraws from another thread."""
    import threading

    from stride.link import catalogue as cat
    from stride.link.client import LinkClient
    from stride.viz.dashboard import Dashboard

    proc = subprocess.Popen([sys.executable, "-m", "stride", "sim", "--realtime"], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("LINK "), line
        client = LinkClient.open(line.split()[1])
        try:
            st = LiveState()
            client.subscribe(st)
            dash = Dashboard(st, ref_robot, RobotView(ref_robot, ref_core), hz=10)
            con = Console(file=io.StringIO(), width=150)
            stop = threading.Event()
            th = threading.Thread(target=dash.run, args=(con, stop.is_set), daemon=True)
            th.start()
            try:
                end = time.monotonic() + 10
                while cat.state_name(int(client.wait_heartbeat(5.0)["state"])) == "booting" and time.monotonic() < end:
                    time.sleep(0.05)
                client.torque(True)
                client.posture(True)
                end = time.monotonic() + 20
                while time.monotonic() < end and (st.snapshot()["heartbeat"] or {}).get("state") != 2:
                    time.sleep(0.1)
            finally:
                stop.set()
                th.join(5)
            snap = st.snapshot()
        finally:
            client.close()
        # the console's `dashboard` view on the same link (the firmware takes the next TCP
        # client): it draws the load this console declared, which the board does not echo
        torso = ref_robot.torso_body
        res = subprocess.run([sys.executable, "-m", "stride", "console", "--link", line.split()[1]], text=True,
                             input=f"load 0 {torso} 0.4 --offset 0.08 0 0.05\ndashboard 1\n", capture_output=True,
                             timeout=60)
        assert res.returncode == 0, res.stderr
        # (the state may have become a fault: host lost while the console started)
        assert "state " in res.stdout and "■" in res.stdout and "left leg" in res.stdout
    finally:
        proc.terminate()
        proc.wait(10)
    assert snap["heartbeat"]["state"] == 2 and snap["heartbeat"]["torque_on"] == 1
    assert len(snap["balance"]) == 2 and len(snap["torque"]) == len(ref_robot.joints)
    assert dash.renders >= 2
    text = Console(file=io.StringIO(), width=150, record=True)
    text.print(dash.frame())
    assert "state standing" in text.export_text()


def test_displays_follow_the_model(variant, tmp_path):
    """Other robots of the class (no arms, no waist, other legs): joint names, legs and
    soles come from the model, nothing from the reference robot."""
    robot, core = variant
    n = len(robot.joints)
    knee = robot.legs["left"][3]
    rows = [r for j in range(n) for r in torque_rows(j, [0.1, 0.2])] + \
        [{"t": 0.1, "msg": "ServoStatus", "joint": j, "servo_id": j + 1, "hw_error": 0, "temperature": 40,
          "voltage": 12.0, "position": robot.joints[j].q_rest} for j in range(n)] + \
        [{"t": 0.1, "msg": "Reaction", "leg": 0, "fx": 0.0, "fy": 0.0, "fz": 10.0}]
    log = read_log(write_log(tmp_path / "v.jsonl", rows))
    fig = plots.torque(log, plots.RobotInfo.from_robot(robot))
    assert set(fig.axes_by_joint) == set(range(n))
    assert fig.axes_by_joint[knee].get_title() == robot.joints[knee].name
    st = LiveState()
    for r in rows:
        st.on_row(r)
    con = Console(file=io.StringIO(), width=160, record=True)
    con.print(render(st.snapshot(), robot, RobotView(robot, core)))
    text = con.export_text()
    assert all(j.name[:14] in text for j in robot.joints)
    # the stance sole (left: it carries the reaction) lies on the floor at the stance width
    P, _, fp = RobotView(robot, core).pose(st.snapshot())
    assert fp[1] == pytest.approx(robot.gait["step_width"] / 2)
    assert min(p[2] for p in P) > -0.02


def test_robot_figure_colours_joints_by_torque(tmp_path, ref_robot, ref_core):
    knee, hip = ref_robot.legs["left"][3], ref_robot.legs["left"][2]
    rows = [{"t": 0.1, "msg": "JointTorque", "joint": knee, "dynamic_torque": 4.0, "static_torque": 3.0, "ratio": 1.6},
            {"t": 0.1, "msg": "JointTorque", "joint": hip, "dynamic_torque": 0.5, "static_torque": 0.4, "ratio": 0.5},
            {"t": 0.2, "msg": "FootprintDone", "seq": 1, "foot": 0, "outcome": 0, "x": 0.05, "y": 0.035, "heading": 0.0},
            {"t": 0.2, "msg": "Load", "dir": "host", "seq": 2, "slot": 0, "attach": 1, "link": ref_robot.torso_body,
             "mass": 0.4}]
    fig = plots.robot(read_log(write_log(tmp_path / "r.jsonl", rows)), RobotView(ref_robot, ref_core))
    cols = fig.joint_colours[-1]
    assert cols[knee] == RED and cols[hip] == torque_colour(0.5)
    assert cols[ref_robot.legs["right"][3]] == (1.0, 1.0, 1.0)
    plots.save(fig, tmp_path / "robot.png")


def test_the_dashboard_bench_replays_frames_the_catalogue_decodes():
    """bench_viz's replayed telemetry is encoded with the link catalogue: a signal the DBC
    gains must reach it (ServoStatus.fault once broke `make bench` at its last module)."""
    from stride.benchmarks import bench_viz
    from stride.link import catalogue as cat

    frames = bench_viz._telemetry(21)
    names = [cat.decode(can_id, data).name for can_id, data in frames]
    assert names.count("ServoStatus") == 21 and "Heartbeat" in names
