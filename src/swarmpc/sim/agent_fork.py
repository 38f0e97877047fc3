"""Agents forked from one warmed parent: the launcher of a networked run.

Starting ``python -m swarmpc agent`` once per UAV costs every agent about a second of CPU
(importing NumPy, numba and swarmpc, building the set-up, loading the compiled kernel from
numba's cache): 30 agents on a 2-core machine took over 20 s to start. Instead the world starts
one launcher (``python -m swarmpc.sim.agent_fork``, :func:`serve`) that does this once, solves
once for every UAV so that every kernel the agents call is loaded, and then forks one agent per
UAV when the world asks (:class:`ForkedAgents`): a fork shares the launcher's memory
copy-on-write and starts in milliseconds.

What must not cross a fork does not exist in the launcher: it never opens a Zenoh session (every
agent opens its own after the fork, so no Zenoh thread or connection is shared), runs numba,
OpenMP and BLAS on one thread, and holds no lock of another thread. An agent forked from it runs
exactly what ``swarmpc agent`` runs (:func:`swarmpc.sim.agent_process.run_agent`) on the
launcher's set-up, with its stderr in the world's log folder (``<uav>.log``), SIGTERM and
SIGINT ending it as they end ``swarmpc agent`` (exit codes 143, 130; 2 for an error of the
run, with one ``error:`` line).

The world and the launcher talk in JSON lines over a socket pair the launcher inherits
(``--control-fd``); the run key travels in the first line, never on a command line, in an
environment variable or in a file. World to launcher: the run (first line), ``spawn``, ``kill``
(SIGKILL, answered once the agent is reaped), ``stop`` (SIGTERM every agent, SIGKILL after the
grace period). Launcher to world: ``spawned`` (the pid), ``exited`` (an agent that ended on its
own, with its exit code, negative for a signal), ``killed``, ``error`` (the run could not be set
up), ``stopped``. The launcher is the parent of every agent and reaps each one; when the world
goes away (end of file on the socket) it stops them all and exits, and an agent whose launcher
is gone stops by itself.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import os
import select
import signal
import socket
import subprocess
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["ForkedAgents", "serve"]

KILL_WAIT_S = 10.0
POLL_S = 0.05  # the launcher's wake-up period (reaping agents that ended)
# Numbers of threads for what the launcher loads: one each, as every agent solves on one core.
ONE_THREAD = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


class _Channel:
    """JSON lines over a stream socket."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.buffer = b""
        self.closed = False  # the other end closed it (or it failed)

    def send(self, message: dict[str, Any]) -> None:
        try:
            self.sock.sendall(json.dumps(message).encode("utf-8") + b"\n")
        except OSError:
            self.closed = True

    def read(self, timeout: float | None) -> list[dict[str, Any]]:
        """The messages that arrived, waiting up to ``timeout`` s (None: until one does or
        the socket closes) when none is buffered."""
        if b"\n" not in self.buffer and not self.closed:
            ready, _, _ = select.select([self.sock], [], [], timeout)
            if ready:
                try:
                    data = self.sock.recv(1 << 16)
                except OSError:
                    data = b""
                self.closed = not data
                self.buffer += data
        *lines, self.buffer = self.buffer.split(b"\n")
        return [json.loads(line) for line in lines if line.strip()]


def _exit_code(status: int) -> int:
    """An exit status as ``subprocess`` reports it (negative: killed by that signal)."""
    return os.waitstatus_to_exitcode(status)


# -- the launcher (a process of its own) -------------------------------------------------------


class _Stopped(Exception):
    """SIGTERM in a forked agent: leave through the ``finally`` clauses (its session closes)."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise _Stopped


def _agent(run: dict[str, Any], name: str, scenario: Any, setup: Any, key: bytes) -> int:
    """The body of a forked agent: its stderr to ``<log_dir>/<name>.log``; the exit code."""
    from swarmpc.errors import SwarmpcError
    from swarmpc.sim.agent_process import run_agent

    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _on_sigterm)
    log = os.open(Path(run["log_dir"]) / f"{name}.log", os.O_WRONLY | os.O_CREAT | os.O_APPEND,
                  0o600)  # fmt: skip
    os.dup2(log, 2)
    os.close(log)
    null = os.open(os.devnull, os.O_RDWR)
    os.dup2(null, 0)
    os.dup2(null, 1)
    os.close(null)
    config = run["zenoh_config"]
    try:
        run_agent(
            scenario, name, [run["connect"]], run["run"], [run["listen"]], key,
            zenoh_config=None if config is None else Path(config), setup=setup,
            close_session=False,  # the process ends right after (os._exit in _fork)
        )  # fmt: skip
    except SwarmpcError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except _Stopped:
        return 143
    return 0


def _fork(run: dict[str, Any], name: str, scenario: Any, setup: Any, key: bytes,
          chan: _Channel) -> int:  # fmt: skip
    """Fork the agent of ``name``; its pid (in the launcher)."""
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return pid
    code = 1
    try:
        chan.sock.close()
        code = _agent(run, name, scenario, setup, key)
    except BaseException:  # the last words of an agent go to its log; it always exits here
        with contextlib.suppress(Exception):
            traceback.print_exc()
    finally:
        with contextlib.suppress(Exception):
            sys.stderr.flush()
        os._exit(code)


def _terminate(children: dict[int, str], grace_s: float) -> None:
    """SIGTERM every agent, SIGKILL those still running after ``grace_s``; reap them all."""
    for pid in children:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
    end = time.monotonic() + grace_s
    while children and time.monotonic() < end:
        _reap(children)
        time.sleep(0.02)
    for pid in list(children):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, 0)
        children.pop(pid)


def _kill(children: dict[int, str], name: str) -> int | None:
    """SIGKILL the agent of ``name`` and reap it; its exit code (None: it was not running)."""
    code = None
    for pid in [p for p, n in children.items() if n == name]:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
        with contextlib.suppress(ChildProcessError):
            code = _exit_code(os.waitpid(pid, 0)[1])
        children.pop(pid)
    return code


def _reap(children: dict[int, str]) -> list[tuple[str, int, int]]:
    """``(name, pid, exit code)`` of the agents that ended (reaped here)."""
    out = []
    while children:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            break
        if pid == 0:
            break
        name = children.pop(pid, None)
        if name is not None:
            out.append((name, pid, _exit_code(status)))
    return out


def _warm(scenario: Any) -> Any:
    """The set-up of ``scenario`` with every UAV's solve run once (every kernel loaded)."""
    from swarmpc.sim.agent_process import warm_up
    from swarmpc.sim.build import build_setup

    setup = build_setup(scenario)
    for name in setup.names:
        warm_up(setup, name)
    return setup


def serve(sock: socket.socket) -> int:
    """Run the launcher on the world's end ``sock``; returns the exit code."""
    from swarmpc.config.load import load_scenario
    from swarmpc.errors import SwarmpcError

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the world decides when its agents stop
    chan = _Channel(sock)
    inbox = chan.read(None)
    if not inbox:
        return 0
    run = inbox.pop(0)
    key = bytes.fromhex(run.pop("key"))
    try:
        scenario = load_scenario(Path(run["scenario"]))
        setup = _warm(scenario)
    except SwarmpcError as error:
        chan.send({"error": str(error)})
        return 2
    gc.collect()
    gc.freeze()  # what is built now stays shared: the collector does not touch (copy) it
    children: dict[int, str] = {}
    term: list[int] = []
    signal.signal(signal.SIGTERM, lambda signum, frame: term.append(signum))
    stopping = False
    while not (stopping or term):
        for name, pid, code in _reap(children):
            chan.send({"exited": name, "pid": pid, "code": code})
        if not inbox:
            inbox = chan.read(POLL_S)
        if chan.closed and not inbox:
            break
        for message in inbox:
            if "spawn" in message:
                name = str(message["spawn"])
                pid = _fork(run, name, scenario, setup, key, chan)
                children[pid] = name
                chan.send({"spawned": name, "pid": pid})
            elif "kill" in message:
                name = str(message["kill"])
                chan.send({"killed": name, "code": _kill(children, name)})
            elif "stop" in message:
                stopping = True
                break
        inbox = []
    _terminate(children, float(run.get("grace_s", 3.0)))
    chan.send({"stopped": True})
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m swarmpc.sim.agent_fork --control-fd FD`` (started by :class:`ForkedAgents`)."""
    import logging

    parser = argparse.ArgumentParser(description="the agent launcher of a networked run")
    parser.add_argument("--control-fd", type=int, required=True)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    with socket.socket(fileno=args.control_fd) as sock:
        return serve(sock)


# -- the world's side --------------------------------------------------------------------------


class ForkedAgents:
    """Start, watch, kill and restart the agents of one run through a launcher.

    The interface and parameters of :class:`swarmpc.sim.world.AgentProcesses` (which starts one
    ``python -m swarmpc agent`` per UAV): ``spawn``, ``kill``, ``died``, ``stop_all``,
    ``last_line``. :meth:`start` starts the launcher (done by the first ``spawn`` otherwise) so
    that it warms up while the world sets itself up.
    """

    def __init__(
        self,
        scenario_file: Path,
        endpoint: str,
        run: str,
        log_dir: Path,
        external: Sequence[str] = (),
        key: bytes = b"",
        zenoh_config: Path | None = None,
        grace_s: float = 3.0,
    ) -> None:
        protocol = endpoint.split("/", 1)[0]  # the agents listen as the world does (tls)
        self.first = {
            "scenario": str(scenario_file), "connect": endpoint, "run": run,
            "listen": f"{protocol}/127.0.0.1:0", "log_dir": str(log_dir),
            "zenoh_config": None if zenoh_config is None else str(zenoh_config),
            "grace_s": grace_s, "key": key.hex(),
        }  # fmt: skip
        self.log_dir, self.external, self.grace_s = log_dir, set(external), grace_s
        self.proc: subprocess.Popen[bytes] | None = None
        self.chan: _Channel | None = None
        self.pids: dict[str, int] = {}  # the running agents (as the launcher last said)
        self.pending: set[str] = set()  # asked for, not yet reported spawned
        self.exits: list[tuple[str, int]] = []  # ended on their own, not yet reported
        self.answers: list[dict[str, Any]] = []  # ``killed`` and ``stopped`` replies
        self.error = ""

    def start(self) -> None:
        """Start the launcher (once)."""
        if self.proc is not None:
            return
        ours, theirs = socket.socketpair()
        try:
            command = [sys.executable, "-m", "swarmpc.sim.agent_fork"]
            command += ["--control-fd", str(theirs.fileno())]
            with open(self.log_dir / "launcher.log", "ab") as err:
                self.proc = subprocess.Popen(
                    command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err,
                    env={**os.environ, **ONE_THREAD}, pass_fds=(theirs.fileno(),),
                )  # fmt: skip
        except BaseException:
            ours.close()
            raise
        finally:
            theirs.close()
        self.chan = _Channel(ours)
        self.chan.send(self.first)

    def _take(self, timeout: float) -> None:
        """Read what the launcher said (waiting up to ``timeout`` s when nothing came)."""
        assert self.chan is not None
        for message in self.chan.read(timeout):
            if "spawned" in message:
                self.pending.discard(message["spawned"])
                self.pids[message["spawned"]] = int(message["pid"])
            elif "exited" in message:
                name = message["exited"]
                if self.pids.get(name) == message["pid"]:
                    del self.pids[name]
                    self.exits.append((name, int(message["code"])))
            elif "error" in message:
                self.error = str(message["error"])
            else:
                self.answers.append(message)
        if self.chan.closed or (self.proc is not None and self.proc.poll() is not None):
            # The launcher is gone: so are (or will soon be) the agents it started.
            code = 2 if self.error else (self.proc.poll() if self.proc else None) or 1
            for name in sorted(self.pending | set(self.pids)):
                self.exits.append((name, code))
            self.pending.clear()
            self.pids.clear()

    def _answer(self, kind: str, name: Any) -> dict[str, Any] | None:
        end = time.monotonic() + KILL_WAIT_S
        while True:
            for message in self.answers:
                if message.get(kind, object()) == name:
                    self.answers.remove(message)
                    return message
            if self.chan is None or self.chan.closed or time.monotonic() >= end:
                return None
            self._take(min(0.2, max(0.0, end - time.monotonic())))

    def spawn(self, name: str) -> None:
        if name in self.external:
            return
        self.start()
        assert self.chan is not None
        self.pending.add(name)
        self.chan.send({"spawn": name})

    def kill(self, name: str) -> None:
        if self.chan is None or (name not in self.pids and name not in self.pending):
            return
        self.chan.send({"kill": name})
        self._answer("killed", name)
        self.pending.discard(name)
        self.pids.pop(name, None)
        self.exits = [(n, c) for n, c in self.exits if n != name]

    def died(self) -> list[tuple[str, int]]:
        """Agents that exited since the last call (and were not killed by the world)."""
        if self.chan is not None:
            self._take(0.0)
        out, self.exits = self.exits, []
        return out

    def last_line(self, name: str) -> str:
        try:
            lines = (self.log_dir / f"{name}.log").read_text(errors="replace").strip().splitlines()
        except OSError:
            lines = []
        if not lines:
            return self.error[:200] if self.error else self._launcher_line()
        return lines[-1][:200]

    def _launcher_line(self) -> str:
        try:
            text = (self.log_dir / "launcher.log").read_text(errors="replace")
        except OSError:
            return ""
        lines = text.strip().splitlines()
        return lines[-1][:200] if lines else ""

    def stop_all(self) -> None:
        """Stop every agent (SIGTERM, SIGKILL after the grace period), then the launcher."""
        if self.proc is None or self.chan is None:
            return
        self.chan.send({"stop": True})
        self._answer("stopped", True)
        self.chan.sock.close()
        self.chan.closed = True
        try:
            self.proc.wait(timeout=self.grace_s + 5.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()  # its agents see their parent gone and stop by themselves
            self.proc.wait(timeout=10)


if __name__ == "__main__":
    sys.exit(main())
