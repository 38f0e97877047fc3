"""The commented template scenario that ``swarmpc init FILE`` writes.

It uses the generated forms (``shape``, ``topology``), sets no ``[cost]`` and no ``[solver]``
table (the defaults apply) and validates as it is (a test loads it).
"""

from __future__ import annotations

__all__ = ["TEMPLATE"]

TEMPLATE = """\
# A swarmpc scenario: one file describes a whole run. Check it with `swarmpc validate FILE`,
# run it with `swarmpc run FILE --out results/`. The field reference is docs/scenario.md.
# Units are in the names: _m metres, _s seconds, _mps m/s, _deg degrees, _radps rad/s.
# Headings are measured from the +x axis, counter-clockwise.

name = "my-swarm-v1"                  # a versioned id of this scenario
description = "Six UAVs in a V on a chain, flying a straight line"

[simulation]
dt_s = 0.5                            # sampling period (s)
steps = 400                           # control steps: 400 x 0.5 s = 200 s
seed = 0                              # master seed: same seed, same results

[limits]                              # [min, max] boxes of the inputs and the speed
accel_mps2 = [-5.0, 5.0]
yaw_rate_radps = [-0.1, 0.1]
speed_mps = [80.0, 200.0]

# One [[uav]] entry per UAV; their order is the slot order of the formation shape below.
# Or, instead of the [[uav]] entries, generate them (never both):
# [swarm]
# count = 20                          # uav01 ... uav20
# start = "slots"                     # slots | line | block | random, around the reference start
# scatter_m = 50.0                    # each start moved up to this far (seeded by simulation.seed)
# A UAV may have limits of its own (keys it does not give are [limits]'s):
# limits = { accel_mps2 = [-2.0, 2.0], speed_mps = [100.0, 160.0] }
[[uav]]
name = "uav1"
position_m = [0.0, 1500.0]            # start [x, y] (m)
heading_deg = 0.0
speed_mps = 135.0

[[uav]]
name = "uav2"
position_m = [-200.0, 900.0]
heading_deg = 0.0
speed_mps = 135.0

[[uav]]
name = "uav3"
position_m = [0.0, 300.0]
heading_deg = 0.0
speed_mps = 135.0

[[uav]]
name = "uav4"
position_m = [-200.0, -300.0]
heading_deg = 0.0
speed_mps = 135.0

[[uav]]
name = "uav5"
position_m = [0.0, -900.0]
heading_deg = 0.0
speed_mps = 135.0

[[uav]]
name = "uav6"
position_m = [-200.0, -1500.0]
heading_deg = 0.0
speed_mps = 135.0

[communication]
topology = "chain"                    # chain | ring | star | complete | grid | nearest
# neighbours = 2                      # with topology = "nearest": links to the k nearest slots
# range_m = 1500.0                    # instead of topology: link slots at most this far apart
# links = [["uav1", "uav2"], ...]     # or list the links yourself (then no topology)

[reference]                           # where the formation centre should be at each time
kind = "line"                         # "line" or "circle"
start_m = [0.0, 0.0]
heading_deg = 0.0
speed_mps = 135.0
# kind = "circle" takes center_m, radius_m, speed_mps, clockwise, start_angle_deg instead;
# kind = "waypoints" a route: points_m = [[0.0, 0.0], [20000.0, 0.0], ...], speed_mps (one, or
# one per leg), loop = false, turns of the smallest flyable radius (or turn_radius_m).

[formation]
shape = "vee"                         # line | vee | column | box | grid | circle
spacing_m = 500.0                     # distance between neighbouring slots (m)
vee_angle_deg = 45.0                  # sweep of each wing behind line abreast
# offsets_m = { uav1 = [0.0, 500.0], ... }   # or give each slot as [along-track, left] (m)

[safety]
min_separation_m = 100.0              # no two UAVs closer than this (m): a hard constraint
# margin_m = 25.0                     # plans keep min + margin from the others' estimates (m);
                                      # default: 2 R(2) of [limits] (25 m with the defaults)
# sense_range_m = 8000.0              # UAVs this close hear each other directly (m); default:
                                      # what two UAVs at top speed close in one horizon
# collision_m = 30.0                  # closer than this counts as a collision (m)
# repair_solves = 2                   # a solve with no safe plan runs again this often
# descent_iterations = 40             # then a local descent on its violation, at most this long

# A no-fly zone: a circle the UAVs must not enter; they start avoiding it inside
# safe_factor x radius_m. Or a polygon (convex or not): polygon_m = [[x, y], ...] instead of
# center_m and radius_m. Either may move: velocity_mps = [vx, vy].
# [[no_fly_zone]]
# center_m = [20000.0, 3000.0]
# radius_m = 1500.0
# safe_factor = 1.5

[mpc]
horizon = 40                          # prediction horizon (steps): 40 x 0.5 s = 20 s ahead
block_steps = 4                       # each decision is held for 4 steps (20 decisions)

# Named phases; a phase may change the formation from its start on:
# [[phase]]
# name = "vee"
# start_s = 120.0
# formation = { shape = "column", spacing_m = 300.0 }

[trigger]
enabled = false                       # true: re-plan only when the rule fires
# rule = "E2 | E3 | E4 | E7"          # E1 zone ahead, E2 centre off track, E3 neighbour moved,
#                                     # E4 link distance, E5 link angle, E6 cost change,
#                                     # E7 plan used up
"""
