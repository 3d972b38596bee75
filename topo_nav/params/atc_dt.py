"""ATC-DT hyper-parameters (paper 001 §IV; Toda & Masuyama, IEEE Access 2024)."""

from __future__ import annotations

from dataclasses import dataclass

from topo_nav.dataclass_io import check


@dataclass(frozen=True)
class ATCDTParams:
    """Hyper-parameters of the global ATC-DT learner.

    Attributes:
        samples_per_frame: λ, learning iterations per frame (the data set V is replaced
            by the newest frame every λ samples).
        vigilance: V_thv (m); ``None`` takes the robot profile's vigilance.
        winner_divisor: the winner moves by (v − h)/(winner_divisor · M).
        neighbour_divisor: s1's neighbours move by (v − h)/(neighbour_divisor · M).
        edge_age_reset: age given to the s1–s2 edge when it is created or refreshed.
        theta_nor_deg: ``nor`` edge when |n_i·n_j| > cos(theta_nor_deg).
        contour_gap_deg: a traversable node is a contour node when the xy directions to
            its ``tra`` neighbours leave a gap of at least this angle.
        max_degree: edge slots per node; a full node drops its oldest edge.
    """

    samples_per_frame: int = 4000
    vigilance: float | None = None
    winner_divisor: float = 10.0
    neighbour_divisor: float = 100.0
    edge_age_reset: int = 0
    theta_nor_deg: float = 20.0
    contour_gap_deg: float = 135.0
    max_degree: int = 16

    def __post_init__(self) -> None:
        check(self.samples_per_frame >= 1, "samples_per_frame", "must be >= 1")
        if self.vigilance is not None:
            check(self.vigilance > 0.0, "vigilance", "must be > 0")
        check(self.winner_divisor > 0.0, "winner_divisor", "must be > 0")
        check(self.neighbour_divisor > 0.0, "neighbour_divisor", "must be > 0")
        check(self.edge_age_reset in (0, 1), "edge_age_reset", "must be 0 or 1")
        check(0.0 < self.theta_nor_deg < 90.0, "theta_nor_deg", "must be in (0, 90)")
        check(0.0 < self.contour_gap_deg < 360.0, "contour_gap_deg", "must be in (0, 360)")
        check(4 <= self.max_degree <= 64, "max_degree", "must be in [4, 64]")
