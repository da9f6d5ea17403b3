"""`make bench`: the firmware's inverse dynamics against Pinocchio's C++ rnea on the same
model, in one process (firmware/bench/bench_rnea.cpp, compiled here against the pin wheel's
headers): ns per call side by side with the ratio (target: ours <= 0.5 x Pinocchio),
instructions per call by callgrind, and the stack and static RAM of one dynamics tick (GCC's
-fcallgraph-info call graph with frame sizes, and a painted stack measured at run time).
Prints figures and asserts nothing."""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import sysconfig
from pathlib import Path

from ..native import REPO_ROOT

CORE = REPO_ROOT / "firmware" / "core"
SRC = REPO_ROOT / "firmware" / "bench" / "bench_rnea.cpp"
OUT = REPO_ROOT / "build" / "bench"
MODEL_C = REPO_ROOT / "firmware" / "models" / "ref_biped.c"
# the same flags as the firmware's CMake Release build
CFLAGS = ["-std=c11", "-O3", "-DNDEBUG", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-fno-math-errno"]
PIN_DEFS = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
            "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]
# what one firmware tick's dynamics calls, for the stack figure
TICK_ROOTS = ("stride_kin_forward", "stride_dyn_base_from_stance", "stride_dyn_tick", "stride_deriv_gen_push",
              "stride_strength_check")


def _prefix() -> Path:
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"


def _run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def build() -> Path:
    """Core objects (with call-graph/stack info) and the bench program; the C++ part (about
    half a minute of Pinocchio templates) only when its source or flags changed."""
    obj = OUT / "obj"
    obj.mkdir(parents=True, exist_ok=True)
    for old in obj.glob("*"):
        old.unlink()
    sources = sorted(CORE.glob("*.c")) + [MODEL_C]
    for src in sources:
        _run(["gcc", *CFLAGS, f"-I{CORE}", "-fstack-usage", "-fcallgraph-info=su", "-c", str(src),
              "-o", str(obj / f"{src.stem}.o")], cwd=obj)
    pre = _prefix()
    cxx = ["g++", "-std=c++17", "-O3", "-DNDEBUG", *PIN_DEFS, f"-I{pre / 'include'}",
           f"-I{pre / 'include' / 'eigen3'}", f"-I{CORE}"]
    digest = hashlib.sha256((SRC.read_text() + " ".join(cxx) + "".join(
        p.read_text() for p in sorted(CORE.glob("*.h")))).encode()).hexdigest()
    main_o, stamp = OUT / "bench_rnea_main.o", OUT / "bench_rnea_main.sha"
    if not main_o.exists() or not stamp.exists() or stamp.read_text() != digest:
        print("building the Pinocchio side (C++ templates, about 40 s) ...", flush=True)
        _run([*cxx, "-c", str(SRC), "-o", str(main_o)])
        stamp.write_text(digest)
    exe = OUT / "bench_rnea"
    _run(["g++", str(main_o), *[str(obj / f"{s.stem}.o") for s in sources], "-o", str(exe),
          f"-L{pre / 'lib'}", "-lpinocchio_default", f"-Wl,-rpath,{pre / 'lib'}", "-lpthread", "-lm"])
    return exe


def _kv(text: str) -> dict[str, float]:
    out = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 2:
            try:
                out[parts[0]] = float(parts[1])
            except ValueError:
                pass
    return out


def instructions(exe: Path, mode: str, fn: str, calls: int = 2000) -> float | None:
    """Instructions per call inside `fn` (callgrind, collection toggled on in fn only)."""
    if shutil.which("valgrind") is None:
        return None
    out = OUT / f"callgrind.{mode}.out"
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={fn}",
                    str(exe), mode, str(calls)], check=True, capture_output=True)
    m = re.search(r"^(?:summary|totals):\s+(\d+)", out.read_text(), re.M)
    return int(m.group(1)) / calls if m else None


def call_graph_stack(obj: Path) -> dict[str, tuple[int, list[str], set[str]]]:
    """Worst-case stack of each tick root from GCC's .ci call graphs: (bytes, path,
    external callees whose frames are not in the figure, e.g. libm)."""
    size: dict[str, int] = {}
    edges: dict[str, set[str]] = {}
    for ci in obj.glob("*.ci"):
        text = ci.read_text()
        for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
            title, label = m.group(1), m.group(2)
            sm = re.search(r"\\n(\d+) bytes \((static|dynamic[^)]*)\)", label)
            name = title.split(":")[-1]
            if sm:
                size[name] = int(sm.group(1))
        for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
            edges.setdefault(m.group(1).split(":")[-1], set()).add(m.group(2).split(":")[-1])
    result = {}
    for root in TICK_ROOTS:
        external: set[str] = set()
        best: dict[str, tuple[int, list[str]]] = {}

        def depth(fn: str, seen: tuple[str, ...]) -> tuple[int, list[str]]:
            if fn in best:
                return best[fn]
            if fn not in size:
                external.add(fn)
                return 0, []
            worst, path = 0, []
            for callee in edges.get(fn, ()):
                if callee in seen:  # a cycle would mean recursion: the firmware has none
                    raise RuntimeError(f"recursion through {fn} -> {callee}")
                d, p = depth(callee, seen + (callee,))
                if d > worst:
                    worst, path = d, p
            best[fn] = (size[fn] + worst, [fn] + path)
            return best[fn]

        d, p = depth(root, (root,))
        result[root] = (d, p, external)
    return result


def static_ram(obj: Path) -> tuple[int, int]:
    """.data + .bss of the core objects (the model table is const, in flash)."""
    data = bss = 0
    for o in sorted(obj.glob("*.o")):
        if o.stem == "ref_biped":
            continue
        out = _run(["size", str(o)]).stdout.splitlines()[-1].split()
        data += int(out[1])
        bss += int(out[2])
    return data, bss


def run() -> None:
    try:
        exe = build()
    except (subprocess.CalledProcessError, FileNotFoundError) as exc:
        err = getattr(exc, "stderr", "") or str(exc)
        print(f"bench_dynamics: could not build the benchmark: {err.strip()[-2000:]}")
        return
    timing = _run([str(exe), "time", "200000"]).stdout
    print(timing.splitlines()[0])
    t = _kv(timing)
    pin_d, pin_f = t["ns_pin_double"], t["ns_pin_float"]
    rows = [("Pinocchio rnea, double (its default)", pin_d), ("Pinocchio rnea, float", pin_f),
            ("ours: kinematics + RNEA (what rnea does)", t["ns_ours_fk_rnea"]),
            ("ours: kinematics only", t["ns_ours_fk"]), ("ours: RNEA passes only", t["ns_ours_rnea"]),
            ("ours: full tick (loads, kinematics, passes, ground split, ZMP, balance)", t["ns_ours_tick"])]
    print(f"{'ns per call (median of 7 rounds x 200k calls, one process)':<74s} {'ns':>8s}")
    for name, ns in rows:
        print(f"  {name:<72s} {ns:8.1f}")
    ours = t["ns_ours_fk_rnea"]
    print(f"ratio ours / Pinocchio double = {ours / pin_d:.2f}  (target <= 0.50)")
    print(f"ratio ours / Pinocchio float  = {ours / pin_f:.2f}")
    print(f"ratio full tick / Pinocchio double = {t['ns_ours_tick'] / pin_d:.2f}")
    ir_ours = instructions(exe, "count-ours", "bench_ours_batch")
    ir_tick = instructions(exe, "count-tick", "bench_tick_batch")
    ir_pin = instructions(exe, "count-pin", "bench_pin_batch")
    if ir_ours is None:
        print("instructions per call: valgrind not installed")
    else:
        print(f"instructions per call (callgrind): ours kinematics + RNEA {ir_ours:,.0f}, full tick {ir_tick:,.0f}, "
              f"Pinocchio rnea (double) {ir_pin:,.0f}; ratio {ir_ours / ir_pin:.2f}")
    st = _kv(_run([str(exe), "stack"]).stdout)
    print(f"stack of one dynamics tick, painted and measured: {st['stack_tick']:.0f} bytes "
          f"(thread start-up {st['stack_thread_baseline']:.0f} bytes subtracted)")
    for root, (d, path, ext) in call_graph_stack(OUT / "obj").items():
        extra = f"; plus {', '.join(sorted(ext))} (libc/libm)" if ext else ""
        print(f"  call graph worst case {root}: {d} bytes ({' > '.join(path)}){extra}")
    data, bss = static_ram(OUT / "obj")
    print(f"static RAM: core .data {data} B, .bss {bss} B (no globals); per-tick structs the caller owns: "
          f"stride_dyn {st['sizeof_dyn']:.0f} B, stride_kin {st['sizeof_kin']:.0f} B, "
          f"stride_payload {st['sizeof_payload']:.0f} B, stride_deriv_gen {st['sizeof_deriv_gen']:.0f} B "
          f"(stride_deriv_meas {st['sizeof_deriv_meas']:.0f} B if measured positions are used); "
          f"the loaded stride_model {st['sizeof_model']:.0f} B")
