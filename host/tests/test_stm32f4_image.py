"""The STM32F4 image (build/stm32f4/stride_fw.elf, built by `make firmware`, a dependency of
`make build`): what it links (no double-precision soft-float helpers, no heap), its flash
and RAM use against the reference robot's budget (256 KiB flash, 64 KiB RAM), and that it
runs in QEMU: boots (a model from its flash slot too, which lies where the host writes it and
inside a 512 KiB part), walks the simulation in lockstep as the POSIX build does. The suite in
hil_tests/ runs every link command against it; these are the image's own properties."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from stride.qemu import MODE_STACK, MODEL_SLOT, image_path, qemu_binary

FLASH_BUDGET = 256 * 1024
RAM_BUDGET = 64 * 1024

pytestmark = pytest.mark.skipif(shutil.which("arm-none-eabi-nm") is None, reason="ARM toolchain not installed")


@pytest.fixture(scope="module")
def elf():
    path = image_path()
    if not path.exists():
        pytest.fail(f"{path} missing: run `make firmware` (or `make build`)")
    return path


def sections(elf) -> dict[str, int]:
    out = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], check=True, capture_output=True, text=True).stdout
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)\s+\d+", out, re.M)}


def test_image_links_no_double_soft_float_and_no_heap(elf):
    syms = subprocess.run(["arm-none-eabi-nm", str(elf)], check=True, capture_output=True, text=True).stdout.split()
    doubles = [s for s in syms if re.match(r"__aeabi_(d\w+|[fil]2d|ui2d|ul2d|f2[ui]?lz)$|__\w+df[23i]$", s)]
    assert doubles == []
    heap = [s for s in syms if re.match(r"(_?malloc|_?calloc|_?realloc|_?free|_sbrk(_r)?|_malloc_r|_free_r)$", s)]
    assert heap == []
    # and the image is hard float: FPU single-precision instructions are in it
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", "--section=.text", str(elf)], check=True, capture_output=True,
                         text=True).stdout
    assert re.search(r"\bvmul\.f32\b", dis) and not re.search(r"\bv\w+\.f64\b", dis)


def test_flash_and_ram_under_the_budget(elf):
    s = sections(elf)
    flash = s[".isr_vector"] + s[".text"] + s.get(".ARM.exidx", 0) + s[".data"]
    ram = s[".boot_block"] + s[".data"] + s[".bss"] + s[".stack"]
    print(f"\nSTM32F4 image: flash {flash} B of {FLASH_BUDGET} (text {s['.text']}, data {s['.data']}); "
          f"RAM {ram} B of {RAM_BUDGET} (data {s['.data']}, bss {s['.bss']}, stack {s['.stack']}, "
          f"boot block {s['.boot_block']}); CCM {s.get('.ccm', 0)} B")
    assert 0 < flash <= FLASH_BUDGET
    assert 0 < ram <= RAM_BUDGET
    assert s.get(".ccm", 0) <= 64 * 1024


def test_model_slot_is_where_the_host_writes_it_inside_512_kib(elf):
    """The slot the image reads (_model_slot) is the address stride.qemu loads a model to
    (and docs/hardware.md flashes), the start of a flash sector after the image's 256 KiB,
    inside the 512 KiB parts' flash (STM32F407VE), and big enough for the firmware's
    largest model (MODEL_SLOT_MAX + its length word)."""
    syms = subprocess.run(["arm-none-eabi-nm", str(elf)], check=True, capture_output=True, text=True).stdout
    m = re.search(r"^([0-9a-f]{8}) \w _model_slot$", syms, re.M)
    assert m, "_model_slot not in the image"
    slot = int(m.group(1), 16)
    assert slot == MODEL_SLOT
    assert slot == 0x08000000 + FLASH_BUDGET  # sector 6: 16, 16, 16, 16, 64, 128 KiB before it
    main_c = (Path(__file__).resolve().parents[2] / "firmware" / "ports" / "stm32f4" / "main.c").read_text()
    slot_max = int(re.search(r"#define MODEL_SLOT_MAX (\d+)u", main_c).group(1))
    assert slot + 4 + slot_max <= 0x08000000 + 512 * 1024
    s = sections(elf)
    assert 0x08000000 + s[".isr_vector"] + s[".text"] + s.get(".ARM.exidx", 0) + s[".data"] <= slot


@pytest.mark.skipif(qemu_binary() is None, reason="qemu-system-arm not installed")
@pytest.mark.timeout(120)
def test_a_stack_overflow_faults_in_the_guard_and_is_reported(elf):
    """The stack's lowest 32 bytes are an MPU region nothing may touch. The stack run down
    into it (test mode) is a MemManage fault, reported as every fault is (the console's
    CRASH line, and again after the reset), not a walk through .bss and the boot block
    below it (which would end, if at all, as a bus fault below SRAM)."""
    from stride.qemu import QemuBoard

    with QemuBoard(None, mode=MODE_STACK) as board:
        board.read_until("READY")
        crash = board.read_until("CRASH", timeout=10)
        again = board.read_until("LAST RESET", timeout=20)
    mem_manage = 2  # STRIDE_CRASH_MEM_MANAGE
    assert crash == f"CRASH cause={mem_manage}", crash
    assert again.startswith(f"LAST RESET crash cause={mem_manage} "), again


@pytest.mark.skipif(qemu_binary() is None, reason="qemu-system-arm not installed")
@pytest.mark.timeout(120)
def test_image_boots_a_model_from_the_slot_and_refuses_a_broken_one(elf, tmp_path):
    """A model written to the slot (as stride.qemu and docs/hardware.md write it) is the one
    the board runs: another robot's name and joint count on the console; a corrupt blob is
    refused with the reason and the built-in model runs instead."""
    from model_variants import make_variant

    from stride.model import load_robot
    from stride.model.compiler import pack
    from stride.qemu import QemuBoard

    variant = load_robot(make_variant(tmp_path / "armless", arms=False, name="armless_slot"))
    blob = pack(variant)
    with QemuBoard(None, model_blob=blob) as board:
        line = board.read_until("MODEL")
    assert line.split()[1:3] == ["armless_slot", "slot"], line
    assert f"joints={len(variant.joints)}" in line and len(variant.joints) < 21, line
    broken = bytearray(blob)
    broken[len(broken) // 2] ^= 0xFF
    with QemuBoard(None, model_blob=bytes(broken)) as board:
        refused = board.read_until("MODEL")
        line = board.read_until("MODEL")
    assert refused.startswith("MODEL slot invalid"), refused
    assert line.split()[2] == "built-in", line


@pytest.mark.skipif(qemu_binary() is None, reason="qemu-system-arm not installed")
@pytest.mark.timeout(300)
def test_image_walks_the_simulation_in_qemu_as_the_posix_build_does(elf, ref_robot, tmp_path):
    """Lockstep in QEMU: stand, four steps forward; the same steps land as with the POSIX
    build, within a millimetre (same C code; only the compilers' float rounding differs)."""
    from stride.sim.session import script_session

    script = tmp_path / "walk.txt"
    script.write_text("torque on\nstand\nwait-idle 6\nwalk-to 0.1 0 0\nwait-idle 10\n")
    results = {}
    stack = []
    for target in ("posix", "qemu"):
        sess = script_session(script, ref_robot, target=target)
        with sess:
            summary = sess.run()
            if target == "qemu":  # the board's stack high-water marks, from its console
                board = sess.runner.board
                board.drain()
                stack = [re.search(r"peak=(\d+) of=(\d+)", ln).groups() for ln in board.lines if ln.startswith("STACK ")]
        results[target] = summary
    q, p = results["qemu"], results["posix"]
    assert not q["fell"] and q["steps_landed"] >= 2
    # a foot that touches down twice within a few ticks (contact chatter on landing) counts
    # as an extra touchdown; the two builds' float rounding may make one of them chatter
    settled = {t: r["steps_landed"] - r["extra_touchdowns"] for t, r in results.items()}
    assert settled["qemu"] == settled["posix"] and q["steps_completed"] == p["steps_completed"], (q, p)
    assert q["footprint_error_m"] == pytest.approx(p["footprint_error_m"], abs=1e-3)
    # the walk (stand-up, the planner's steps and their checks, the dynamics) kept well inside
    # the 8 KiB stack: an overflow would run into .bss below it unseen
    assert stack, "no STACK line on the console"
    peak, size = max(int(a) for a, _ in stack), int(stack[0][1])
    print(f"\nSTM32F4 stack: peak {peak} B of {size} during the walk")
    assert size == 8192 - 32 and 0 < peak <= 0.75 * size  # above the 32-byte MPU guard


@pytest.mark.skipif(qemu_binary() is None, reason="qemu-system-arm not installed")
@pytest.mark.timeout(300)
def test_sim_compare_runs_the_image_when_asked(elf, monkeypatch, capsys):
    """`stride sim --target qemu --compare ...` walks each scenario with the image in QEMU (it
    used to run the POSIX build whatever --target said). The emulator is watched, not
    replaced: every scenario starts one board, and its summary names the target."""
    import json

    import stride.qemu
    from stride.cli import main

    started = []

    class Watched(stride.qemu.QemuBoard):
        def __init__(self, *a, **kw):
            started.append(kw.get("mode"))
            super().__init__(*a, **kw)

    monkeypatch.setattr(stride.qemu, "QemuBoard", Watched)
    assert main(["sim", "--target", "qemu", "--compare", "straight", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["target"] for r in rows] == ["qemu"] and started == [stride.qemu.MODE_LOCKSTEP]
    assert not rows[0]["fell"] and rows[0]["steps_completed"] == rows[0]["steps_requested"] == 12, rows


@pytest.mark.skipif(qemu_binary() is None, reason="qemu-system-arm not installed")
@pytest.mark.parametrize("argv", [["sim", "--target", "qemu", "--scenario", "straight"],
                                  ["sim", "--target", "qemu", "--compare", "straight,arc"], ["qemu"]])
def test_without_the_image_stride_says_so_in_one_line(argv, monkeypatch, tmp_path, capsys):
    """No image (or no emulator): a one-line error naming what is missing and exit status 2,
    not a traceback, for one scenario, a comparison and `stride qemu` alike."""
    from stride.cli import main

    missing = tmp_path / "none.elf"
    monkeypatch.setenv("STRIDE_IMAGE", str(missing))
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(missing) in err and "make firmware" in err, err


@pytest.mark.skipif(qemu_binary() is None, reason="qemu-system-arm not installed")
@pytest.mark.timeout(120)
def test_stride_qemu_runs_the_image_for_a_console(elf):
    """`stride qemu`: the image in real time with mock servos on its bus and its link announced
    for `stride console --link`; a host connects, the board answers and stands up, and Ctrl-C
    ends it cleanly."""
    import select
    import signal
    import sys
    import time

    from stride.link import catalogue as cat
    from stride.link.client import LinkClient

    proc = subprocess.Popen([sys.executable, "-m", "stride", "qemu", "--duration", "90"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        lines, end = [], time.monotonic() + 60
        while time.monotonic() < end and not (lines and lines[-1].startswith("LINK ")):
            if select.select([proc.stdout], [], [], 1.0)[0]:
                line = proc.stdout.readline()
                assert line, f"stride qemu ended: {proc.stderr.read()}"
                lines.append(line.strip())
        assert lines and lines[-1].startswith("LINK tcp:127.0.0.1:"), lines
        assert any(ln.startswith("MODEL ref_biped slot joints=21") for ln in lines), lines
        with LinkClient.open(lines[-1].split()[1], ack_timeout=5.0) as c:
            hb = c.wait_heartbeat(5.0)
            assert cat.state_name(int(hb["state"])) == "idle" and int(hb["errors"]) == 0, hb
            c.torque(True)
            c.posture(True)
            state, end = None, time.monotonic() + 30
            while state != "standing" and time.monotonic() < end:
                state = cat.state_name(int(c.wait_heartbeat(5.0)["state"]))
            assert state == "standing"
        proc.send_signal(signal.SIGINT)  # Ctrl-C: the emulator and the mock servos stop with it
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_bench_probe_only_in_the_bench_image(elf):
    """The per-stage probe (link-time wrappers) is in stride_fw_bench.elf alone, and neither
    image puts anything in CCM, which QEMU's netduinoplus2 does not map."""
    from stride.qemu import bench_image_path

    bench = bench_image_path()
    if not bench.exists():
        pytest.fail(f"{bench} missing: run `make firmware` (or `make build`)")

    def syms(path) -> set[str]:
        out = subprocess.run(["arm-none-eabi-nm", str(path)], check=True, capture_output=True, text=True).stdout
        return {line.split()[-1] for line in out.splitlines() if line.strip()}

    shipped, probed = syms(elf), syms(bench)
    assert "__wrap_stride_ctl_tick" in probed and "stride_probe" in probed
    assert not any(s.startswith("__wrap_") or s == "stride_probe" for s in shipped)
    assert sections(elf).get(".ccm", 0) == 0 and sections(bench).get(".ccm", 0) == 0


@pytest.mark.skipif(qemu_binary() is None, reason="qemu-system-arm not installed")
@pytest.mark.timeout(300)
def test_bench_image_reads_the_servos_at_the_feedback_rate_and_adds_up(elf):
    """The bench image in QEMU (-icount, the mock's cycle clock), 200 walking ticks twice: at
    the default feedback_rate (50 Hz) the cycle reads the servos one tick in four, plus the
    cycle before a landing (49 reply bytes a tick on average instead of 197), and the bus
    I/O falls with it; at 200 Hz every cycle reads. The figures bench_qemu prints add up:
    each tick's whole (app tick + bus I/O) averages to the stages' means, the controller's
    stages to the controller, and no more ticks are counted over the budget than walked.
    Instruction counts are printed by make bench, not asserted."""
    from stride.benchmarks import bench_qemu
    from stride.qemu import bench_image_path

    if not bench_image_path().exists():
        pytest.fail(f"{bench_image_path()} missing: run `make firmware` (or `make build`)")
    runs = {hz: bench_qemu.measure(walk_ticks=200, feedback_rate=hz)[0] for hz in (None, 200.0)}
    default, full = runs[None], runs[200.0]
    reply = full["busbytes"][0]
    assert reply == full["busbytes"][1] and reply > 100          # one whole fast reply a tick
    assert default["busbytes"][1] == reply                       # a tick that reads takes it all
    assert reply // 4 <= default["busbytes"][0] <= reply / 4 + 0.1 * reply, default  # (means are floored)
    assert default["bus"][0] < 0.6 * full["bus"][0], (default, full)
    for st in (default, full):
        assert st["walked"][0] == 200 and 0 <= st["over"][0] <= 200
        assert abs(st["whole"][0] - (st["app"][0] + st["bus"][0])) <= 2, st
        assert st["whole"][1] <= st["app"][1] + st["bus"][1]
        stages = sum(st[k][0] for k in ("gait", "dynamics", "balance", "comfort", "other"))
        assert abs(stages - st["ctl"][0]) <= 0.02 * st["ctl"][0], st
