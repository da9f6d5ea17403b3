"""`stride console --link LINK`: an interactive console to a board. Command history
(readline, kept in ~/.stride_history), tab completion of commands, parameter names and
choices, `help` for every command with units, the board's status (state, step count,
queue depth, worst torque ratio, errors) above the prompt, redrawn live, events
(footprints done, strength violations, state changes, late refusals) printed as they come,
results and refusals in words. Reads commands from stdin when it is not a terminal."""

from __future__ import annotations

import argparse
import os
import queue
import shlex
import sys
import threading
import time
from pathlib import Path
from typing import TextIO

from ..link import catalogue as cat
from ..link import params as ptable
from ..link.client import LinkClient, LinkError, Refused
from ..link.operations import BY_NAME, OPERATIONS, status_line
from ..link.session import add_link_args, connect, report


class _Usage(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # type: ignore[override]
        raise _Usage(f"{self.prog}: {message}")

    def exit(self, status: int = 0, message: str | None = None):  # type: ignore[override]
        raise _Usage(message or "")


EXTRA = {
    "help": "help [COMMAND]: list the commands, or one command's arguments with units",
    "watch": "watch [SECONDS]: live status line until Ctrl-C (or SECONDS)",
    "dashboard": "dashboard [SECONDS]: the live displays (balance, reaction, torque/strength, robot) until Ctrl-C",
    "quit": "quit (or exit, Ctrl-D): leave the console",
}


class Console:
    def __init__(self, client: LinkClient, out: TextIO = sys.stdout, model: str | None = None) -> None:
        from ..viz.dashboard import LiveState

        self.client = client
        self.out = out
        self.model = model
        # the dashboard's state follows the link from the start, and the loads, forces and
        # footprints this console sends (the board does not echo them)
        self.live = LiveState()
        client.subscribe(self.live)
        client.sent_hooks.append(self._sent)
        self._view = None
        self.events: queue.Queue[str] = queue.Queue()
        self._last_state: str | None = None
        self.parser = _Parser(prog="", add_help=False)
        sub = self.parser.add_subparsers(dest="op", parser_class=_Parser)
        self.subparsers: dict[str, argparse.ArgumentParser] = {}
        for op in OPERATIONS:
            p = sub.add_parser(op.name, help=op.help, description=op.help, prog=op.name, add_help=False)
            op.add_args(p)
            self.subparsers[op.name] = p
        client.subscribe(self._on_message)

    # ---- events from the reader thread ----
    def _on_message(self, msg: cat.Decoded, t: float) -> None:
        s = msg.signals
        if msg.name == "FootprintDone":
            outcome = cat.choices("FootprintDone", "outcome").get(int(s["outcome"]), "?")
            self.events.put(f"footprint {int(s['seq'])} {outcome}: {cat.choices('FootprintDone', 'foot').get(int(s['foot']))} "
                            f"x={s['x']:.3f} m y={s['y']:.3f} m heading={s['heading']:.3f} rad")
        elif msg.name == "StrengthViolation":
            self.events.put(f"strength violation: joint {int(s['joint'])} exceeded by {s['excess']:.3f} N.m "
                            f"in step {int(s['step'])} ({int(s['count'])} ticks)")
        elif msg.name == "Heartbeat":
            state = cat.state_name(int(s["state"]))
            if self._last_state is not None and state != self._last_state:
                self.events.put(f"state: {self._last_state} -> {state}")
            self._last_state = state
        elif msg.name == "Ack" and int(s["result"]) != 0 and (int(s["cmd"]), int(s["seq"])) not in self.client._waiters:
            self.events.put(f"{cat.type_name(int(s['cmd']))} (seq {int(s['seq'])}) refused: {cat.result_words(int(s['result']))}")

    def _sent(self, can_id: int, data: bytes) -> None:
        msg = cat.decode(can_id, data)
        if msg is not None and msg.name != "HostHeartbeat":
            self.live.on_row({"t": time.time(), "msg": msg.name, "dir": "host", **msg.signals})

    def dashboard(self, seconds: float | None) -> None:
        from rich.console import Console as RichConsole

        from ..core import CoreModel
        from ..model import ModelError, load_robot
        from ..model.compiler import pack
        from ..native import REPO_ROOT
        from ..viz.dashboard import Dashboard, RobotView

        if self._view is None:
            try:
                robot = load_robot(self.model or REPO_ROOT / "models" / "ref_biped")
                self._view = RobotView(robot, CoreModel(pack(robot)))
            except ModelError as exc:
                print(f"dashboard: {exc}", file=self.out)
                return
        end = None if seconds is None else time.monotonic() + seconds
        dash = Dashboard(self.live, self._view.robot, self._view)
        try:
            dash.run(RichConsole(file=self.out), lambda: end is not None and time.monotonic() >= end)
        except KeyboardInterrupt:
            pass

    def flush_events(self) -> None:
        while True:
            try:
                print(self.events.get_nowait(), file=self.out)
            except queue.Empty:
                return

    # ---- commands ----
    def help_text(self, topic: str | None = None) -> str:
        if topic:
            if topic in self.subparsers:
                return self.subparsers[topic].format_help().rstrip()
            if topic in EXTRA:
                return EXTRA[topic]
            return f"no command '{topic}' (try `help`)"
        rows = [f"  {op.name:<13s} {op.help}" for op in OPERATIONS]
        rows += [f"  {k:<13s} {v.split(': ', 1)[-1]}" for k, v in EXTRA.items()]
        return "commands (help COMMAND for arguments and units):\n" + "\n".join(rows)

    def execute(self, line: str) -> bool:
        """Run one command line; False when the console should end."""
        try:
            words = shlex.split(line)
        except ValueError as exc:
            print(f"cannot parse: {exc}", file=self.out)
            return True
        if not words:
            return True
        head = words[0]
        if head in ("quit", "exit"):
            return False
        if head in ("help", "?"):
            print(self.help_text(words[1] if len(words) > 1 else None), file=self.out)
            return True
        if head in ("watch", "dashboard"):
            try:
                seconds = float(words[1]) if len(words) > 1 else None
            except ValueError:
                print(f"{head}: '{words[1]}' is not a number of seconds", file=self.out)
                return True
            (self.watch if head == "watch" else self.dashboard)(seconds)
            return True
        if head not in BY_NAME:
            print(f"unknown command '{head}' (try `help`)", file=self.out)
            return True
        try:
            args = self.parser.parse_args(words)
        except _Usage as exc:
            print(str(exc).strip() or self.help_text(head), file=self.out)
            return True
        try:
            print(BY_NAME[head].run(self.client, args), file=self.out)
        except Refused as exc:
            print(f"refused: {exc}", file=self.out)
        except LinkError as exc:
            print(f"no answer: {exc}", file=self.out)
        except (ValueError, KeyError) as exc:
            print(f"error: {exc}", file=self.out)
        return True

    def watch(self, seconds: float | None) -> None:
        end = None if seconds is None else time.monotonic() + seconds
        try:
            while end is None or time.monotonic() < end:
                self.out.write("\r\033[K" + status_line(self.client))
                self.out.flush()
                time.sleep(0.1)
        except KeyboardInterrupt:
            pass
        self.out.write("\n")

    def prompt(self) -> str:
        return f"[{status_line(self.client)}]\nstride> "  # _live_status redraws it in place

    # ---- completion ----
    def complete(self, text: str, state: int) -> str | None:
        import readline

        words = readline.get_line_buffer()[:readline.get_begidx()].split()
        if not words:
            options = [op.name for op in OPERATIONS] + list(EXTRA)
        elif words[0] == "param" and len(words) == 1:
            options = [p.name for p in ptable.table()]
        elif words[0] == "help" and len(words) == 1:
            options = [op.name for op in OPERATIONS] + list(EXTRA)
        elif words[-1] == "--foot":
            options = ["left", "right", "auto"]
        elif words[0] == "torque":
            options = ["on", "off"]
        elif words[0] in self.subparsers:
            options = [o for a in self.subparsers[words[0]]._actions for o in a.option_strings]
        else:
            options = []
        matches = [o + " " for o in options if o.startswith(text)]
        return matches[state] if state < len(matches) else None


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("console", help="interactive command console to a board over a link",
                       description=__doc__.split("\n\n")[0])
    add_link_args(p)
    p.add_argument("--history", default=str(Path.home() / ".stride_history"), help="readline history file")
    p.add_argument("--model", help="model folder for the `dashboard` view (default: the reference robot); "
                                   "given, refusals name the robot's joints")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    names = None
    if args.model:   # before connecting: a bad model folder is reported without touching the link
        from ..model import ModelError, load_robot

        try:
            names = [j.name for j in load_robot(args.model).joints]
        except ModelError as exc:
            print(f"stride console: {exc}", file=sys.stderr)
            return 2
    try:
        client = connect(args.link, args.timeout)
    except LinkError as exc:
        return report("stride console", exc)
    client.joint_names = names
    console = Console(client, model=args.model)
    interactive = sys.stdin.isatty()
    try:
        client.wait_heartbeat(1.0)  # one sent after our first host heartbeat: host_ok is current
    except LinkError:
        pass
    try:
        if interactive:
            _interactive(console, args.history)
        else:
            for line in sys.stdin:
                console.flush_events()
                if not console.execute(line):
                    break
            console.flush_events()
    finally:
        client.close()
    return 0


def _interactive(console: Console, history: str) -> None:
    import readline

    try:
        readline.read_history_file(history)
    except OSError:
        pass
    readline.set_completer(console.complete)
    readline.set_completer_delims(" \t")
    readline.parse_and_bind("tab: complete")
    print(f"stride console: {console.client.transport.description}, node {console.client.node}, protocol "
          f"{cat.PROTOCOL_VERSION}. `help` lists the commands, Ctrl-D leaves.")
    stop = threading.Event()
    waiting = threading.Event()  # set while input() waits, so the live line may redraw
    live = threading.Thread(target=_live_status, args=(console, waiting, stop), daemon=True)
    live.start()
    try:
        while True:
            console.flush_events()
            try:
                waiting.set()
                line = input(console.prompt())
                waiting.clear()
            except EOFError:
                waiting.clear()
                print()
                break
            except KeyboardInterrupt:
                waiting.clear()
                print()
                continue
            if not console.execute(line):
                break
    finally:
        stop.set()
        live.join(timeout=1.0)
        try:
            readline.set_history_length(1000)
            readline.write_history_file(os.path.expanduser(history))
        except OSError:
            pass


def _live_status(console: Console, waiting: threading.Event, stop: threading.Event) -> None:
    """While the prompt waits for input, print events as they come and redraw the status
    line when it changes, keeping what the user has typed so far."""
    import readline

    shown = status_line(console.client)
    while not stop.wait(0.2):
        if not waiting.is_set():
            continue
        now = status_line(console.client)
        events = []
        while True:
            try:
                events.append(console.events.get_nowait())
            except queue.Empty:
                break
        if now == shown and not events:
            continue
        shown = now
        # the prompt is "[status]\nstride> ": rewrite both lines below any events
        text = "\r\033[K\033[1A\r\033[K" + "".join(e + "\n" for e in events)
        text += f"[{now}]\nstride> " + readline.get_line_buffer()
        console.out.write(text)
        console.out.flush()
