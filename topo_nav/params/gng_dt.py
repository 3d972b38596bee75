"""GNG-DT local-layer hyper-parameters (paper 000 §3.2; Toda's original gng.c)."""

from __future__ import annotations

from dataclasses import dataclass

from topo_nav.dataclass_io import check


@dataclass(frozen=True)
class GNGDTParams:
    """Hyper-parameters of the local GNG-DT learner.

    Attributes:
        winner_rate, neighbour_rate: learning rates of s1 and of its neighbours.
        max_edge_age: edges older than this are removed.
        insert_every: λ, a node is inserted every λ samples (max-error node and its
            max-error neighbour).
        error_decay, utility_decay: per-sample decay of accumulated error / utility.
        insert_error_factor: error reduction of the two parents at an insertion (α).
        utility_k: GNG-U deletes the minimum-utility node when E_max / U_min > k.
        r_pos: add-if-silent radius (m): an input farther than this from s1 becomes a node.
        nor_cos: ``nor`` edge when |n1·n2| > nor_cos.
        samples_per_frame: learning samples drawn per frame.
        window_radius: the local layer learns from points within this xy radius (m)
            of the robot.
        max_nodes: hard cap on the number of nodes.
        max_degree: edge slots per node.
    """

    winner_rate: float = 0.05
    neighbour_rate: float = 0.0005
    max_edge_age: int = 88
    insert_every: int = 200
    error_decay: float = 0.0005
    utility_decay: float = 0.0005
    insert_error_factor: float = 0.5
    utility_k: float = 1000.0
    r_pos: float = 0.15
    nor_cos: float = 0.998
    samples_per_frame: int = 2000
    window_radius: float = 3.0
    max_nodes: int = 5000
    max_degree: int = 16

    def __post_init__(self) -> None:
        check(0.0 < self.winner_rate <= 1.0, "winner_rate", "must be in (0, 1]")
        check(
            0.0 <= self.neighbour_rate <= self.winner_rate,
            "neighbour_rate",
            "must be in [0, winner_rate]",
        )
        check(self.max_edge_age >= 1, "max_edge_age", "must be >= 1")
        check(self.insert_every >= 1, "insert_every", "must be >= 1")
        check(0.0 <= self.error_decay < 1.0, "error_decay", "must be in [0, 1)")
        check(0.0 <= self.utility_decay < 1.0, "utility_decay", "must be in [0, 1)")
        check(0.0 < self.insert_error_factor <= 1.0, "insert_error_factor", "must be in (0, 1]")
        check(self.utility_k > 0.0, "utility_k", "must be > 0")
        check(self.r_pos > 0.0, "r_pos", "must be > 0")
        check(0.0 < self.nor_cos < 1.0, "nor_cos", "must be in (0, 1)")
        check(self.samples_per_frame >= 1, "samples_per_frame", "must be >= 1")
        check(self.window_radius > 0.0, "window_radius", "must be > 0")
        check(self.max_nodes >= 2, "max_nodes", "must be >= 2")
        check(4 <= self.max_degree <= 64, "max_degree", "must be in [4, 64]")
