"""LinkClient: commands and telemetry over any transport. A reader thread decodes every
frame from the board (acks to the waiting command, telemetry to subscribers and to the
latest-value store); a heartbeat thread keeps the board's host watchdog fed. Commands wait
for their Ack and raise Refused with the result in words, or LinkTimeout."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

from . import catalogue as cat
from . import params as ptable
from .transports import LinkSpec, Transport, open_transport, parse_link


class LinkError(Exception):
    """Any failure of the link (timeouts, refusals, version mismatch)."""


class LinkTimeout(LinkError):
    pass


class Refused(LinkError):
    def __init__(self, command: str, result: int, detail: int, field: str | None = None) -> None:
        self.command, self.result, self.detail, self.field = command, result, detail, field
        self.result_name = cat.result_name(result)
        where = f" ({field})" if field else ""
        super().__init__(f"{command} refused: {cat.result_words(result)}{where} [{self.result_name}]")


class VersionMismatch(LinkError):
    pass


FOOT = {"left": 0, "right": 1, "auto": 2}
_KEY_FIELDS: dict[str, tuple[str, ...]] = {}   # message name -> its signals that key `latest` (leg, joint)


class LinkClient:
    def __init__(self, transport: Transport, node: int = 1, heartbeat_period: float = 0.1,
                 ack_timeout: float = 1.0, driver: Callable[[Callable[[], bool], float], bool] | None = None) -> None:
        """driver: None for a live board (a reader and a heartbeat thread run in wall-clock
        time); or, for a lockstep simulation, a function driver(done, timeout) that advances
        the simulation, calling poll() as frames may arrive, until done() or `timeout`
        simulated seconds passed, returning done(). No threads then: the run is deterministic."""
        self.transport = transport
        # the robot's joint names, when the caller has its model: refusals then name a joint
        self.joint_names: list[str] | None = None
        self.node = node
        self.ack_timeout = ack_timeout
        self._seq = 0
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._waiters: dict[tuple[int, int], list] = {}
        self._param_waiters: dict[tuple[int, int], list] = {}
        self._subscribers: list[Callable[[cat.Decoded, float], None]] = []
        # called with (can_id, data) for every frame this client sends (logs of what was commanded)
        self.sent_hooks: list[Callable[[int, bytes], None]] = []
        self.latest: dict[tuple, cat.Decoded] = {}
        self.heartbeat: cat.Decoded | None = None
        self._hb_event = threading.Event()
        self._stop = threading.Event()
        self.undecodable = 0
        self.reader_error: BaseException | None = None
        self._driver = driver
        self._reader = None
        if driver is None:
            self._reader = threading.Thread(target=self._read_loop, name="stride-link-reader", daemon=True)
            self._reader.start()
        self._hb_period = heartbeat_period
        self.heartbeat_enabled = True  # tests pause it to exercise the board's watchdog
        self._hb_thread = None
        if heartbeat_period > 0 and driver is None:
            self._hb_thread = threading.Thread(target=self._heartbeat_loop, name="stride-link-heartbeat", daemon=True)
            self._hb_thread.start()

    @classmethod
    def open(cls, link: str | LinkSpec, **kw: Any) -> "LinkClient":
        spec = parse_link(link) if isinstance(link, str) else link
        return cls(open_transport(spec), node=spec.node, **kw)

    # ---- plumbing ----
    def close(self) -> None:
        self._stop.set()
        if self._reader:
            self._reader.join(timeout=1.0)
        if self._hb_thread:
            self._hb_thread.join(timeout=1.0)
        self.transport.close()

    def __enter__(self) -> "LinkClient":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def next_seq(self) -> int:
        with self._lock:
            self._seq = (self._seq + 1) & 0xFF
            return self._seq

    def send_raw(self, can_id: int, data: bytes) -> None:
        with self._send_lock:
            self.transport.send(can_id, data)
        for fn in list(self.sent_hooks):
            fn(can_id, data)

    def send(self, name: str, **signals: Any) -> None:
        self.send_raw(*cat.encode(name, self.node, **signals))

    def subscribe(self, fn: Callable[[cat.Decoded, float], None]) -> None:
        self._subscribers.append(fn)

    def unsubscribe(self, fn: Callable[[cat.Decoded, float], None]) -> None:
        self._subscribers.remove(fn)

    def poll(self) -> int:
        """Dispatch every frame already received (driver mode); returns how many."""
        frames = self.transport.recv_ready()
        for frame in frames:
            self._accept(*frame)
        return len(frames)

    def _accept(self, can_id: int, data: bytes) -> None:
        node = can_id & cat.NODE_MASK
        if node != self.node or (can_id >> 4) < cat.FIRST_TELEMETRY_TYPE:
            return  # another board's traffic, or host frames on a shared bus
        msg = cat.decode(can_id, data)
        if msg is None:
            self.undecodable += 1
            return
        self._dispatch(msg, time.time())

    def _wait(self, event: threading.Event, timeout: float) -> bool:
        if self._driver is not None:
            return self._driver(event.is_set, timeout)
        return event.wait(timeout)

    def _read_loop(self) -> None:
        try:
            while not self._stop.is_set():
                frame = self.transport.recv(0.05)
                if frame is None:
                    continue
                self._accept(*frame)
        except BaseException as exc:  # the transport died: make waiters fail fast
            self.reader_error = exc
            with self._lock:
                for w in list(self._waiters.values()) + list(self._param_waiters.values()):
                    w[0].set()

    def _dispatch(self, msg: cat.Decoded, t: float) -> None:
        s = msg.signals
        if msg.name == "Ack":
            with self._lock:
                w = self._waiters.get((int(s["cmd"]), int(s["seq"])))
            if w:
                w[1] = msg
                w[0].set()
        elif msg.name == "ParamValue":
            with self._lock:
                w = self._param_waiters.get((int(s["seq"]), int(s["id"])))
            if w:
                w[1] = msg
                w[0].set()
        elif msg.name == "Heartbeat":
            self.heartbeat = msg
            self._hb_event.set()
        fields = _KEY_FIELDS.get(msg.name)
        if fields is None:
            fields = _KEY_FIELDS[msg.name] = tuple(k for k in ("leg", "joint") if k in s)
        key = (msg.name,) + tuple(int(s[k]) for k in fields) if fields else (msg.name,)
        self.latest[key] = msg
        for fn in list(self._subscribers):
            fn(msg, t)

    def _heartbeat_loop(self) -> None:
        n = 0
        while not self._stop.wait(self._hb_period):
            n = (n + 1) & 0xFF
            if not self.heartbeat_enabled:
                continue
            try:
                self.send("HostHeartbeat", seq=n, protocol=cat.PROTOCOL_VERSION)
            except Exception:
                if self._stop.is_set():
                    return

    # ---- commands ----
    def command(self, name: str, timeout: float | None = None, seq: int | None = None, **signals: Any) -> cat.Decoded:
        """Send one command and wait for its Ack; raises Refused / LinkTimeout."""
        seq = self.next_seq() if seq is None else seq
        can_id, data = cat.encode(name, self.node, seq=seq, **signals)
        key = (can_id >> 4, seq)
        waiter: list = [threading.Event(), None]
        with self._lock:
            self._waiters[key] = waiter
        try:
            self.send_raw(can_id, data)
            if not self._wait(waiter[0], self.ack_timeout if timeout is None else timeout) or waiter[1] is None:
                if self.reader_error:
                    raise LinkError(f"{name}: link failed: {self.reader_error}")
                raise LinkTimeout(f"{name}: no answer from the board within "
                                  f"{self.ack_timeout if timeout is None else timeout:.1f} s")
        finally:
            with self._lock:
                self._waiters.pop(key, None)
        ack = waiter[1]
        if ack["result"] != 0:
            raise Refused(name, int(ack["result"]), int(ack["detail"]),
                          self._field(name, int(ack["result"]), int(ack["detail"]), self.joint_names))
        return ack

    @staticmethod
    def _field(name: str, result: int, detail: int, joint_names: list[str] | None = None) -> str | None:
        rname = cat.result_name(result)
        if rname == "overloaded" and detail & 0xFF:
            j = (detail & 0xFF) - 1
            joint = joint_names[j] if joint_names and j < len(joint_names) else f"joint {j}"
            return f"most loaded: {joint}, {detail >> 8} % of its servo's strength on one foot"
        if rname in ("out_of_range", "bad_index") and name not in ("ParamSet", "ParamGet"):
            sigs = cat.message(name).signals
            if 1 <= detail <= len(sigs):
                s = sigs[detail - 1]
                return f"field {s.name}" + (f" [{s.unit}]" if s.unit else "")
        if rname in ("out_of_range", "unknown_parameter") and name in ("ParamSet", "ParamGet"):
            try:
                p = ptable.lookup(detail)
                # the board may also hold the robot's own, narrower limit (e.g. its maximum step)
                return f"parameter {p.name}: allowed {p.min:g}..{p.max:g} {p.unit}, within this robot's limits"
            except KeyError:
                return f"parameter ID {detail}"
        if rname == "incomplete" and name == "PathCommit":
            return f"{detail} point(s) missing"
        if rname == "bad_length":
            return f"{detail} bytes"
        return None

    def estop(self) -> cat.Decoded:
        return self.command("Estop")

    def stop(self) -> cat.Decoded:
        return self.command("Stop")

    def torque(self, on: bool) -> cat.Decoded:
        return self.command("Torque", enable=int(bool(on)))

    def clear_errors(self, mask: int = 0xFFFF) -> cat.Decoded:
        return self.command("ClearErrors", mask=mask)

    def posture(self, stand: bool) -> cat.Decoded:
        return self.command("Posture", posture=int(bool(stand)))

    def footprint(self, x: float, y: float, heading: float = 0.0, foot: str | int = "auto", relative: bool = False,
                  duration: float | None = None, clearance: float | None = None,
                  double_support: float | None = None) -> cat.Decoded:
        if any(v is not None for v in (duration, clearance, double_support)):
            self.command("FootprintTiming", duration=duration or 0.0, clearance=clearance or 0.0,
                         double_support=double_support or 0.0)
        foot_code = FOOT[foot] if isinstance(foot, str) else int(foot)
        return self.command("Footprint", foot=foot_code, frame=int(relative), x=x, y=y, heading=heading)

    def walk_to(self, x: float, y: float, yaw: float = 0.0, relative: bool = False) -> cat.Decoded:
        return self.command("WalkTo", frame=int(relative), x=x, y=y, yaw=yaw)

    def velocity(self, vx: float, vy: float = 0.0, wz: float = 0.0) -> cat.Decoded:
        return self.command("WalkVelocity", vx=vx, vy=vy, wz=wz)

    def path(self, points: Iterable[tuple[float, float]], yaw: float | None = None, relative: bool = False) -> cat.Decoded:
        pts = list(points)
        self.command("PathBegin", count=len(pts), frame=int(relative), has_yaw=int(yaw is not None), yaw=yaw or 0.0)
        for i, (x, y) in enumerate(pts):
            self.command("PathPoint", index=i, x=x, y=y)
        return self.command("PathCommit", count=len(pts))

    def load(self, slot: int, link: int, mass: float, offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
             attach: bool = True) -> cat.Decoded:
        if attach:
            self.command("LoadOffset", slot=slot, x=offset[0], y=offset[1], z=offset[2])
        return self.command("Load", slot=slot, attach=int(attach), link=link, mass=mass if attach else 0.0)

    def force(self, slot: int, link: int = 0, force: tuple[float, float, float] = (0.0, 0.0, 0.0),
              point: tuple[float, float, float] = (0.0, 0.0, 0.0), set: bool = True) -> cat.Decoded:
        if set:
            self.command("ForcePoint", slot=slot, link=link, px=point[0], py=point[1], pz=point[2])
        return self.command("Force", slot=slot, set=int(set), fx=force[0], fy=force[1], fz=force[2])

    def _param(self, name: str, key: str | int, timeout: float | None, **signals: Any) -> float:
        try:
            pid = ptable.lookup(key).id
        except KeyError:
            if isinstance(key, int) or str(key).isdigit():
                pid = int(key)  # let the board judge an ID this host does not know
            else:
                raise
        seq = self.next_seq()
        waiter: list = [threading.Event(), None]
        with self._lock:
            self._param_waiters[(seq, pid)] = waiter
        try:
            self.command(name, timeout=timeout, seq=seq, id=pid, **signals)
            self._wait(waiter[0], self.ack_timeout if timeout is None else timeout)
        finally:
            with self._lock:
                self._param_waiters.pop((seq, pid), None)
        if waiter[1] is None:
            raise LinkTimeout(f"{name}: no ParamValue for parameter {pid}")
        return float(waiter[1]["value"])

    def param_get(self, key: str | int, timeout: float | None = None) -> float:
        return self._param("ParamGet", key, timeout)

    def param_set(self, key: str | int, value: float, timeout: float | None = None) -> float:
        if math.isnan(value):
            raise ValueError("parameter value is NaN")
        return self._param("ParamSet", key, timeout, value=float(value))

    # ---- state ----
    def wait_heartbeat(self, timeout: float = 2.0) -> cat.Decoded:
        self._hb_event.clear()
        if not self._wait(self._hb_event, timeout) or self.heartbeat is None:
            raise LinkTimeout(f"no heartbeat from board node {self.node} within {timeout:.1f} s "
                              f"on {self.transport.description}")
        return self.heartbeat

    def check_version(self, timeout: float = 2.0) -> int:
        hb = self.wait_heartbeat(timeout)
        theirs = int(hb["protocol"])
        if theirs != cat.PROTOCOL_VERSION:
            newer = "newer" if theirs > cat.PROTOCOL_VERSION else "older"
            raise VersionMismatch(
                f"protocol version mismatch: the board speaks version {theirs}, this host speaks version "
                f"{cat.PROTOCOL_VERSION}; the board's firmware is {newer} than these host tools — update "
                f"the {'host tools' if newer == 'newer' else 'firmware'} so both match")
        return theirs

    def status(self) -> dict[str, Any]:
        """The latest heartbeat in words."""
        hb = self.heartbeat
        if hb is None:
            return {}
        s = hb.signals
        return {
            "state": cat.state_name(int(s["state"])), "host_ok": bool(s["host_ok"]), "torque_on": bool(s["torque_on"]),
            "protocol": int(s["protocol"]), "errors": cat.error_names(int(s["errors"])),
            "queue_depth": int(s["queue_depth"]), "step_count": int(s["step_count"]),
            "worst_ratio": float(s["worst_ratio"]),
        }
