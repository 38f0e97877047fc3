"""Names and codes defined once: every user reads them from their one place."""

from __future__ import annotations

import argparse

import numpy as np

from swarmpc.cli.parser import _parser as build_parser
from swarmpc.control.rules import CONDITIONS, LABELS, bits_of_labels, labels_of_bits
from swarmpc.report.sweep_backends import BACKENDS
from swarmpc.sim import loop, names, transport, zenoh_transport


def _choices(parser: argparse.ArgumentParser, command: str, option: str) -> tuple[str, ...]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    action = next(a for a in sub.choices[command]._actions if option in a.option_strings)
    return tuple(action.choices)


def test_the_transports_are_the_names_of_the_transport_classes():
    classes = {transport.InProcessTransport.name, zenoh_transport.ZenohTransport.name}
    assert set(names.TRANSPORTS) == classes and len(names.TRANSPORTS) == len(classes)


def test_the_cli_offers_the_registered_transports_and_sweep_backends():
    parser = build_parser()
    assert _choices(parser, "run", "--transport") == names.TRANSPORTS
    assert _choices(parser, "sweep", "--backend") == BACKENDS


def test_trigger_labels_and_their_bits_come_from_the_conditions():
    assert LABELS == tuple(label for label, _ in CONDITIONS)
    assert loop.labels_of_bits is labels_of_bits and transport.bits_of_labels is bits_of_labels
    for i, label in enumerate(LABELS):
        assert bits_of_labels((label,)) == 1 << i
    every = bits_of_labels(LABELS)
    assert every == 2 ** len(LABELS) - 1 and labels_of_bits(every) == LABELS


def test_the_late_codes_label_the_triggers_cell():
    from swarmpc.io.write import _late_label

    late = np.array([[names.ON_TIME, names.LATE, names.DOWN]])
    cells = [_late_label(late, 0, k, ("E2", "E7")) for k in range(3)]
    assert cells == ["E2;E7", "late", "down"]
    assert names.LATE_LABELS[names.ON_TIME] == ""
