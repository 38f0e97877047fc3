"""Fuzzing the scenario loader with structural mutations of a valid scenario (issue 6).

The seed is the shipped ``example1-circle-cgwo-v1.toml`` read with :mod:`tomllib`. Each case
applies one to four mutations anywhere in its tree: replace a value (wrong types, extreme,
negative, NaN and inf numbers, empty and nested lists, long and unicode strings, TOML dates),
delete a key, add an unknown key, empty a table or list, duplicate a list entry, turn a table
into a list (or back), or nudge a number. The property: :func:`swarmpc.config.load.parse_scenario`
returns a :class:`~swarmpc.config.load.Scenario` or raises :class:`~swarmpc.errors.SwarmpcError`
whose message has one to three lines. Nothing else may escape.

The suite runs a few hundred cases (``SWARMPC_FUZZ_EXAMPLES``, default 300). For the long run
recorded in ``docs/RELIABILITY.md``, run this file as a script, which tallies outcomes without
stopping at the first failure::

    python tests/test_fuzz_scenario.py 10000

Inputs that hit a bug already reported (see ``KNOWN_BUGS``) are left out of the generated cases
until the fix lands; each fixed bug keeps a regression test below.
"""

from __future__ import annotations

import copy
import datetime as dt
import math
import os
import sys
import tempfile
import tomllib
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from swarmpc.config.catalog import shipped_scenarios
from swarmpc.config.load import Scenario, load_scenario, parse_scenario
from swarmpc.errors import SwarmpcError

SEED_NAME = "example1-circle-cgwo-v1"
SEED: dict[str, Any] = tomllib.loads(shipped_scenarios()[SEED_NAME].read_text(encoding="utf-8"))
EXAMPLES = int(os.environ.get("SWARMPC_FUZZ_EXAMPLES", "300"))

# Bugs found by this fuzzer and not yet fixed; the generator avoids them until the fix lands.
# All three found so far are fixed (int-beyond-float, line-break-in-key, deep-negation).
KNOWN_BUGS: frozenset[str] = frozenset()

# Characters str.splitlines() breaks on.
_LINE_BREAKS = "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"


def _leaves(node: Any) -> Iterator[Any]:
    if isinstance(node, dict):
        for value in node.values():
            yield from _leaves(value)
    elif isinstance(node, list):
        for value in node:
            yield from _leaves(value)
    else:
        yield node


SEED_LEAVES = sorted({repr(v): v for v in _leaves(SEED)}.values(), key=repr)
SEED_KEYS = sorted(
    {k for node in (SEED, *SEED.values()) if isinstance(node, dict) for k in node}
    | {k for u in SEED["uav"] for k in u}
    | {"kind", "start_m", "links", "offsets_m", "safe_factor", "radius_m", "center_m", "pso",
       "gwo", "inertia", "rule", "enabled", "phase", "no_fly_zone", "max_interval_steps"}
)  # fmt: skip


# --- values --------------------------------------------------------------------------------

_max_int = 2**1023 if "int-beyond-float" in KNOWN_BUGS else 10**400
integers = st.one_of(
    st.integers(-10, 10),
    st.integers(-(2**63), 2**63 - 1),
    st.integers(-_max_int, _max_int),
    st.sampled_from([0, -1, 1, 3, 4, 2**31, 2**53 + 1, 2**63 - 1, -(2**63)]),
)
floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, 1e-300, 1e308, -1e308,
                     1.7976931348623157e308, 0.5, -0.5, 1.0 + 2**-52]),
)  # fmt: skip
_text_alphabet = st.characters(
    codec="utf-8",
    exclude_characters=_LINE_BREAKS if "line-break-in-key" in KNOWN_BUGS else None,
)
strings = st.one_of(
    st.text(max_size=30),
    st.text(alphabet=_text_alphabet, min_size=1, max_size=8),
    st.sampled_from(["", " ", "\t", "uav1", "uav2", "uav3", "uav4", "UAV1", "cgwo", "pso", "gwo",
                     "adam", "circle", "line", "spiral", "euler", "rk4", "logistic", "E2 | E7",
                     "E2 | | E9", "()", "ünïcödé ✈ 无人机", "\u202e\u200b", "\x00", "a\nb"]),
    st.integers(1, 20_000).map(lambda n: "x" * n),
    st.builds(lambda s, n: s * n, st.text(min_size=1, max_size=3), st.integers(1, 3_000)),
)  # fmt: skip
_rule_tokens = ["E1", "E2", "E3", "E4", "E5", "E6", "E7", "E8", "E0", "no_fly", "tracking",
                "distance", "angle", "cost_change", "max_interval", "neighbour_state", "and",
                "or", "not", "|", "&", "!", "(", ")", "||", "&&", "==", "1", "True",
                "é"]  # fmt: skip
_max_bang = 500 if "deep-negation" in KNOWN_BUGS else 5_000
rules = st.one_of(
    st.lists(st.sampled_from(_rule_tokens), max_size=25).map(" ".join),
    st.lists(st.sampled_from(_rule_tokens), max_size=25).map("".join),
    st.builds(lambda t, n: t * n + "E2",
              st.sampled_from(["(", "!", "E1 | ", "E1 & ", "!(", "( "]), st.integers(0, _max_bang)),
)  # fmt: skip
dates = st.one_of(st.dates(), st.times(), st.datetimes())
scalars = st.one_of(st.booleans(), integers, floats, strings, dates, st.none())


def _nested(children: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    return st.one_of(
        st.lists(children, max_size=5),
        st.dictionaries(st.text(max_size=6), children, max_size=4),
    )


values = st.one_of(
    scalars,
    rules,
    st.sampled_from(SEED_LEAVES),
    st.builds(list),
    st.builds(dict),
    st.lists(st.one_of(integers, floats), min_size=0, max_size=4),
    st.lists(strings, max_size=3),
    st.recursive(scalars, _nested, max_leaves=12),
)
keys = st.one_of(
    st.sampled_from(SEED_KEYS),
    st.text(alphabet=_text_alphabet, max_size=12),
    st.integers(1, 10_000).map(lambda n: "k" * n),
    st.sampled_from(["", " ", "dt", "step", "uavs", "Name", "seed ", "ünï", "solver.cgwo"]),
    st.lists(st.sampled_from(["a", "é", "\t", " ", *_LINE_BREAKS]), min_size=1, max_size=12)
    .map("".join)
    .filter(lambda k: "line-break-in-key" not in KNOWN_BUGS or not set(k) & set(_LINE_BREAKS)),
)


# --- mutations -----------------------------------------------------------------------------

TreePath = tuple[Any, ...]


def _paths(node: Any, prefix: TreePath = ()) -> Iterator[TreePath]:
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, (*prefix, index))


def _get(root: Any, path: TreePath) -> Any:
    for part in path:
        root = root[part]
    return root


MUTATIONS = ("replace", "replace", "delete", "add_key", "empty", "duplicate", "retype", "nudge")


@st.composite
def mutated_scenarios(draw: st.DrawFn) -> dict[str, Any]:
    """The seed scenario with one to four structural mutations."""
    data: Any = copy.deepcopy(SEED)
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(data))
        path = draw(st.sampled_from(paths))
        node = _get(data, path)
        parent: Any = _get(data, path[:-1]) if path else None
        kind = draw(st.sampled_from(MUTATIONS))
        if kind == "replace" and path:
            value = draw(rules) if path[-1] == "rule" and draw(st.booleans()) else draw(values)
            parent[path[-1]] = value
        elif kind == "delete" and path:
            del parent[path[-1]]
        elif kind == "add_key" and isinstance(node, dict):
            node[draw(keys)] = draw(values)
        elif kind == "empty" and isinstance(node, dict | list):
            node.clear()
        elif kind == "duplicate" and isinstance(node, list) and node:
            node.append(copy.deepcopy(node[draw(st.integers(0, len(node) - 1))]))
        elif kind == "retype" and path and isinstance(node, dict):
            parent[path[-1]] = [copy.deepcopy(v) for v in node.values()]
        elif kind == "retype" and path and isinstance(node, list):
            parent[path[-1]] = {str(i): copy.deepcopy(v) for i, v in enumerate(node)}
        elif kind == "nudge" and path and isinstance(node, bool):
            parent[path[-1]] = not node
        elif kind == "nudge" and path and isinstance(node, int):
            parent[path[-1]] = draw(st.sampled_from([-node, 0, node - 1, node + 1, node * 10**6]))
        elif kind == "nudge" and path and isinstance(node, float):
            factor = draw(st.sampled_from([-1.0, 0.0, 1e-9, 0.999999, 1.000001, 1e6, 1e300]))
            parent[path[-1]] = node * factor
        elif path:
            parent[path[-1]] = draw(values)
    return data


def outcome(data: Any) -> str:
    """``"loaded"``, ``"rejected"`` (SwarmpcError with a 1-3 line message) or what went wrong."""
    try:
        scenario = parse_scenario(data)
    except SwarmpcError as error:
        lines = str(error).splitlines()
        if not 1 <= len(lines) <= 3 or not str(error).strip():
            return f"bad message ({len(lines)} lines)"
        return "rejected"
    except BaseException as error:  # the property under test: nothing else escapes
        return f"{type(error).__name__}: {str(error)[:80]}"
    return "loaded" if isinstance(scenario, Scenario) else f"returned {type(scenario).__name__}"


def test_seed_loads() -> None:
    assert isinstance(parse_scenario(copy.deepcopy(SEED)), Scenario)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize="SWARMPC_FUZZ_EXAMPLES" not in os.environ,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(mutated_scenarios())
def test_parse_scenario_loads_or_raises_a_short_swarmpc_error(data: dict[str, Any]) -> None:
    assert outcome(data) in ("loaded", "rejected")


SEED_BYTES = shipped_scenarios()[SEED_NAME].read_bytes()
_SNIPPETS = [b"[", b"]", b"[[", b"]]", b"=", b'"', b"'", b"\\", b"\n", b"#", b"{", b"}", b",",
             b"nan", b"inf", b"-", b"1e999", b"0x", b"true", b"\xff", b"\xc3", b"\x00", b"\r\n",
             b"[uav]\n", b"[[uav]]\n", b"name = 1\n", b"\xef\xbb\xbf"]  # fmt: skip


@st.composite
def mutated_texts(draw: st.DrawFn) -> bytes:
    """The seed file's bytes with one to three edits: cut, insert, duplicate or drop lines."""
    text = SEED_BYTES
    for _ in range(draw(st.integers(1, 3))):
        at = draw(st.integers(0, len(text)))
        kind = draw(st.sampled_from(["cut", "insert", "duplicate line", "drop line", "truncate"]))
        if kind == "cut":
            text = text[:at] + text[at + draw(st.integers(1, 40)) :]
        elif kind == "insert":
            piece = draw(st.sampled_from(_SNIPPETS) | st.binary(max_size=8))
            text = text[:at] + piece + text[at:]
        elif kind == "truncate":
            text = text[:at]
        else:
            lines = text.splitlines(keepends=True)
            if lines:
                k = draw(st.integers(0, len(lines) - 1))
                extra = [lines[k]] if kind == "duplicate line" else []
                text = b"".join(lines[:k] + extra + lines[k + 1 :])
    return text


@settings(max_examples=max(EXAMPLES // 3, 50), deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(mutated_texts())
def test_load_scenario_takes_any_bytes(text: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scenario.toml"
        path.write_bytes(text)
        try:
            scenario = load_scenario(path)
        except SwarmpcError as error:
            assert 1 <= len(str(error).splitlines()) <= 3, str(error)
        else:
            assert isinstance(scenario, Scenario)


# --- bugs found by the fuzzer (regression tests of the fixes) ---------


def _seed() -> dict[str, Any]:
    return copy.deepcopy(SEED)


@pytest.mark.parametrize(
    "where",
    ["heading", "position", "dt", "limits", "cgwo"],
)
def test_int_beyond_float_range_is_a_scenario_error(where: str) -> None:
    data = _seed()
    huge = 10**400  # TOML integers are unbounded in tomllib, and --set reads them too
    if where == "heading":
        data["uav"][0]["heading_deg"] = huge
    elif where == "position":
        data["uav"][0]["position_m"] = [huge, 0]
    elif where == "dt":
        data["simulation"]["dt_s"] = huge
    elif where == "limits":
        data["limits"]["speed_mps"] = [80, huge]
    else:
        data["solver"]["cgwo"]["greedy_threshold"] = huge
    assert outcome(data) == "rejected"


def test_unknown_key_with_line_breaks_gives_a_short_message() -> None:
    data = _seed()
    data["simulation"]["a\nb\nc\nd\ne"] = 1
    assert outcome(data) == "rejected"


def test_many_negations_in_a_rule_are_handled() -> None:
    data = _seed()
    data["trigger"] = {"enabled": True, "rule": "!" * 5000 + "E2"}
    assert outcome(data) in ("loaded", "rejected")


# --- long run as a script ------------------------------------------------------------------


def tally(examples: int) -> Counter[str]:
    """Outcomes of ``examples`` generated cases (no shrinking, no stop at the first failure)."""
    counts: Counter[str] = Counter()

    @settings(
        max_examples=examples,
        deadline=None,
        database=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(mutated_scenarios())
    def run(data: dict[str, Any]) -> None:
        counts[outcome(data)] += 1

    run()
    return counts


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    started = dt.datetime.now()
    result = tally(n)
    elapsed = (dt.datetime.now() - started).total_seconds()
    total = sum(result.values())
    excluded = ", ".join(sorted(KNOWN_BUGS)) or "none"
    print(f"{total} cases in {elapsed:.0f} s (known bugs excluded: {excluded})")
    for name, count in result.most_common():
        print(f"{count:8d}  {name}")
    sys.exit(0 if set(result) <= {"loaded", "rejected"} else 1)
