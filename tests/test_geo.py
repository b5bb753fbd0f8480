from __future__ import annotations

import pytest

from hil_bridge.geo import GeoPoint, LocalFrame

HOME = LocalFrame(GeoPoint(47.397742, 8.545594, 488.0))


@pytest.mark.parametrize("ned", [(0.0, 0.0, 0.0), (35.0, -50.0, -10.0), (-2000.0, 1500.0, 3.0)])
def test_ned_geodetic_round_trip(ned: tuple[float, float, float]) -> None:
    p = HOME.to_geodetic(*ned)
    assert HOME.to_ned(p) == pytest.approx(ned, abs=1e-6)


def test_one_degree_of_latitude_is_about_111_km() -> None:
    n, e, d = HOME.to_ned(GeoPoint(48.397742, 8.545594, 500.0))
    assert n == pytest.approx(111_195, rel=1e-3) and abs(e) < 1e-6 and d == pytest.approx(-12.0)
