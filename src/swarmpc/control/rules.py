"""Boolean rules over the event-trigger conditions E1..E7 (docs/method.md).

A rule such as ``E1 | (E6 & (E2 | E4 | E5)) | E7`` says when a UAV re-solves. It is parsed by a
small recursive-descent parser (never ``eval``) with the grammar::

    expr := or
    or   := and ('|' and)*
    and  := not ('&' not)*
    not  := '!' not | atom
    atom := LABEL | NAME | '(' expr ')'

so ``!`` binds tighter than ``&``, which binds tighter than ``|``. Labels (``E2``) and names
(``tracking``) are case-insensitive and may be mixed; whitespace is free.

Examples
--------
>>> rule = parse_rule("E1 | tracking & !e3")
>>> str(rule)
'E1 | E2 & !E3'
>>> rule.evaluate({"E1": False, "E2": True, "E3": False})
True
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from swarmpc.errors import ScenarioError, SwarmpcError

__all__ = [
    "CONDITIONS",
    "LABELS",
    "LABEL_OF_NAME",
    "NAME_OF_LABEL",
    "Rule",
    "RuleError",
    "bits_of_labels",
    "labels_of_bits",
    "parse_rule",
]

CONDITIONS: tuple[tuple[str, str], ...] = (
    ("E1", "no_fly"),
    ("E2", "tracking"),
    ("E3", "neighbour_state"),
    ("E4", "distance"),
    ("E5", "angle"),
    ("E6", "cost_change"),
    ("E7", "max_interval"),
    ("E8", "conflict"),
)
"""(label, name) of every trigger condition, in label order."""

LABELS: tuple[str, ...] = tuple(label for label, _ in CONDITIONS)
"""The labels E1.. in order: bit i of a trigger mask is condition ``LABELS[i]``."""
LABEL_OF_NAME: dict[str, str] = {name: label for label, name in CONDITIONS}
NAME_OF_LABEL: dict[str, str] = {label: name for label, name in CONDITIONS}

# Identifiers accepted in a rule, lower-cased, mapped to their label.
_LOOKUP: dict[str, str] = {
    **{label.lower(): label for label, _ in CONDITIONS},
    **{name.lower(): label for label, name in CONDITIONS},
}
_KNOWN = "E1..E8 or a name (" + ", ".join(name for _, name in CONDITIONS) + ")"
_WORD_OPERATORS = {"and": "&", "or": "|", "not": "!"}
# Parentheses deeper than this are certainly a mistake and would exhaust the recursion limit.
_MAX_DEPTH = 64
_WINDOW = 70


def bits_of_labels(labels: tuple[str, ...]) -> int:
    """Condition labels → bit mask (bit i for ``LABELS[i]``)."""
    return sum(1 << LABELS.index(label) for label in labels)


def labels_of_bits(bits: int) -> tuple[str, ...]:
    """Bit mask → condition labels in ``LABELS`` order."""
    return tuple(label for i, label in enumerate(LABELS) if bits >> i & 1)


class RuleError(ScenarioError):
    """A trigger rule that does not parse.

    It is a :class:`~swarmpc.errors.ScenarioError` (and so a
    :class:`~swarmpc.errors.SwarmpcError`) whose message shows the rule with a caret under the
    failing position, e.g.::

        trigger.rule: unknown condition 'E9' at column 6, expected E1..E7 or a name (...)
          E2 | E9
               ^

    Attributes
    ----------
    field : str
        Dotted field the rule came from.
    value : str
        The rule text.
    reason : str
        What went wrong, without the position.
    column : int or None
        1-based column of the failing position (``None`` for an empty rule).
    """

    def __init__(self, field: str, text: str, reason: str, column: int | None) -> None:
        self.field = field
        self.value = text
        self.expected = reason
        self.reason = reason
        self.column = column
        if column is None:
            message = f"{field}: {reason}"
        else:
            shown, caret = _excerpt(text, column - 1)
            message = f"{field}: {reason}\n  {shown}\n  {' ' * caret}^"
        SwarmpcError.__init__(self, message)


def _excerpt(text: str, index: int) -> tuple[str, int]:
    """Return a one-line window of ``text`` around ``index`` and the caret offset in it."""
    flat = "".join(" " if ch.isspace() else ch for ch in text)
    if len(flat) <= _WINDOW:
        return flat, index
    start = max(0, min(index - _WINDOW // 2, len(flat) - _WINDOW))
    shown = flat[start : start + _WINDOW]
    caret = index - start
    if start > 0:
        shown, caret = "..." + shown, caret + 3
    if start + _WINDOW < len(flat):
        shown += "..."
    return shown, caret


# --- syntax tree -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Cond:
    label: str


@dataclass(frozen=True, slots=True)
class _Not:
    operand: _Node


@dataclass(frozen=True, slots=True)
class _And:
    operands: tuple[_Node, ...]


@dataclass(frozen=True, slots=True)
class _Or:
    operands: tuple[_Node, ...]


_Node = _Cond | _Not | _And | _Or


def _evaluate(node: _Node, fired: Mapping[str, bool]) -> bool:
    if isinstance(node, _Cond):
        return bool(fired[node.label])
    if isinstance(node, _Not):
        return not _evaluate(node.operand, fired)
    if isinstance(node, _And):
        return all(_evaluate(child, fired) for child in node.operands)
    return any(_evaluate(child, fired) for child in node.operands)


def _render(node: _Node) -> str:
    if isinstance(node, _Cond):
        return node.label
    if isinstance(node, _Not):
        inner = _render(node.operand)
        return "!" + (f"({inner})" if isinstance(node.operand, _And | _Or) else inner)
    if isinstance(node, _And):
        return " & ".join(
            f"({_render(child)})" if isinstance(child, _Or) else _render(child)
            for child in node.operands
        )
    return " | ".join(_render(child) for child in node.operands)


def _labels(node: _Node) -> frozenset[str]:
    if isinstance(node, _Cond):
        return frozenset((node.label,))
    if isinstance(node, _Not):
        return _labels(node.operand)
    return frozenset().union(*(_labels(child) for child in node.operands))


@dataclass(frozen=True, slots=True)
class Rule:
    """A parsed trigger rule; build it with :func:`parse_rule`.

    Attributes
    ----------
    text : str
        The rule as written.
    labels : frozenset of str
        Labels (``"E1"`` .. ``"E7"``) of the conditions the rule uses.
    tree
        The syntax tree (internal).
    """

    text: str
    labels: frozenset[str]
    tree: _Node = field(repr=False)

    def evaluate(self, fired: Mapping[str, bool]) -> bool:
        """Whether the rule holds for the given condition outcomes.

        Parameters
        ----------
        fired
            Label -> whether that condition fired. It must hold every label in
            :attr:`labels`; other labels are ignored.

        Returns
        -------
        bool
            The value of the rule.

        Raises
        ------
        KeyError
            If a label the rule uses is missing from ``fired``.
        """
        missing = self.labels.difference(fired.keys())
        if missing:
            raise KeyError(f"rule {self.text!r} needs conditions {sorted(missing)}")
        return _evaluate(self.tree, fired)

    def __str__(self) -> str:
        """Canonical form: upper-case labels, single spaces, only the necessary parentheses."""
        return _render(self.tree)


# --- parser ------------------------------------------------------------------------------------

_Token = tuple[str, str, int]  # (kind, text, 0-based position); kind is "id", an operator or "end"


def _tokenize(text: str, field: str) -> list[_Token]:
    tokens: list[_Token] = []
    i = 0
    while i < len(text):
        ch = text[i]
        if ch.isspace():
            i += 1
        elif ch in "|&!()":
            tokens.append((ch, ch, i))
            i += 1
        elif ch.isalnum() or ch == "_":
            start = i
            while i < len(text) and (text[i].isalnum() or text[i] == "_"):
                i += 1
            tokens.append(("id", text[start:i], start))
        else:
            raise RuleError(field, text, f"unexpected character {ch!r} at column {i + 1}", i + 1)
    tokens.append(("end", "", len(text)))
    return tokens


class _Parser:
    def __init__(self, text: str, field: str) -> None:
        self.text = text
        self.field = field
        self.tokens = _tokenize(text, field)
        self.pos = 0

    def fail(self, reason: str, token: _Token, tail: str = "") -> RuleError:
        column = token[2] + 1
        return RuleError(self.field, self.text, f"{reason} at column {column}{tail}", column)

    @staticmethod
    def describe(token: _Token) -> str:
        return "end of rule" if token[0] == "end" else repr(token[1])

    def peek(self) -> _Token:
        return self.tokens[self.pos]

    def take(self) -> _Token:
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def parse(self) -> _Node:
        node = self.parse_or(0)
        token = self.peek()
        if token[0] == ")":
            raise self.fail("unmatched ')'", token)
        if token[0] == "id" and token[1].lower() in _WORD_OPERATORS:
            op = _WORD_OPERATORS[token[1].lower()]
            raise self.fail(f"{token[1]!r} is not an operator, write {op!r}", token)
        if token[0] != "end":
            raise self.fail(f"expected '|', '&' or end of rule, got {self.describe(token)}", token)
        return node

    def parse_or(self, depth: int) -> _Node:
        return self.parse_chain(depth, "|", self.parse_and, _Or)

    def parse_and(self, depth: int) -> _Node:
        return self.parse_chain(depth, "&", self.parse_not, _And)

    def parse_chain(
        self,
        depth: int,
        operator: str,
        operand: Callable[[int], _Node],
        kind: type[_And] | type[_Or],
    ) -> _Node:
        """``operand (operator operand)*``: a lone operand as it is, several as one ``kind``."""
        operands = [operand(depth)]
        while self.peek()[0] == operator:
            self.take()
            operands.append(operand(depth))
        if len(operands) == 1:
            return operands[0]
        # Flatten (a | b) | c so that the canonical text parses back to the same tree.
        flat: list[_Node] = []
        for node in operands:
            flat.extend(node.operands if isinstance(node, kind) else (node,))
        return kind(tuple(flat))

    def parse_not(self, depth: int) -> _Node:
        negations = 0
        while self.peek()[0] == "!":
            token = self.take()
            negations += 1
            if depth + negations > _MAX_DEPTH:
                raise self.fail(f"'!' and parentheses nested deeper than {_MAX_DEPTH}", token)
        node = self.parse_atom(depth + negations)
        for _ in range(negations):
            node = _Not(node)
        return node

    def parse_atom(self, depth: int) -> _Node:
        token = self.take()
        kind, word, _ = token
        if kind == "id":
            label = _LOOKUP.get(word.lower())
            if label is not None:
                return _Cond(label)
            if word.lower() in _WORD_OPERATORS:
                op = _WORD_OPERATORS[word.lower()]
                raise self.fail(f"{word!r} is not an operator, write {op!r}", token)
            raise self.fail(f"unknown condition {word!r}", token, f", expected {_KNOWN}")
        if kind == "(":
            if depth >= _MAX_DEPTH:
                raise self.fail(f"parentheses nested deeper than {_MAX_DEPTH}", token)
            node = self.parse_or(depth + 1)
            closing = self.peek()
            if closing[0] == ")":
                self.take()
                return node
            if closing[0] == "end":
                raise self.fail("unclosed '('", token)
            raise self.fail(f"expected '|', '&' or ')', got {self.describe(closing)}", closing)
        after = self.tokens[self.pos - 2][1] if self.pos >= 2 else ""
        where = f" after {after!r}" if after in ("|", "&", "!", "(") else ""
        raise self.fail(
            f"expected a condition, '!' or '('{where}, got {self.describe(token)}", token
        )


def parse_rule(text: str, *, field: str = "rule") -> Rule:
    """Parse a trigger rule.

    Parameters
    ----------
    text
        The rule, e.g. ``"E1 | (E6 & (E2 | E4 | E5)) | E7"``.
    field
        Dotted field name used in error messages, e.g. ``"trigger.rule"``.

    Returns
    -------
    Rule
        The parsed rule.

    Raises
    ------
    RuleError
        If the rule is empty, has an unknown condition, a dangling operator, unbalanced
        parentheses or trailing text; the message points at the column.
    """
    if not isinstance(text, str):
        raise ScenarioError(field, text, "a string such as 'E2 | E7'")
    if not text.strip():
        raise RuleError(
            field, text, "empty rule, expected an expression such as 'E2 | E3 | E7'", None
        )
    tree = _Parser(text, field).parse()
    return Rule(text=text, labels=_labels(tree), tree=tree)
