"""Tests of the trigger-rule parser (SPEC section 6)."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmpc.control.rules import (
    CONDITIONS,
    LABEL_OF_NAME,
    NAME_OF_LABEL,
    Rule,
    RuleError,
    parse_rule,
)
from swarmpc.errors import ScenarioError, SwarmpcError

LABELS = [label for label, _ in CONDITIONS]


def all_assignments(labels):
    """Every True/False assignment of ``labels``, as dicts."""
    labels = sorted(labels)
    for values in itertools.product((False, True), repeat=len(labels)):
        yield dict(zip(labels, values, strict=True))


def test_conditions_table():
    assert [label for label, _ in CONDITIONS] == [f"E{i}" for i in range(1, 9)]
    assert [name for _, name in CONDITIONS] == [
        "no_fly",
        "tracking",
        "neighbour_state",
        "distance",
        "angle",
        "cost_change",
        "max_interval",
        "conflict",
    ]
    assert LABEL_OF_NAME["tracking"] == "E2"
    assert NAME_OF_LABEL["E7"] == "max_interval"


def test_and_binds_tighter_than_or():
    rule = parse_rule("E1 | E2 & E3")
    for f in all_assignments(rule.labels):
        assert rule.evaluate(f) == (f["E1"] or (f["E2"] and f["E3"]))
    assert str(rule) == "E1 | E2 & E3"


def test_not_binds_tighter_than_and():
    rule = parse_rule("!E1 & E2")
    for f in all_assignments(rule.labels):
        assert rule.evaluate(f) == ((not f["E1"]) and f["E2"])


def test_negation_and_double_negation():
    single = parse_rule("!E4")
    double = parse_rule("!!E4")
    assert single.evaluate({"E4": True}) is False
    assert single.evaluate({"E4": False}) is True
    assert double.evaluate({"E4": True}) is True
    assert double.evaluate({"E4": False}) is False
    assert str(double) == "!!E4"


def test_parentheses_override_precedence():
    rule = parse_rule("(E1 | E2) & E3")
    for f in all_assignments(rule.labels):
        assert rule.evaluate(f) == ((f["E1"] or f["E2"]) and f["E3"])
    assert str(rule) == "(E1 | E2) & E3"
    assert str(parse_rule("!(E1 & E2)")) == "!(E1 & E2)"


def test_names_and_labels_mix_case_insensitively():
    rule = parse_rule("no_fly|(COST_CHANGE&(e2 | Distance|E5))|max_interval")
    assert rule.labels == frozenset({"E1", "E6", "E2", "E4", "E5", "E7"})
    assert str(rule) == "E1 | E6 & (E2 | E4 | E5) | E7"
    assert rule == parse_rule("no_fly|(COST_CHANGE&(e2 | Distance|E5))|max_interval")


def test_paper_rules():
    example2 = parse_rule("E2 | E3 | E4 | E7")
    assert example2.labels == frozenset({"E2", "E3", "E4", "E7"})
    example3 = parse_rule("E1 | (E6 & (E2 | E4 | E5)) | E7")
    base = dict.fromkeys(LABELS, False)
    assert example3.evaluate({**base, "E6": True}) is False
    assert example3.evaluate({**base, "E6": True, "E5": True}) is True
    assert example3.evaluate({**base, "E2": True}) is False
    assert example3.evaluate({**base, "E7": True}) is True


def test_whitespace_is_free():
    assert parse_rule("  E1\t|\nE2  ") == parse_rule("  E1\t|\nE2  ")
    assert str(parse_rule("  E1\t|\nE2  ")) == "E1 | E2"


def test_labels_only_lists_used_conditions():
    assert parse_rule("E7").labels == frozenset({"E7"})


def test_evaluate_ignores_extra_labels_and_rejects_missing_ones():
    rule = parse_rule("E2 & E3")
    assert rule.evaluate({**dict.fromkeys(LABELS, True)}) is True
    with pytest.raises(KeyError, match="E3"):
        rule.evaluate({"E2": True})


def test_rule_is_frozen_and_hashable():
    rule = parse_rule("E1")
    with pytest.raises(AttributeError):
        rule.text = "E2"  # type: ignore[misc]
    assert hash(rule) == hash(parse_rule("E1"))
    assert isinstance(rule, Rule)


def _error(text: str) -> RuleError:
    with pytest.raises(RuleError) as info:
        parse_rule(text, field="trigger.rule")
    error = info.value
    assert isinstance(error, SwarmpcError)
    assert isinstance(error, ScenarioError)
    assert error.field == "trigger.rule"
    lines = str(error).splitlines()
    assert 1 <= len(lines) <= 3
    assert lines[0].startswith("trigger.rule: ")
    if error.column is not None:
        # The caret sits under the failing column of the echoed rule.
        assert len(lines) == 3
        assert lines[2].index("^") - 2 == error.column - 1
        assert lines[1][2:] == text
    return error


def test_error_unknown_condition_shows_caret():
    error = _error("E2 | E9")
    assert str(error).splitlines() == [
        "trigger.rule: unknown condition 'E9' at column 6, expected E1..E8 or a name "
        "(no_fly, tracking, neighbour_state, distance, angle, cost_change, max_interval, "
        "conflict)",
        "  E2 | E9",
        "       ^",
    ]
    assert error.column == 6


def test_error_unknown_name():
    error = _error("tracking | speed")
    assert "unknown condition 'speed'" in str(error)
    assert error.column == 12


@pytest.mark.parametrize("text", ["", "   ", "\t\n"])
def test_error_empty(text):
    error = _error(text)
    assert "empty rule" in str(error)
    assert len(str(error).splitlines()) == 1


@pytest.mark.parametrize(
    ("text", "column"),
    [("E1 |", 5), ("E1 & ", 6), ("| E1", 1), ("E1 | & E2", 6), ("!", 2), ("E1 & !", 7)],
)
def test_error_dangling_operator(text, column):
    error = _error(text)
    assert "expected a condition" in str(error)
    assert error.column == column


def test_error_doubled_operator():
    error = _error("E1 || E2")
    assert "after '|', got '|'" in str(error)
    assert error.column == 5


@pytest.mark.parametrize(("text", "column"), [("(E1 | E2", 1), ("((E1) | E2", 1), ("E1 & (E2", 6)])
def test_error_unclosed_parenthesis(text, column):
    error = _error(text)
    assert "unclosed '('" in str(error)
    assert error.column == column


@pytest.mark.parametrize(("text", "column"), [("E1)", 3), ("(E1 | E2))", 10)])
def test_error_unmatched_parenthesis(text, column):
    error = _error(text)
    assert "unmatched ')'" in str(error)
    assert error.column == column


def test_error_empty_parentheses():
    error = _error("E1 | ()")
    assert "got ')'" in str(error)
    assert error.column == 7


@pytest.mark.parametrize(("text", "column"), [("E1 E2", 4), ("(E1 | E2) E3", 11)])
def test_error_trailing_garbage(text, column):
    error = _error(text)
    assert "expected '|', '&' or end of rule" in str(error)
    assert error.column == column


def test_error_inside_parentheses_missing_operator():
    error = _error("(E1 E2)")
    assert "expected '|', '&' or ')'" in str(error)
    assert error.column == 5


@pytest.mark.parametrize(("text", "column"), [("E1 + E2", 4), ("E1 | E2;", 8), ("E1 ^ E2", 4)])
def test_error_bad_character(text, column):
    error = _error(text)
    assert "unexpected character" in str(error)
    assert error.column == column


@pytest.mark.parametrize(("text", "op"), [("E1 or E2", "|"), ("not E1", "!"), ("E1 and E2", "&")])
def test_error_word_operators_get_a_hint(text, op):
    assert f"write {op!r}" in str(_error(text))


def test_error_long_rule_is_windowed():
    text = " | ".join(["E1"] * 40) + " | E9"
    with pytest.raises(RuleError) as info:
        parse_rule(text)
    lines = str(info.value).splitlines()
    assert len(lines) == 3
    assert all(len(line) < 200 for line in lines)
    assert lines[1][lines[2].index("^") : lines[2].index("^") + 2] == "E9"


def test_error_deep_nesting_is_an_error_not_a_crash():
    with pytest.raises(RuleError, match="nested deeper"):
        parse_rule("(" * 500 + "E1" + ")" * 500)


def test_non_string_rule():
    with pytest.raises(ScenarioError, match="expected a string"):
        parse_rule(3)  # type: ignore[arg-type]


# --- property test: evaluate agrees with Python on random expressions -------------------------

leaves = st.sampled_from(LABELS).map(lambda label: ("cond", label))


def _extend(children):
    return st.one_of(
        children.map(lambda child: ("not", child)),
        st.tuples(st.just("and"), st.lists(children, min_size=2, max_size=3)),
        st.tuples(st.just("or"), st.lists(children, min_size=2, max_size=3)),
    )


trees = st.recursive(leaves, _extend, max_leaves=12)
PRECEDENCE = {"or": 1, "and": 2, "not": 3, "cond": 4}


def render(tree, draw_style):
    """Render ``tree`` as rule text with minimal parentheses and random spelling/spacing.

    Returns the rule text and the same expression as Python source over a dict ``f``.
    """
    kind = tree[0]
    space = draw_style(st.sampled_from(["", " ", "  "]))
    if kind == "cond":
        label = tree[1]
        spelling = draw_style(
            st.sampled_from(
                [label, label.lower(), NAME_OF_LABEL[label], NAME_OF_LABEL[label].upper()]
            )
        )
        text, python = spelling, f"f[{label!r}]"
    elif kind == "not":
        inner_text, inner_py = render(tree[1], draw_style)
        if PRECEDENCE[tree[1][0]] < PRECEDENCE["not"]:
            inner_text, inner_py = f"({inner_text})", f"({inner_py})"
        text, python = f"!{space}{inner_text}", f"(not {inner_py})"
    else:
        parts = []
        pys = []
        for child in tree[1]:
            child_text, child_py = render(child, draw_style)
            if PRECEDENCE[child[0]] < PRECEDENCE[kind] or draw_style(st.booleans()):
                child_text, child_py = f"({space}{child_text}{space})", f"({child_py})"
            parts.append(child_text)
            pys.append(child_py)
        symbol = "|" if kind == "or" else "&"
        text = f"{space}{symbol}{space}".join(parts)
        python = f" {kind} ".join(pys)
    return text, python


@settings(max_examples=200, deadline=None)
@given(
    tree=trees,
    data=st.data(),
    bits=st.lists(st.booleans(), min_size=len(LABELS), max_size=len(LABELS)),
)
def test_evaluate_matches_python(tree, data, bits):
    text, python = render(tree, data.draw)
    rule = parse_rule(text)
    fired = dict(zip(LABELS, bits, strict=True))
    # Test oracle over text built above; Python's not/and/or share the precedence of !, &, |.
    expected = eval(python, {"__builtins__": {}}, {"f": fired})
    assert rule.evaluate(fired) is expected
    # The canonical form parses back to the same tree.
    canonical = parse_rule(str(rule))
    assert canonical.tree == rule.tree
    assert str(canonical) == str(rule)
