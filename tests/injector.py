"""An attacker's Zenoh peer for tests/test_injector.py (run as its own process, loopback only).

It connects to a run's endpoint as any process on the machine could (the endpoint and run id
are on every agent's command line), records the run's payloads for a while, then publishes every
kind of forgery once or in a bounded flood, and writes what it sent to ``--report`` as JSON:
``{"sent": [[key_expr, reason_expected, count], ...], "seconds": s}``. Every publisher is
reliable with blocking congestion control, so nothing it sends is lost on the way. It never
runs longer than ``--max-seconds``.

Without the run key it can only forge payloads (refused as ``mac``, or ``frame`` in the old
unsigned format), replay recorded ones (``replay``), send oversized ones (``oversized``) or,
as a second run with its own key, sign payloads of another run (``run``, ``mac``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

import zenoh

from swarmpc.sim.auth import Signer, new_key
from swarmpc.sim.payload import body_bytes, header
from swarmpc.sim.zenoh_transport import zenoh_config

HELLO_FLOOD = 3000
REPEAT = 20


def _forged(run: str, kind: str, sender: str, body: dict) -> bytes:
    """A well-formed signed-looking payload with a MAC made up without the key."""
    data = header(run, kind, sender, time.time_ns()) + b"\n" + body_bytes(body)
    return data + os.urandom(32)


def _old_format(run: str, kind: str, body: dict) -> bytes:
    """The unsigned JSON payload of the earlier wire format."""
    return json.dumps({"version": 1, "run": run, "kind": kind, **body}).encode()


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--connect", required=True)
    p.add_argument("--run", required=True)
    p.add_argument("--report", required=True)
    p.add_argument("--max-seconds", type=float, default=30.0)
    args = p.parse_args()
    start = time.monotonic()
    deadline = start + args.max_seconds
    run = args.run
    session = zenoh.open(zenoh_config(["tcp/127.0.0.1:0"], [args.connect]))
    recorded: list[tuple[str, bytes]] = []
    lock = threading.Lock()

    def on_sample(sample: zenoh.Sample) -> None:
        with lock:
            if len(recorded) < 100_000:
                recorded.append((str(sample.key_expr), bytes(sample.payload.to_bytes())))

    sub = session.declare_subscriber(f"swarmpc/{run}/**", on_sample)
    pubs: dict[str, zenoh.Publisher] = {}
    sent: dict[tuple[str, str], int] = {}

    def put(key: str, data: bytes, reason: str) -> None:
        pub = pubs.get(key)
        if pub is None:
            pub = pubs[key] = session.declare_publisher(
                key,
                congestion_control=zenoh.CongestionControl.BLOCK,
                reliability=zenoh.Reliability.RELIABLE,
            )
        pub.put(data)
        sent[(key, reason)] = sent.get((key, reason), 0) + 1

    try:
        # 1. Wait until the run is stepping (a control of every UAV seen) and every peer (the
        # world and three agents) is connected to us directly.
        while time.monotonic() < deadline:
            with lock:
                seen = {k.rsplit("/", 1)[1] for k, _ in recorded if "/control/" in k}
            if len(seen) >= 3 and len(list(session.info.peers_zid())) >= 4:
                break
            time.sleep(0.05)
        else:
            raise SystemExit("the run did not start, or its peers were not reachable")
        time.sleep(0.5)  # record a little more; these are replayed below
        with lock:
            replays = [(k, d) for k, d in recorded if "/hello/" not in k][:300]
        s = f"swarmpc/{run}"
        began = time.monotonic()
        # 2. Forgeries of every kind, as in the report that asked for authentication.
        for _ in range(REPEAT):
            put(f"{s}/stop", _forged(run, "stop", "world", {"uav": "world"}), "mac")
            put(f"{s}/stop", _old_format(run, "stop", {"uav": "world"}), "frame")
            control = {
                "uav": "uav1", "step": 0, "control": [5.0, 0.1], "plan": [[5.0, 0.1]],
                "solved": True, "bits": 1, "cost": 1.0, "solve_time_s": 0.0,
                "evaluations": 1, "trace": None, "counters": {}, "rejected": {},
            }  # fmt: skip
            put(f"{s}/control/uav1", _forged(run, "control", "uav1", control), "mac")
            huge = {**control, "control": [1e308, 1e308], "plan": [[1e308, 1e308]]}
            put(f"{s}/control/uav1", _forged(run, "control", "uav1", huge), "mac")
            put(f"{s}/control/uav1", _old_format(run, "control", huge), "frame")
            messages = [
                {"sender": n, "step": 0, "state": [0.0, y, 0.0, 130.0], "controls": [[0, 0]] * 10}
                for n, y in (("uav2", 5e4), ("uav3", -5e4))
            ]
            plan = {"from": "uav1", "step": 0, "messages": messages}
            put(f"{s}/plan/uav1", _forged(run, "plan", "uav1", plan), "mac")
            state = {"uav": "uav2", "step": 1500, "state": [1e300, 1e300, 0.0, 130.0]}
            state.update(applied=[0.0, 0.0], alive=["uav1", "uav2", "uav3"])
            put(f"{s}/state/uav2", _forged(run, "state", "world", state), "mac")
            put(f"{s}/state/uav2", _old_format(run, "state", state), "frame")
            put(f"{s}/plan/uav1", b"[" + b" " * 70_000 + b"]", "oversized")
        # 3. A hello flood asking every agent to answer.
        for k in range(HELLO_FLOOD):
            who = f"uav{1 + k % 3}"
            body = {"uav": who, "ask": True}
            put(f"{s}/hello/{who}", _forged(run, "hello", who, body), "mac")
        # 4. Replays of recorded, genuinely signed payloads.
        for key, data in replays:
            put(key, data, "replay")
        # 5. A second run with its own key on the same endpoint: its own traffic, its payloads
        # put on this run's key expressions, and payloads claiming this run's id.
        other = new_key()
        world2 = Signer(other, "t2", "world")
        put("swarmpc/t2/stop", world2.seal("stop", {"uav": "world"}), "none")
        for _ in range(REPEAT):
            put(f"{s}/stop", world2.seal("stop", {"uav": "world"}), "run")
            put(f"{s}/state/uav2", world2.seal("state", {**state, "step": 3}), "run")
        claims = Signer(other, run, "world")
        for _ in range(REPEAT):
            put(f"{s}/stop", claims.seal("stop", {"uav": "world"}), "mac")
        inject_seconds = time.monotonic() - began
        if time.monotonic() > deadline:
            raise SystemExit("took longer than --max-seconds")
    finally:
        for pub in pubs.values():
            pub.undeclare()
        sub.undeclare()
        time.sleep(0.2)  # let the last puts leave before the session closes
        session.close()
    report = {
        "sent": [[k, r, n] for (k, r), n in sorted(sent.items())],
        "replays": len(replays),
        "seconds": time.monotonic() - start,
        "inject_seconds": inject_seconds,
    }
    with open(args.report, "w", encoding="utf-8") as handle:
        json.dump(report, handle)
    return 0


if __name__ == "__main__":
    sys.exit(main())
