"""Networked agents (SPEC 11): wall time over Zenoh vs in-process, messages per UAV-step, faults.

Run from the repository root (not a timed test; each part takes one to three minutes)::

    PYTHONPATH=src python benchmarks/bench_network.py [--part wall|messages|faults|auth|startup|all]

It prints markdown tables for ``benchmarks/RESULTS.md``. ``startup`` runs the whole command
``swarmpc run --transport zenoh`` of 30 UAVs for 2 steps ``--rounds`` times (medians).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench_common import line_scenario, machine_info, spread
from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import Scenario, dump_scenario, load_scenario, parse_scenario
from swarmpc.cost.kernel import kernel_threads, set_kernel_threads
from swarmpc.sim.loop import SimulationLog, simulate

HERE = Path(__file__).resolve().parent
FAULT_SCENARIO = HERE / "scenarios" / "network-chain5-faults.toml"


def _timed(run: Any, scenario: Scenario) -> tuple[SimulationLog, float, float]:
    """(log, wall s, median s per step after the first) of one run."""
    stamps: list[float] = []
    t0 = time.perf_counter()
    log = run(scenario, lambda done, total: stamps.append(time.perf_counter()))
    wall = time.perf_counter() - t0
    per_step = float(np.median(np.diff(stamps))) if len(stamps) > 2 else float("nan")
    return log, wall, per_step


def wall_rows() -> list[str]:
    from swarmpc.sim.world import run_networked

    # A deadline far beyond any solve: this measures the transport, not missed deadlines (on a
    # loaded 2-core machine 20 agents can miss the default 1 s, and then the runs differ).
    generous = {"deadline_ms": 60_000.0}
    twenty = line_scenario(20, name="net-20", steps=10)
    twenty["network"] = generous
    ex1 = resolve_scenario_path("example1-circle-cgwo-v1")
    cases = [
        ("Example 1 (3 UAVs)", load_scenario(ex1, ["simulation.steps=40",
                                                   "network.deadline_ms=60000"])),
        ("20 UAVs line, chain", parse_scenario(twenty)),
    ]  # fmt: skip
    rows = [
        "| case | steps | in-process wall s | zenoh wall s | in-process s/step | zenoh s/step |"
        " zenoh start-up s | identical |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, scenario in cases:
        local, wall_l, step_l = _timed(lambda s, p: simulate(s, p), scenario)
        net, wall_n, step_n = _timed(lambda s, p: run_networked(s, p), scenario)
        steps = scenario.simulation.steps
        startup = wall_n - step_n * steps
        same = _same(local, net)
        late = net.network["total"]["late_controls"]  # type: ignore[index]
        rows.append(
            f"| {label} | {steps} | {wall_l:.1f} | {wall_n:.1f} | {step_l:.3f} | {step_n:.3f} |"
            f" {startup:.0f} | {'yes' if same else 'NO'} ({late} late) |"
        )
    return rows


def auth_rows(repeats: int = 5, steps: int = 300) -> list[str]:
    """Median wall and s/step of a networked Example 1 run over ``repeats`` runs."""
    from swarmpc.sim.world import run_networked

    ex1 = resolve_scenario_path("example1-circle-cgwo-v1")
    scenario = load_scenario(ex1, [f"simulation.steps={steps}", "network.deadline_ms=60000"])
    local = simulate(scenario)
    walls, per_step, same = [], [], True
    for _ in range(repeats):
        net, wall, step = _timed(lambda s, p: run_networked(s, p), scenario)
        walls.append(wall)
        per_step.append(step)
        same = same and _same(local, net)
    return [
        "| case | steps | repeats | median wall s | median s/step | min s/step |"
        " identical to in-process |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        f"| Example 1 (3 UAVs), zenoh | {steps} | {repeats} | {np.median(walls):.2f} |"
        f" {np.median(per_step):.4f} | {min(per_step):.4f} | {'yes' if same else 'NO'} |",
    ]


def codec_rows(repeats: int = 400, rounds: int = 7) -> list[str]:
    """Microseconds per payload: JSON and field checks alone, and signed (seal + open)."""
    from swarmpc.control.messages import PlanMessage
    from swarmpc.sim.auth import Signer, Verifier, new_key
    from swarmpc.sim.payload import body_bytes, parse_body, plan_body, wire_context

    ex1 = load_scenario(resolve_scenario_path("example1-circle-cgwo-v1"))
    names, h = ex1.uav_names, ex1.mpc.horizon
    ctx = wire_context("bench", names, h, ex1)
    state = np.array([0.0, 0.0, 0.1, 130.0])
    msgs = [PlanMessage(n, 5, state, np.full((h, 2), 0.01 * k)) for k, n in enumerate(names)]
    plan = plan_body("uav2", 5, msgs)
    control = {
        "uav": "uav2", "step": 5, "control": [0.1, 0.01], "plan": [[0.1, 0.01]] * h,
        "solved": True, "bits": 3, "cost": 12.5, "solve_time_s": 0.002, "evaluations": 5460,
        "trace": None, "counters": {"sent": 5, "received": 9}, "rejected": {},
    }  # fmt: skip
    key = new_key()
    rows = [
        "| payload | bytes signed | JSON + checks µs | signed: seal + open µs | added µs |",
        "| --- | --- | --- | --- | --- |",
    ]
    for kind, body, key_expr in (
        ("plan", plan, "swarmpc/bench/plan/uav2"),
        ("control", control, "swarmpc/bench/control/uav2"),
    ):
        signer, verifier = Signer(key, "bench", "uav2"), Verifier(key, ctx)
        plain_s, signed_s = [], []
        for _ in range(rounds):  # interleaved blocks; the fastest of each is the cost
            t0 = time.perf_counter()
            for _ in range(repeats):
                parse_body(body_bytes(body), kind, ctx)
            plain_s.append((time.perf_counter() - t0) / repeats * 1e6)
            t0 = time.perf_counter()
            for _ in range(repeats):
                data = signer.seal(kind, body)
                verifier.open(key_expr, data)
            signed_s.append((time.perf_counter() - t0) / repeats * 1e6)
        plain, signed = min(plain_s), min(signed_s)
        rows.append(
            f"| {kind} | {len(data)} | {plain:.1f} | {signed:.1f} | {signed - plain:.1f} |"
        )
    return rows


def _same(a: SimulationLog, b: SimulationLog) -> bool:
    return bool(
        np.array_equal(a.states, b.states)
        and np.array_equal(a.controls, b.controls)
        and np.array_equal(a.solved, b.solved)
    )


def message_rows(steps: int = 120) -> list[str]:
    path = resolve_scenario_path("example2-circle-case-a-v1")
    rows = [
        "| Example 2 Case A | steps | solves per UAV-step | plan payloads sent per UAV-step |"
        " bytes sent per UAV-step | new plans per UAV-step |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for label, extra in (
        ("event-triggered (as shipped)", []),
        ("every step", ["trigger.enabled=false"]),
    ):
        scenario = load_scenario(path, [f"simulation.steps={steps}", *extra])
        log = simulate(scenario)
        total = log.network["total"]  # type: ignore[index]
        uav_steps = steps * len(log.names)
        rows.append(
            f"| {label} | {steps} | {log.solved.sum() / uav_steps:.3f} |"
            f" {total['sent'] / uav_steps:.2f} | {total['sent_bytes'] / uav_steps:.0f} |"
            f" {total['new_plans'] / uav_steps:.3f} |"
        )
    return rows


def slot_errors(log: SimulationLog) -> np.ndarray:
    """Distance of every UAV from its formation slot, ``(T, A)`` m."""
    offsets = dict(log.scenario.formation.offsets_m)
    th = log.reference_heading[:, None]
    along = np.array([offsets[n][0] for n in log.names])[None]
    left = np.array([offsets[n][1] for n in log.names])[None]
    sx = log.reference[:, None, 0] + along * np.cos(th) - left * np.sin(th)
    sy = log.reference[:, None, 1] + along * np.sin(th) + left * np.cos(th)
    p = log.states[:-1]
    return np.hypot(p[..., 0] - sx, p[..., 1] - sy)


def fault_rows(transport: str = "zenoh") -> list[str]:
    from swarmpc.io.write import run_summary

    scenario = load_scenario(FAULT_SCENARIO)
    if transport == "zenoh":
        from swarmpc.sim.world import run_networked

        log, wall, _ = _timed(lambda s, p: run_networked(s, p), scenario)
    else:
        scenario = load_scenario(FAULT_SCENARIO, ["network.delay_ms=0", "network.jitter_ms=0"])
        log, wall, _ = _timed(lambda s, p: simulate(s, p), scenario)
    steps = log.steps
    err = slot_errors(log)[steps - steps // 4 :]
    pos = log.states[:, :, :2]
    a = len(log.names)
    dmin = min(
        float(np.hypot(*(pos[:, i] - pos[:, j]).T).min()) for i in range(a) for j in range(i + 1, a)
    )
    summary = run_summary(log)
    zones = summary["no_fly_zones"]
    net = log.network or {}
    total = net.get("total", {})
    lost_share = total["lost"] / max(1, total["lost"] + total["received"])
    return [
        f"- transport `{transport}`, wall {wall:.0f} s, {steps} steps;"
        f" events: {net.get('events', [])}",
        f"- NaN in states: {bool(np.isnan(log.states).any())}; zone violations:"
        f" {sum(z['violations'] for z in zones)}"  # type: ignore[index, union-attr]
        f" (min clearance {min(z['min_clearance_m'] for z in zones):.0f} m)",  # type: ignore[index, union-attr]
        f"- minimum pairwise distance over the run: {dmin:.0f} m",
        "- last quarter, max distance from slot per UAV (m): "
        + ", ".join(f"{n} {e:.1f}" for n, e in zip(log.names, err.max(axis=0), strict=True)),
        f"- plan payloads lost: {total['lost']} of {total['lost'] + total['received']}"
        f" ({lost_share:.0%}); late controls: {total['late_controls']};"
        f" down UAV-steps: {int((log.late == 2).sum())}",  # type: ignore[union-attr]
    ]


# A child process: the library call the CLI makes, with the time the world heard every agent's
# ``ready`` (start-up) and the time of each step; argv: scenario file, the parent's clock at
# the child's start (time.time()).
_STARTUP_CHILD = """
import json, sys, time
t0 = float(sys.argv[2])
from pathlib import Path
import swarmpc.sim.world as world
from swarmpc.config.load import load_scenario
stamps = {}
wait_ready = world._World.wait_ready
def timed(self, names):
    out = wait_ready(self, names)
    stamps.setdefault("ready_s", time.time() - t0)
    return out
world._World.wait_ready = timed
steps = []
log = world.run_networked(load_scenario(Path(sys.argv[1])),
                          lambda done, total: steps.append(time.time() - t0))
stamps.update(steps_s=steps, returned_s=time.time() - t0,
              late=int(log.network["total"]["late_controls"]))
print(json.dumps(stamps))
"""


def startup_rows(rounds: int = 5, n_uavs: int = 30, steps: int = 2) -> list[str]:
    """The whole networked command of ``n_uavs`` UAVs for ``steps`` steps, ``rounds`` times:
    wall time from command start to exit, start-up (until every agent said ready), time per
    step, and the median solve of the agents (CPU time) against the in-process run's."""
    from swarmpc.io.write import run_files

    scenario = parse_scenario(line_scenario(n_uavs, name=f"net-{n_uavs}", steps=steps))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    local_rows = _csv_rows(run_files(simulate(scenario))["trajectory.csv"])  # also warms up
    per_solve, per_solve_one = [], []
    for _ in range(rounds):
        log = simulate(scenario)
        per_solve.append(float(np.median(log.solve_time_s[log.solved])))
        # On one kernel thread, as each agent solves: the same work on equal threads.
        threads = kernel_threads()
        set_kernel_threads(1)
        try:
            log = simulate(scenario)
        finally:
            set_kernel_threads(threads)
        per_solve_one.append(float(np.median(log.solve_time_s[log.solved])))
    cli_wall, ready, step_s, returned, agent_solve, late, same = [], [], [], [], [], [], True
    with tempfile.TemporaryDirectory(prefix="bench-net-") as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(dump_scenario(scenario), encoding="utf-8")
        for k in range(rounds):
            out = Path(tmp) / f"out{k}"
            command = [sys.executable, "-m", "swarmpc", "-q", "run", str(path), "--out",
                       str(out), "--no-figures", "--transport", "zenoh"]  # fmt: skip
            t0 = time.perf_counter()
            done = subprocess.run(command, env=env, capture_output=True, timeout=600)
            cli_wall.append(time.perf_counter() - t0)
            if done.returncode not in (0, 3):
                raise RuntimeError(done.stderr.decode(errors="replace")[-500:])
            summary = json.loads((out / "summary.json").read_text())
            agent_solve.append(summary["timing"]["solve_time_median_s"] or float("nan"))
            late.append(summary["network"]["total"]["late_controls"])
            got = _csv_rows((out / "trajectory.csv").read_text())
            same = same and got == local_rows
            child = subprocess.run(
                [sys.executable, "-c", _STARTUP_CHILD, str(path), repr(time.time())],
                env=env, capture_output=True, timeout=600, check=True,
            )  # fmt: skip
            stamps = json.loads(child.stdout.decode().strip().splitlines()[-1])
            ready.append(stamps["ready_s"])
            step_s.append(float(np.median(np.diff([stamps["ready_s"], *stamps["steps_s"]]))))
            returned.append(stamps["returned_s"])
    local, net = float(np.median(per_solve)), float(np.median(agent_solve))
    local_one = float(np.median(per_solve_one))
    return [
        f"{n_uavs} UAVs line abreast (chain links), {steps} steps, default deadline (1 s);"
        f" {rounds} rounds, medians [min–max].",
        "",
        "| measure | value |",
        "| --- | --- |",
        f"| `swarmpc run ... --transport zenoh`, start to exit (s) | {spread(cli_wall).fmt()} |",
        f"| start-up: until the world heard every agent's ready (s) | {spread(ready).fmt()} |",
        f"| time per step, from ready (s) | {spread(step_s).fmt()} |",
        f"| library call, start to return (s) | {spread(returned).fmt()} |",
        f"| median solve per UAV-solve, agents (CPU ms) | {spread(agent_solve).fmt(3, 1e3)} |",
        f"| median solve per UAV-solve, in-process (ms) | {spread(per_solve).fmt(3, 1e3)} |",
        f"| ratio networked / in-process | {net / local:.2f} |",
        "| median solve per UAV-solve, in-process on one kernel thread, as each agent (ms) "
        f"| {spread(per_solve_one).fmt(3, 1e3)} |",
        f"| ratio networked / in-process on one kernel thread | {net / local_one:.2f} |",
        f"| late controls per run (of {n_uavs * steps}) | {spread(late).fmt()} |",
        f"| trajectory identical to in-process (every round) | {'yes' if same else 'NO'} |",
    ]


def _csv_rows(text: str) -> list[dict[str, str]]:
    import csv
    import io

    rows = list(csv.DictReader(io.StringIO(text)))
    for r in rows:
        r.pop("solve_time_s")
    return rows


SECTION = "## 6. Networked agents (`benchmarks/bench_network.py`)"
INTRO = (
    "Written by `python benchmarks/bench_network.py --part PART --write` (each part replaces its"
    " own subsection; `benchmarks/run.py` does not run it). Networked: `swarmpc run --transport"
    " zenoh` in the same process as a library call (`swarmpc.sim.world.run_networked`), one agent"
    " process per UAV on loopback, each on one kernel thread; in-process:"
    " `swarmpc.sim.loop.simulate`."
    " s/step is the median time between steps after the first; start-up is the rest of the wall"
    " time (agent processes importing, compiling and handshaking)."
)
TITLES = {
    "wall": "### 6a. Wall time, networked vs in-process (no faults)",
    "messages": "### 6b. Messages per UAV-step with and without event triggering (in-process)",
    "faults": "### 6c. Faults: 5-UAV chain, 30 % loss, 50 ± 20 ms delay, relay agent down 40-55 s",
    "auth": "### 6d. Signed payloads: what the MAC and the checks cost",
    "startup": "### 6e. Start-up: 30 agents, a whole 2-step run",
}


def write_section(part: str, lines: list[str], path: Path = HERE / "RESULTS.md") -> None:
    """Replace (or add) subsection ``part`` of section 6 of ``RESULTS.md``."""
    text = path.read_text(encoding="utf-8")
    if SECTION not in text:
        text = text.rstrip("\n") + f"\n\n{SECTION}\n\n{INTRO}\n"
    head, _, section = text.partition(SECTION)
    section, cut, tail = section.partition("\n## ")  # the sections after this one stay
    tail = cut.lstrip("\n") + tail if cut else ""
    blocks: dict[str, str] = {}
    for chunk in section.split("\n### ")[1:]:
        title = "### " + chunk.splitlines()[0]
        blocks[title] = "### " + chunk.rstrip("\n")
    info = machine_info()
    stamp = (
        f"Measured {info.get('date', '?')}, commit {info.get('commit', '?')},"
        f" load average when written {info.get('load', '?')} (2 cores, shared)."
    )
    blocks[TITLES[part]] = "\n".join([TITLES[part], "", stamp, "", *lines])
    ordered = [blocks[t] for t in TITLES.values() if t in blocks]
    body = head + SECTION + "\n\n" + INTRO + "\n\n" + "\n\n".join(ordered) + "\n"
    path.write_text(body + ("\n" + tail if tail else ""), encoding="utf-8")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--part", choices=("wall", "messages", "faults", "auth", "startup", "all"), default="all"
    )
    parser.add_argument("--rounds", type=int, default=5, help="startup: rounds (medians)")
    parser.add_argument("--write", action="store_true", help="write into RESULTS.md")
    args = parser.parse_args()
    info = machine_info()
    print(f"machine: {info.get('cpu', '?')}, {info.get('cores', '?')}, load {info.get('load')}")
    parts = {
        "wall": wall_rows,
        "messages": message_rows,
        "faults": lambda: [*fault_rows("zenoh"), "", *fault_rows("inprocess")],
        "auth": lambda: [*auth_rows(), "", *codec_rows()],
        "startup": lambda: startup_rows(args.rounds),
    }
    for part, rows in parts.items():
        if args.part in (part, "all"):
            lines = rows()
            print("\n".join(lines), "\n")
            if args.write:
                write_section(part, lines)


if __name__ == "__main__":
    main()
