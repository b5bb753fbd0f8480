"""A simulation reset (HIL_SENSOR's reset bit) leaves nothing of the earlier run in the flight computer.

ruav-plant restarts the world at t = 0 once the last FCC answers; the FCCs that answered first have by then flown
freewheeling samples for as long as the others took to start (wall-clock time). A lockstep run depends on the
seed alone only if that earlier run leaks nothing: here one FCC has seen an earlier world for a while, a second
one has not, and from the reset on both must answer bit for bit alike through a take-off and into a mission leg
(where the waypoints are placed with the GPS origin: the origin of the earlier run once leaked into it).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from fcc.commander import CommandResult
from fcc.core import FlightComputer
from fcc.mission import MissionItem
from hil_bridge.contract import ActuatorCommand, HilValue
from plant.scenario import default_scenario
from plant.simulation import Simulation
from tests.flight_harness import REL_INT


def feed(fc: FlightComputer, values: list[HilValue]) -> ActuatorCommand | None:
    answer = None
    for value in values:
        answer = fc.deliver(value) or answer
    return answer


def mission(sim: Simulation) -> tuple[MissionItem, ...]:
    def wp(seq: int, north_m: float, height_m: float, command: int) -> MissionItem:
        geo = sim.frame.to_geodetic(north_m, 0.0, 0.0)
        return MissionItem(seq, REL_INT, command, x=round(geo.lat_deg * 1e7), y=round(geo.lon_deg * 1e7), z=height_m)

    return (wp(0, 0.0, 3.0, mavlink.MAV_CMD_NAV_TAKEOFF), wp(1, 80.0, 3.0, mavlink.MAV_CMD_NAV_WAYPOINT))


def test_after_a_reset_an_fcc_that_ran_before_answers_like_a_fresh_one() -> None:
    scenario = default_scenario(2)
    earlier = Simulation(scenario, seed=5)
    ran_before, fresh = FlightComputer(), FlightComputer()
    for _ in range(750):  # 3 s of an earlier world: its GPS origin, traffic and clock
        answer = feed(ran_before, earlier.outputs()[1])
        earlier.run_step({1: answer} if answer is not None else {})
    assert ran_before.estimator.frame is not None and ran_before.commander.frame is not None
    assert len(ran_before.traffic) == 1

    sim = Simulation(scenario, seed=0)
    sim.announce_reset = True
    started = False
    for _ in range(4500):  # 18 s: converge, arm, take off, fly the first part of the leg
        values = sim.outputs()[1]
        answer = feed(ran_before, values)
        assert feed(fresh, values) == answer, f"the answers part at t = {sim.time_s:.3f} s"
        assert answer is not None
        sim.run_step({1: answer})
        if not started and ran_before.estimator.converged and ran_before.commander.prearm_failure() is None:
            for fc in (ran_before, fresh):
                fc.commander.set_mission(mission(sim))
                assert fc.arm() == CommandResult.ACCEPTED
                assert fc.commander.start_mission() == CommandResult.ACCEPTED
            started = True
    assert started
    assert ran_before.commander.frame is ran_before.estimator.frame  # the new run's origin, not the earlier one's
    assert ran_before.commander.sequencer.current_seq == 1, "it left the take-off for the leg"
    north = sim.vehicles[0].state.position_ned_m[0]
    assert north > 5.0, f"it flew the leg ({north:.1f} m north)"
    assert ran_before.clock.resets == fresh.clock.resets == 1
