"""Obstacle avoidance (paper 4.2-4.3, docs/avoidance.md): the obstacle picture and the steering behaviour."""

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
from fcc.avoidance.steering import (
    LEFT,
    RIGHT,
    AvoidanceOutput,
    AvoidanceParams,
    Avoider,
    Detection,
    avoidance_velocity,
    avoidance_waypoint,
    choose_side,
    detect,
    engage,
    passed,
    path_clear,
)

__all__ = [
    "ALL_SOURCES", "KNOWN", "LEFT", "RIGHT", "SENSED", "TRAFFIC", "AvoidanceOutput", "AvoidanceParams", "Avoider",
    "Cluster", "Detection", "Obstacle", "ObstacleSet", "ScanParams", "ScanTracker", "TrafficTable",
    "avoidance_velocity", "avoidance_waypoint", "choose_side", "cluster_scan", "detect", "engage", "fuse", "merge",
    "obstacles_from_fence", "passed", "path_clear",
]
