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


def _link_problem(rng, batch=5, horizon=6, links=3):
    from swarmpc.cost.base import Candidates, LocalData

    cand = Candidates(
        positions=rng.uniform(-300.0, 300.0, (batch, horizon, 2)),
        headings=np.zeros((batch, horizon)),
        controls=np.zeros((batch, horizon, 2)),
    )
    data = LocalData(
        neighbour_positions=rng.uniform(-600.0, 600.0, (links, horizon, 2)),
        neighbour_mask=np.ones(links),
        desired_distance=rng.uniform(50.0, 300.0, links),
        desired_bearing=rng.uniform(-np.pi, np.pi, links),
        others_position_sum=rng.uniform(-500.0, 500.0, (horizon, 2)),
        n_uavs=4,
        reference_position=np.zeros((horizon, 2)),
        reference_heading=rng.uniform(-np.pi, np.pi) + 0.3 * np.arange(horizon),
        previous_control=np.zeros(2),
        slot_offset=rng.uniform(-300.0, 300.0, 2),
    )
    return cand, data


def test_the_link_cost_terms_compute_the_link_errors_of_core_formation():
    from swarmpc.core.formation import link_measures
    from swarmpc.cost.formation_terms import AngleTerm, DistanceTerm

    rng = np.random.default_rng(5)
    cand, data = _link_problem(rng)
    distance_error = DistanceTerm(100.0).link_errors(cand, data)
    bearing_error = AngleTerm(0.1).link_errors(cand, data)
    positions = np.stack((cand.x, cand.y), axis=-1)  # (B, H, 2)
    for j in range(data.desired_distance.shape[0]):
        vector = data.neighbour_positions[j] - positions
        distance, bearing = link_measures(vector, data.reference_heading, data.desired_bearing[j])
        np.testing.assert_allclose(distance_error(j), distance - data.desired_distance[j],
                                   rtol=0, atol=1e-9)  # fmt: skip
        np.testing.assert_allclose(np.sin(bearing_error(j) - bearing), 0.0, atol=1e-12)
        assert np.all(np.abs(bearing) <= np.pi) and np.any(np.abs(bearing) > 0.5)


def test_the_slots_are_the_centre_plus_the_rotated_offset():
    from swarmpc.core.formation import Formation, rotate
    from swarmpc.cost.formation_terms import slot_targets

    rng = np.random.default_rng(6)
    theta = rng.uniform(-np.pi, np.pi, 7)
    offset = rng.uniform(-100.0, 100.0, 2)
    world = rotate(offset, theta)  # (7, 2)
    np.testing.assert_allclose(np.hypot(*world.T), np.hypot(*offset))  # a rotation keeps length
    np.testing.assert_allclose(rotate(offset, 0.0), offset)
    np.testing.assert_allclose(rotate([1.0, 0.0], np.pi / 2), [0.0, 1.0], atol=1e-15)
    formation = Formation({"a": (10.0, 0.0), "b": (-10.0, 0.0)})
    slots = formation.slot_positions(np.array([[5.0, 7.0]]), np.array([np.pi / 2]), ["a", "b"])
    np.testing.assert_allclose(slots, [[[5.0, 17.0], [5.0, -3.0]]], atol=1e-12)
    _, data = _link_problem(rng)
    target, gain = slot_targets(data)
    rotated = rotate(data.slot(), data.reference_heading)  # (H, 2)
    expected = data.others_position_sum * (1.0 / data.n_uavs) + rotated
    np.testing.assert_array_equal(target, expected)
    assert gain == 1.0 - 1.0 / data.n_uavs


def test_the_run_folder_columns_are_written_and_read_from_one_place():
    import inspect

    from swarmpc.io import read, read_files, write

    for module in (write, read_files, read):
        source = inspect.getsource(module)
        assert '"step", "' not in source, module.__name__  # a header written out again


def test_cost_weights_and_kernel_parameters_come_from_the_term_registry():
    import dataclasses

    from swarmpc.config.load import load_scenario
    from swarmpc.config.tables import CostConfig
    from swarmpc.cost.kernel import KERNEL_TERMS
    from swarmpc.cost.terms import TERMS
    from swarmpc.sim.build import build_cost, build_zones

    fields = {f.name for f in dataclasses.fields(CostConfig)}
    assert set(TERMS) <= fields, "a registered cost term without its [cost] weight"
    assert set(KERNEL_TERMS) == set(TERMS.values())
    scenario = load_scenario("example1-circle-cgwo-v1")
    cost = build_cost(scenario, build_zones(scenario))
    assert {t.name for t in cost.terms} == set(TERMS)
    expected = {name: getattr(scenario.cost, name) for name in TERMS}
    if scenario.safety.min_separation_m <= 0.0:  # separation off: its term weighs nothing
        expected["separation"] = 0.0
    assert cost.weights == expected
