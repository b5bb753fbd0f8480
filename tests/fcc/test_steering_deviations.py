"""The steering behaviours beyond the paper (docs/avoidance.md, "What the steering behaviours add"), against the
`paper` variant: selection by OA_ALGO, the right-of-way rule, and a dense swap flown by tools/bench_swap.py."""

from __future__ import annotations

import importlib.util
import math
import sys
from dataclasses import replace
from pathlib import Path

from fcc.avoidance import (
    ALGORITHMS,
    LEFT,
    RIGHT,
    TRAFFIC,
    AvoidanceParams,
    ObstacleSet,
    SteeringAvoider,
    detect,
    make_avoider,
)
from fcc.fcc_params import avoider_params, make_registry

ROOT = Path(__file__).resolve().parents[2]
STEERING = AvoidanceParams()
PAPER = replace(STEERING, paper=True)


def bench_swap():  # noqa: ANN201 - the tools/ script as a module
    spec = importlib.util.spec_from_file_location("bench_swap", ROOT / "tools" / "bench_swap.py")
    mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules.setdefault("bench_swap", mod)  # dataclasses look their module up there
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def test_oa_algo_paper_selects_the_steering_behaviours_without_the_deviations() -> None:
    r = make_registry()
    assert avoider_params(r).paper is True  # the default, `paper`, until steering's deviations pass the sweep
    r.set("OA_ALGO", ALGORITHMS["steering"])
    assert avoider_params(r).paper is False
    r.set("OA_ALGO", ALGORITHMS["paper"])
    got = avoider_params(r)
    assert isinstance(got, AvoidanceParams) and got.paper is True
    assert isinstance(make_avoider(got), SteeringAvoider)


def test_a_crossing_mover_nearly_ahead_is_passed_right_by_the_rule_of_the_road() -> None:
    # a RUAV crossing from the right at 90 deg, its relative path passing a little right of us (C_y > 0): the
    # paper's natural side is LEFT (head-on only gets the rule); the right-of-way rule passes it RIGHT
    other = ObstacleSet.build([(20.0, 20.6)], [0.775], [(0.0, -5.0)], TRAFFIC, 0, [2], 0)
    paper = detect((0.0, 0.0), (5.0, 0.0), other, PAPER)
    steering = detect((0.0, 0.0), (5.0, 0.0), other, STEERING)
    assert paper is not None and steering is not None
    assert 0.0 < paper.c_y_m < STEERING.right_of_way_fraction * paper.e_br_m
    assert paper.side == LEFT and steering.side == RIGHT


def test_eight_ruav_swap_all_home_with_the_margin_and_shorter_paths_than_the_paper() -> None:
    swap = bench_swap().swap
    steering = swap(8, 40.0, "steering")
    paper = swap(8, 40.0, "paper")
    assert steering.home == 8 and steering.min_clearance_m >= 1.0, steering
    assert steering.path_ratio_mean <= 1.2 and steering.path_ratio_worst <= 1.5, steering
    assert steering.path_ratio_mean < paper.path_ratio_mean - 0.1, (steering, paper)
    assert not math.isnan(steering.last_home_s)
