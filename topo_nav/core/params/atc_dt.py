"""ATC-DT hyper-parameters (paper 001 §IV; Toda & Masuyama, IEEE Access 2024)."""

from __future__ import annotations

from dataclasses import dataclass

from topo_nav.core.dataclass_io import check


@dataclass(frozen=True)
class ATCDTParams:
    """Hyper-parameters of the global ATC-DT learner (``docs/algorithms/atc_dt.md``).

    Attributes:
        samples_per_frame: λ, learning iterations per frame, drawn with replacement
            from the frame's points (the data set V is replaced by the newest frame
            every λ samples). Default 4000 (IEEE Access 2024). More = faster
            convergence, cost linear in λ.
        vigilance: V_thv (m): an input farther than this from every node becomes a
            node. ``None`` (default) takes the robot profile's ``vigilance_m``
            (slightly larger than the robot's width, paper 001 §IV).
        winner_divisor: the winner moves by (v − h)/(winner_divisor · M) (Eq. 4; 10).
        neighbour_divisor: s1's position neighbours move by (v − h)/(neighbour_divisor
            · M) when s2 is within V_thv too (Eq. 5; 100).
        edge_age_reset: age (0 or 1) an s1–s2 edge gets when created or refreshed:
            paper 001 says 0, the IEEE Access paper 1. Default 0 (the paper we
            implement; with ages incremented before the reset, 0 means "just seen").
        theta_nor_deg: ``nor`` edge when |n_i·n_j| > cos(theta_nor_deg) (20°).
        contour_gap_deg: a traversable node is a contour node when the xy directions
            to its ``tra`` neighbours leave a gap of at least this angle (135°).
        max_degree: edge slots per node (16); a full node drops its oldest edge.
        min_edge_age_threshold: floor under the adaptive edge-age threshold g_max
            (IEEE Access Eq. 9–10), in wins of s1 (default 40; 0 = the formula alone).
            Once many edges have been deleted, g_max equals the mean age of deleted
            edges, which stays near its first values (≈ 19 here); edges between nodes
            whose shared region the scan rarely samples (floors seen at grazing
            angles) then die and the ``tra`` graph falls apart (mean ``tra`` degree
            2.0 instead of 4.3 on the obstacle-removal floor).
        edge_age_win_fraction: the floor also grows with the winner's count M: an edge
            survives while it was refreshed within the last max(min_edge_age_threshold,
            fraction · M) wins of s1 (default 0.2). Ages count wins, so a map with few
            nodes that each win thousands of times (DIABLO's solid-state AC1, whose
            pattern repeats) loses every edge under a fixed floor: its largest ``tra``
            component grows from 2 to 65 of 140 nodes with 0.2.
        normal_min_points: a node whose ``pos`` neighbours do not determine its plane
            (fewer than two, or on one line) takes the PCA of its own inputs as its
            normal once it has at least this many (default 5) spread over a surface;
            until then its normal is *unknown*: it is neither traversable nor a
            planning node (beyond the paper; ``docs/algorithms/atc_dt.md`` §3).
        sided_winners: Step 2 passes over a flat node whose inputs decided one side of
            its surface when the input is seen from the other side (default True): the
            top and the underside of a deck thinner than V_thv are two surfaces and
            must not average into one node between them. False is the paper's rule.
        plane_gate: with ``sided_winners``, Step 2 also passes over a SIDED node when
            the input lies more than (V_thv/2)·sin θ_nor behind its surface (below a
            top, above an underside; ``geometry.plane_gate``; default False: off). It
            keeps a rim node seen edge-on from learning the face under its edge
            (issue 17, bridge world), but on the DIABLO demo's sparse, noisy map it
            splits floor nodes whose normals are a few degrees off and changes the
            route (``docs/algorithms/levels.md`` §3), so it is not the default yet.
        footprint_samples: inputs per frame placed on the ground under the robot's
            footprint (a grid over its rectangle in the base plane; default 16, 0 =
            none): the ground the robot stands on supports it, even where the sensor
            cannot see it (the blind zone round the robot, a car's near field).
    """

    samples_per_frame: int = 4000
    vigilance: float | None = None
    winner_divisor: float = 10.0
    neighbour_divisor: float = 100.0
    edge_age_reset: int = 0
    theta_nor_deg: float = 20.0
    contour_gap_deg: float = 135.0
    max_degree: int = 16
    min_edge_age_threshold: float = 40.0
    edge_age_win_fraction: float = 0.2
    normal_min_points: int = 5
    sided_winners: bool = True
    plane_gate: bool = False
    footprint_samples: int = 16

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
        check(self.min_edge_age_threshold >= 0.0, "min_edge_age_threshold", "must be >= 0")
        check(
            0.0 <= self.edge_age_win_fraction <= 1.0, "edge_age_win_fraction", "must be in [0, 1]"
        )
        check(self.normal_min_points >= 3, "normal_min_points", "must be >= 3")
        check(self.footprint_samples >= 0, "footprint_samples", "must be >= 0")
