"""Obstacle avoidance: the obstacle picture, the seam the commander calls, and the algorithms behind it
(docs/avoidance.md): the paper's steering behaviours (4.2-4.3), Khatib's potential field, ORCA through RVO2, none."""

from fcc.avoidance.apf import ApfParams, PotentialFieldAvoider
from fcc.avoidance.base import (
    ALGORITHM_NAMES,
    ALGORITHMS,
    DEFAULT_ALGORITHM,
    FENCE_MARGIN_M,
    SAFETY_MARGIN_M,
    AvoidanceCommand,
    AvoiderProtocol,
    NoAvoider,
    algorithm_code,
)
from fcc.avoidance.obstacles import (
    ALL_SOURCES,
    KNOWN,
    SENSED,
    TRAFFIC,
    Cluster,
    Obstacle,
    ObstacleSet,
    ScanParams,
    ScanTracker,
    TrafficTable,
    cluster_scan,
    fuse,
    merge,
    obstacles_from_fence,
)
from fcc.avoidance.orca import OrcaAvoider, OrcaParams
from fcc.avoidance.steering import (
    LEFT,
    RIGHT,
    AvoidanceOutput,
    AvoidanceParams,
    Avoider,
    Detection,
    SteeringAvoider,
    avoidance_velocity,
    avoidance_waypoint,
    choose_side,
    detect,
    engage,
    passed,
    path_clear,
)

AvoiderParams = AvoidanceParams | ApfParams | OrcaParams | None  # None: no avoidance


def make_avoider(params: AvoiderParams) -> AvoiderProtocol:
    """The implementation whose parameters these are."""
    if isinstance(params, AvoidanceParams):
        return SteeringAvoider(params)
    if isinstance(params, ApfParams):
        return PotentialFieldAvoider(params)
    if isinstance(params, OrcaParams):
        return OrcaAvoider(params)
    return NoAvoider()

__all__ = [
    "ALGORITHMS", "ALGORITHM_NAMES", "DEFAULT_ALGORITHM", "FENCE_MARGIN_M", "SAFETY_MARGIN_M", "ApfParams",
    "AvoidanceCommand",
    "AvoiderParams", "AvoiderProtocol", "NoAvoider", "OrcaAvoider", "OrcaParams", "PotentialFieldAvoider",
    "SteeringAvoider", "algorithm_code", "make_avoider",
    "ALL_SOURCES", "KNOWN", "LEFT", "RIGHT", "SENSED", "TRAFFIC", "AvoidanceOutput", "AvoidanceParams", "Avoider",
    "Cluster", "Detection", "Obstacle", "ObstacleSet", "ScanParams", "ScanTracker", "TrafficTable",
    "avoidance_velocity", "avoidance_waypoint", "choose_side", "cluster_scan", "detect", "engage", "fuse", "merge",
    "obstacles_from_fence", "passed", "path_clear",
]
