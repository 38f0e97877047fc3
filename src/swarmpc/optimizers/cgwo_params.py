"""CGWO's parameters (scenario table ``[solver.cgwo]``): the readings of the paper's chaotic
search, validated (docs/method.md, "Readings of the chaotic search")."""

from __future__ import annotations

from dataclasses import dataclass

from swarmpc.optimizers.chaos_maps import CHAOTIC_MAPS
from swarmpc.optimizers.population import check_choice, check_count, check_real

__all__ = [
    "CHAOTIC_SEARCH_CENTRES",
    "GREEDY_RULES",
    "GREEDY_SELECTIONS",
    "MAX_CHAOTIC_STEPS",
    "CGWOParams",
]

MAX_CHAOTIC_STEPS = 1000
"""Upper bound of ``chaotic_search_steps``: beyond it one solve takes practically for ever."""

CHAOTIC_SEARCH_CENTRES = ("wolves", "leaders", "best")
GREEDY_SELECTIONS = ("chaotic", "every_move")
GREEDY_RULES = ("if_better", "threshold")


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
        ``"decaying"`` (a = 2ϑ(1 - t/t_max)) or ``"pure"`` (a = 2ϑ).
    leader_weights
        ``"fitness"`` (w_L ∝ 1/f) or ``"equal"``.
    personal_best_weight
        λ_p in [0, 1].
    chaotic_search
        ``"carrier"`` (whole box) or ``"local"`` (shrinking box around the wolf).
    chaotic_search_steps
        C_max >= 0 chaotic candidates per wolf and iteration (0 switches the search off), at
        most ``MAX_CHAOTIC_STEPS`` (1000).
    greedy_threshold
        ξ_G in [0, 1], probability that a better chaotic candidate is taken.
    chaotic_search_around
        Where the chaotic search starts (docs/method.md, "Readings of the chaotic search"):
        ``"wolves"`` (every moved wolf, C_max candidates each), ``"leaders"`` (α, β, δ) or
        ``"best"`` (α only). Fewer centres spend fewer evaluations: 2P + t_max·(P + K·C_max)
        with K = P, 3 or 1.
    greedy_selection
        ``"chaotic"``: a wolf always takes its move and the DE greedy selection only judges
        the chaotic candidate; ``"every_move"``: DE's greedy selection also judges every
        move (a wolf keeps its previous position unless the move improves it).
    greedy_rule
        ``"if_better"``: the chaotic best is taken when r3 < ξ_G and it is better than what
        it replaces; ``"threshold"``: ξ_G alone chooses between the chaotic best and the
        pack move (r3 < ξ_G takes the chaotic best).
    """

    chaotic_map: str = "logistic"
    chaotic_a: str = "decaying"
    leader_weights: str = "fitness"
    personal_best_weight: float = 0.2
    chaotic_search: str = "carrier"
    chaotic_search_steps: int = 5
    greedy_threshold: float = 0.5
    chaotic_search_around: str = "wolves"
    greedy_selection: str = "chaotic"
    greedy_rule: str = "if_better"

    def __post_init__(self) -> None:
        check_choice(
            self.chaotic_search_around,
            "solver.cgwo.chaotic_search_around",
            CHAOTIC_SEARCH_CENTRES,
        )
        check_choice(self.greedy_selection, "solver.cgwo.greedy_selection", GREEDY_SELECTIONS)
        check_choice(self.greedy_rule, "solver.cgwo.greedy_rule", GREEDY_RULES)
        check_choice(self.chaotic_map, "solver.cgwo.chaotic_map", tuple(CHAOTIC_MAPS))
        check_choice(self.chaotic_a, "solver.cgwo.chaotic_a", ("decaying", "pure"))
        check_choice(self.leader_weights, "solver.cgwo.leader_weights", ("fitness", "equal"))
        check_choice(self.chaotic_search, "solver.cgwo.chaotic_search", ("carrier", "local"))
        for name in ("personal_best_weight", "greedy_threshold"):
            value = check_real(getattr(self, name), f"solver.cgwo.{name}", 0.0, 1.0)
            object.__setattr__(self, name, value)
        steps = check_count(
            self.chaotic_search_steps, "solver.cgwo.chaotic_search_steps", 0, MAX_CHAOTIC_STEPS
        )
        object.__setattr__(self, "chaotic_search_steps", steps)

    def centres(self, population_size: int) -> int:
        """K, the number of points the chaotic search starts from in each iteration."""
        return {"wolves": population_size, "leaders": 3, "best": 1}[self.chaotic_search_around]

    def legacy(self) -> bool:
        """Whether this is the first reading (every wolf, chaotic-only, if better): the one
        the compiled tell implements."""
        return (self.chaotic_search_around, self.greedy_selection, self.greedy_rule) == (
            "wolves",
            "chaotic",
            "if_better",
        )
