"""ObstacleSet.build's int columns (source, last_seen_usec) and fuse's stand-in for a source left out: the same
arrays as the plain broadcast gives, for a scalar, an array of N and a broadcastable one; fuse never returns the
shared empty stand-in."""

from __future__ import annotations

import numpy as np

from fcc.avoidance.obstacles import KNOWN, SENSED, TRAFFIC, ObstacleSet, fuse


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes() and not a.flags.writeable


def test_int_columns_equal_the_broadcast_ones() -> None:
    centers, radii = [(1.0, 2.0), (3.0, -4.0), (5.0, 6.0)], [0.5, 1.0, 2.0]
    for source, seen in ((TRAFFIC, 7), ([KNOWN, SENSED, TRAFFIC], np.array([1, 2, 3])), (np.int64(SENSED), [9]),
                         ([SENSED], np.int64(4))):  # fmt: skip
        s = ObstacleSet.build(centers, radii, source=source, last_seen_usec=seen)
        assert _same(s.source, np.array(np.broadcast_to(np.asarray(source, dtype=np.int64), (3,))))
        assert _same(s.last_seen_usec, np.array(np.broadcast_to(np.asarray(seen, dtype=np.int64), (3,))))
    empty = ObstacleSet.empty(5)
    assert len(empty) == 0 and empty.source.shape == (0,) and empty.time_usec == 5


def test_fuse_of_left_out_sources_is_a_fresh_set() -> None:
    a, b = fuse(None, None, None), fuse(None, None, None)
    assert len(a) == 0 and a is not b
    t = ObstacleSet.build([(10.0, 0.0)], [0.775], [(1.0, 0.0)], TRAFFIC, 3, [77], time_usec=3)
    assert fuse(None, None, t) is t
