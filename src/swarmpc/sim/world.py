"""The world process of a networked run (``swarmpc run --transport zenoh``).

The world owns the plant, the clock and the log: it runs the usual simulator loop
(:func:`swarmpc.sim.loop.simulate`) with a :class:`~swarmpc.sim.zenoh_transport.ZenohTransport`,
starts one agent per UAV that connects to the world's endpoint (forked from one warmed launcher,
:mod:`swarmpc.sim.agent_fork`, where the OS can fork; else one ``python -m swarmpc agent``
process each, :class:`AgentProcesses`), kills and restarts agents as ``[[network.crash]]`` asks,
and reports an agent that dies on its own by name (its UAV flies its last plan). Whatever
happens — the end of the run, an error, Ctrl-C or SIGTERM — every agent it started is stopped
(SIGTERM, then SIGKILL after a grace period) and its session closed before it returns, so no
process or port is left behind.

Each run has a secret key (:mod:`swarmpc.sim.auth`): made here unless given (agents started by
hand read it from a key file), and handed to the agents this process starts through a socket
pair the launcher inherits (``--control-fd``; without fork, a pipe each agent inherits,
``--key-fd``), never on a command line, in an environment or in a file."""

from __future__ import annotations

import logging
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from swarmpc.config.load import Scenario, dump_scenario
from swarmpc.errors import SwarmpcError
from swarmpc.sim.agent_fork import ForkedAgents
from swarmpc.sim.auth import KEY_FILE_RECIPE, new_key
from swarmpc.sim.build import Setup
from swarmpc.sim.loop import SimulationLog, simulate
from swarmpc.sim.payload import WORLD, PayloadError
from swarmpc.sim.zenoh_transport import Bus, ZenohTransport, key

__all__ = ["AgentProcesses", "free_port", "run_networked"]

log = logging.getLogger(__name__)

STOP_GRACE_S = 3.0
READY_TIMEOUT_S = 300.0


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class AgentProcesses:
    """Start, watch, kill and restart the agent processes of one run.

    Parameters
    ----------
    scenario_file
        The resolved scenario every agent reads.
    endpoint
        The world's endpoint the agents connect to.
    run
        Run id (the second part of every key expression).
    log_dir
        Folder for each agent's stderr (its last line is quoted when it fails).
    external
        UAVs whose agents are started by hand (never spawned or killed by the world).
    key
        The run key, written into a pipe each agent inherits.
    zenoh_config
        A Zenoh configuration file every agent starts from (e.g. TLS), or None.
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
    ) -> None:
        self.scenario_file, self.endpoint, self.run = scenario_file, endpoint, run
        self.log_dir = log_dir
        self.external = set(external)
        self.key, self.zenoh_config = key, zenoh_config
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._reported: set[int] = set()

    def spawn(self, name: str) -> None:
        if name in self.external:
            return
        protocol = self.endpoint.split("/", 1)[0]  # the agents listen as the world does (tls)
        command = [sys.executable, "-m", "swarmpc", "-q", "agent", str(self.scenario_file)]
        command += ["--uav", name, "--connect", self.endpoint, "--run", self.run]
        command += ["--listen", f"{protocol}/127.0.0.1:0"]
        if self.zenoh_config is not None:
            command += ["--zenoh-config", str(self.zenoh_config)]
        env = {**os.environ, "NUMBA_NUM_THREADS": "1"}  # one kernel thread per agent
        read, write = os.pipe()  # the key goes through a pipe only this agent inherits
        try:
            os.write(write, self.key.hex().encode("ascii"))
            os.close(write)
            write = -1
            with open(self.log_dir / f"{name}.log", "ab") as err:
                self.procs[name] = subprocess.Popen(
                    [*command, "--key-fd", str(read)],
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL,
                    stderr=err,
                    env=env,
                    pass_fds=(read,),
                )
        finally:
            os.close(read)
            if write >= 0:
                os.close(write)

    def last_line(self, name: str) -> str:
        try:
            lines = (self.log_dir / f"{name}.log").read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return lines[-1][:200] if lines else ""

    def kill(self, name: str) -> None:
        proc = self.procs.get(name)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        if proc is not None:
            self._reported.add(proc.pid)

    def died(self) -> list[tuple[str, int]]:
        """Agents that exited since the last call (and were not killed by the world)."""
        out = []
        for name, proc in self.procs.items():
            code = proc.poll()
            if code is not None and proc.pid not in self._reported:
                self._reported.add(proc.pid)
                out.append((name, code))
        return out

    def stop_all(self) -> None:
        """SIGTERM every running agent, SIGKILL those still running after the grace period."""
        running = [p for p in self.procs.values() if p.poll() is None]
        for proc in running:
            proc.send_signal(signal.SIGTERM)
        end = time.monotonic() + STOP_GRACE_S
        for proc in running:
            try:
                proc.wait(timeout=max(0.05, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)


class _World(ZenohTransport):
    """The Zenoh transport plus the start-up and restart handshakes."""

    def __init__(
        self, setup: Setup, scenario: Scenario, bus: Bus, run: str, agents: Any, secret: bytes
    ) -> None:
        bus.subscribe(key(run, "ready", "*"))
        super().__init__(setup, scenario, bus, run, agents, secret)
        self.ready_timeout_s = READY_TIMEOUT_S
        self.threads: dict[str, int] = {}  # kernel threads each agent reported
        for name in self.names:
            agents.spawn(name)
        self.wait_ready(self.names)

    def wait_ready(self, names: Sequence[str]) -> set[str]:
        """Say hello until every agent of ``names`` said ready; raise naming those that did not."""
        waiting = set(names)
        end = time.monotonic() + self.ready_timeout_s
        next_hello = 0.0
        while waiting:
            now = time.monotonic()
            deaths = self.agents.died()
            self.deferred_deaths += [(n, c) for n, c in deaths if n not in waiting]
            dead = {n for n, _ in deaths} & waiting
            if dead or now >= end:
                what = "exited" if dead else f"did not start within {self.ready_timeout_s:g} s"
                missing = sorted(dead or waiting)
                hint = "; ".join(f"{n}: {self.agents.last_line(n)}" for n in missing)
                raise SwarmpcError(f"agent(s) {', '.join(missing)} {what} ({hint or 'no output'})")
            if now >= next_hello:
                alive = sorted(self.live | waiting)
                body = {"uav": WORLD, "ask": True, "alive": alive, "step": self.now}
                self.bus.put(key(self.run, "hello", WORLD), self.signer.seal("hello", body))
                next_hello = now + 0.2
            item = self.bus.get(min(0.2, end - now))
            if item is None:
                continue
            if "/ready/" not in item[0]:  # a control: checked (refusals counted), kept if late
                self._take(item[0], item[1], -1, {})
                continue
            try:
                opened = self.verifier.open(item[0], item[1])
            except PayloadError as error:
                self.dropped.add(error)
                continue
            if opened.kind != "ready":
                continue
            ready = opened.body
            waiting.discard(ready["uav"])
            threads = ready.get("threads")
            self.threads[ready["uav"]] = threads if isinstance(threads, int) else 0
        return set(names)


class _Restartable:
    """Adds ``restart`` to :class:`AgentProcesses` once the transport can wait for ready."""

    def __init__(self, procs: AgentProcesses | ForkedAgents) -> None:
        self.procs = procs
        self.world: _World | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self.procs, name)

    def restart(self, name: str) -> bool:
        self.procs.spawn(name)
        assert self.world is not None
        try:
            self.world.wait_ready([name])
        except SwarmpcError as error:
            log.warning("restart of %s failed: %s", name, error)
            self.procs.kill(name)
            return False
        return True


def run_networked(
    scenario: Scenario,
    progress: Callable[[int, int], None] | None = None,
    listen: str | None = None,
    run: str | None = None,
    external: Sequence[str] = (),
    key: bytes | None = None,
    zenoh_config: Path | None = None,
) -> SimulationLog:
    """Run ``scenario`` as a world process plus one agent process per UAV over Zenoh.

    Parameters
    ----------
    scenario, progress
        As for :func:`~swarmpc.sim.loop.simulate`.
    listen
        The world's endpoint (default ``tcp/127.0.0.1:<free port>``).
    run
        Run id (default: random; give it when agents are started by hand).
    external
        UAVs whose agents are started by hand with ``swarmpc agent``.
    key
        The run key (32 bytes); default a new one. Required with ``external`` (the agents
        started by hand read the same key from their ``--key-file``).
    zenoh_config
        A Zenoh configuration file the world and its agents start from (e.g. TLS), or None.

    Returns
    -------
    SimulationLog
        With ``network`` accounting and ``late`` codes filled in.
    """
    unknown = sorted(set(external) - set(scenario.uav_names))
    if unknown:
        raise SwarmpcError(f"--external {', '.join(unknown)}: not a UAV of the scenario")
    if external and key is None:
        raise SwarmpcError(
            f"--external {', '.join(external)}: agents started by hand need the run key; make a "
            f"key file with {KEY_FILE_RECIPE} and give it to the world and every agent with "
            "--key-file FILE"
        )
    key = new_key() if key is None else key
    run = run or ("swarmpc" if external else secrets.token_hex(4))
    endpoint = listen or f"tcp/127.0.0.1:{free_port()}"
    # Agents started here reach the world on loopback even when it listens on every interface.
    local = endpoint.replace("0.0.0.0", "127.0.0.1")
    tmp = Path(tempfile.mkdtemp(prefix="swarmpc-world-"))
    bus: Bus | None = None
    # Agents forked from one warmed launcher where the OS can fork, else one process each.
    kind = ForkedAgents if hasattr(os, "fork") else AgentProcesses
    procs = kind(tmp / "scenario.toml", local, run, tmp, external, key, zenoh_config)
    try:
        (tmp / "scenario.toml").write_text(dump_scenario(scenario), encoding="utf-8")
        if isinstance(procs, ForkedAgents) and set(scenario.uav_names) - set(external):
            procs.start()  # it warms up while this process sets the world up
        bus = Bus(listen=[endpoint], config=zenoh_config)
        agents = _Restartable(procs)

        def factory(setup: Setup, sc: Scenario) -> _World:
            world = _World(setup, sc, bus, run, agents, key)
            agents.world = world
            return world

        log_ = simulate(scenario, progress, transport=factory)
        assert agents.world is not None
        # The agents solve, not the world: report their kernel threads (1 each unless changed).
        log_.kernel_threads = max(agents.world.threads.values(), default=1)
    finally:
        procs.stop_all()
        if bus is not None:
            bus.close()
        shutil.rmtree(tmp, ignore_errors=True)
    return log_
