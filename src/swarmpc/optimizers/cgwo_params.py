"""CGWO's parameters (scenario table ``[solver.cgwo]``): the readings of the paper's chaotic
search, validated (docs/method.md, "Readings of the chaotic search")."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import NamedTuple, TypeVar

from swarmpc.optimizers.chaos_maps import CHAOTIC_MAPS
from swarmpc.optimizers.population import check_choice, check_count, check_real

__all__ = [
    "CHAOTIC_SEARCH_CENTRES",
    "COMPILED_READING",
    "GREEDY_RULES",
    "GREEDY_SELECTIONS",
    "MAX_CHAOTIC_STEPS",
    "CGWOParams",
    "ChaoticA",
    "ChaoticSearch",
    "GreedyRule",
    "GreedySelection",
    "LeaderWeights",
    "Reading",
    "SearchCentres",
]

MAX_CHAOTIC_STEPS = 1000
"""Upper bound of ``chaotic_search_steps``: beyond it one solve takes practically for ever."""



class ChaoticA(StrEnum):
    """The chaotic parameter a: ``decaying`` a = 2ϑ(1 − t/t_max), or ``pure`` a = 2ϑ."""

    DECAYING = "decaying"
    PURE = "pure"


class LeaderWeights(StrEnum):
    """Weights of α, β, δ in a move: ``fitness`` w_L ∝ 1/f(X_L), or ``equal`` (1/3 each)."""

    FITNESS = "fitness"
    EQUAL = "equal"


class ChaoticSearch(StrEnum):
    """Where chaotic candidates fall: ``carrier`` (the whole box) or ``local`` (a shrinking box
    around the centre)."""

    CARRIER = "carrier"
    LOCAL = "local"


class SearchCentres(StrEnum):
    """Where the chaotic search starts: every moved wolf (K = P), the leaders α, β, δ (K = 3)
    or the best α (K = 1)."""

    WOLVES = "wolves"
    LEADERS = "leaders"
    BEST = "best"

    def centre_count(self, population_size: int) -> int:
        """K, the number of centres for a pack of ``population_size`` wolves."""
        if self is SearchCentres.WOLVES:
            return population_size
        return 3 if self is SearchCentres.LEADERS else 1


class GreedySelection(StrEnum):
    """What DE's greedy selection judges: the ``chaotic`` candidate only (a wolf always takes
    its move), or ``every_move`` as well (a move is kept only if it improves the wolf)."""

    CHAOTIC = "chaotic"
    EVERY_MOVE = "every_move"


class GreedyRule(StrEnum):
    """When the chaotic best is taken: ``if_better`` (r3 < ξ_G and it improves on what it
    replaces) or ``threshold`` (r3 < ξ_G alone)."""

    IF_BETTER = "if_better"
    THRESHOLD = "threshold"


class Reading(NamedTuple):
    """The three choices that make a reading of the paper's chaotic search."""

    around: SearchCentres
    selection: GreedySelection
    rule: GreedyRule


COMPILED_READING = Reading(SearchCentres.WOLVES, GreedySelection.CHAOTIC, GreedyRule.IF_BETTER)
"""The first reading (R0 of docs/method.md): the one the compiled tell and the fused solve
implement; other readings run the numpy steps."""

CHAOTIC_SEARCH_CENTRES = tuple(SearchCentres)
GREEDY_SELECTIONS = tuple(GreedySelection)
GREEDY_RULES = tuple(GreedyRule)

E = TypeVar("E", bound=StrEnum)


def _option(value: object, field_name: str, kind: type[E]) -> E:
    """``value`` (a member or its name) as a member of ``kind``, else a ScenarioError."""
    return kind(check_choice(value, field_name, tuple(member.value for member in kind)))


@dataclass(frozen=True)
class CGWOParams:
    """Parameters of CGWO (scenario table ``[solver.cgwo]``).

    The defaults are our first reading (R0 of docs/method.md, "Readings of the chaotic
    search"): no other reading measured showed the paper's reported advantage without losing
    the Example 1 closed-loop target (benchmarks/RESULTS.md section 8).

    Attributes
    ----------
    chaotic_map
        Name in :data:`~swarmpc.optimizers.chaos.CHAOTIC_MAPS`.
    chaotic_a
        :class:`ChaoticA`: ``"decaying"`` (a = 2ϑ(1 - t/t_max)) or ``"pure"`` (a = 2ϑ).
    leader_weights
        :class:`LeaderWeights`: ``"fitness"`` (w_L ∝ 1/f) or ``"equal"``.
    personal_best_weight
        λ_p in [0, 1].
    chaotic_search
        :class:`ChaoticSearch`: ``"carrier"`` (whole box) or ``"local"`` (shrinking box
        around the wolf).
    chaotic_search_steps
        C_max >= 0 chaotic candidates per wolf and iteration (0 switches the search off), at
        most ``MAX_CHAOTIC_STEPS`` (1000).
    greedy_threshold
        ξ_G in [0, 1], probability that a better chaotic candidate is taken.
    chaotic_search_around
        :class:`SearchCentres`, where the chaotic search starts (docs/method.md, "Readings
        of the chaotic search"): ``"wolves"`` (every moved wolf, C_max candidates each),
        ``"leaders"`` (α, β, δ) or ``"best"`` (α only). Fewer centres spend fewer
        evaluations: 2P + t_max·(P + K·C_max) with K = P, 3 or 1.
    greedy_selection
        :class:`GreedySelection`: ``"chaotic"``: a wolf always takes its move and the DE
        greedy selection only judges the chaotic candidate; ``"every_move"``: DE's greedy
        selection also judges every move (a wolf keeps its previous position unless the move
        improves it).
    greedy_rule
        :class:`GreedyRule`: ``"if_better"``: the chaotic best is taken when r3 < ξ_G and it
        is better than what it replaces; ``"threshold"``: ξ_G alone chooses between the
        chaotic best and the pack move (r3 < ξ_G takes the chaotic best).

    Each option is given as its member or by its name (a scenario file's string) and held as
    the member; a member compares equal to its name.
    """

    chaotic_map: str = "logistic"
    chaotic_a: ChaoticA = ChaoticA.DECAYING
    leader_weights: LeaderWeights = LeaderWeights.FITNESS
    personal_best_weight: float = 0.2
    chaotic_search: ChaoticSearch = ChaoticSearch.CARRIER
    chaotic_search_steps: int = 5
    greedy_threshold: float = 0.5
    chaotic_search_around: SearchCentres = SearchCentres.WOLVES
    greedy_selection: GreedySelection = GreedySelection.CHAOTIC
    greedy_rule: GreedyRule = GreedyRule.IF_BETTER

    def __post_init__(self) -> None:
        # Each option given as a member or by its name (a scenario file) becomes the member.
        for name, kind in _OPTIONS.items():
            member = _option(getattr(self, name), f"solver.cgwo.{name}", kind)
            object.__setattr__(self, name, member)
        check_choice(self.chaotic_map, "solver.cgwo.chaotic_map", tuple(CHAOTIC_MAPS))
        for name in ("personal_best_weight", "greedy_threshold"):
            value = check_real(getattr(self, name), f"solver.cgwo.{name}", 0.0, 1.0)
            object.__setattr__(self, name, value)
        steps = check_count(
            self.chaotic_search_steps, "solver.cgwo.chaotic_search_steps", 0, MAX_CHAOTIC_STEPS
        )
        object.__setattr__(self, "chaotic_search_steps", steps)

    def centres(self, population_size: int) -> int:
        """K, the number of points the chaotic search starts from in each iteration."""
        return self.chaotic_search_around.centre_count(population_size)

    @property
    def reading(self) -> Reading:
        """The reading of the chaotic search these parameters choose (compare with
        :data:`COMPILED_READING`)."""
        return Reading(self.chaotic_search_around, self.greedy_selection, self.greedy_rule)


_OPTIONS: dict[str, type[StrEnum]] = {
    "chaotic_a": ChaoticA,
    "leader_weights": LeaderWeights,
    "chaotic_search": ChaoticSearch,
    "chaotic_search_around": SearchCentres,
    "greedy_selection": GreedySelection,
    "greedy_rule": GreedyRule,
}
"""The named options of :class:`CGWOParams`, field → its kind."""
