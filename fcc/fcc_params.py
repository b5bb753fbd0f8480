"""The FCC's parameters: one registry a GCS can list and tune, and how the flight logic reads it.

Names follow the PX4/ArduPilot habit of a group prefix (NAV_, MPC_, RTL_, LND_, COM_, FS_, EKF_) and carry their
unit in the name where it helps, within MAVLink's 16 characters.
"""

from __future__ import annotations

import math
from dataclasses import replace

from fcc.avoidance import (
    ALGORITHM_NAMES,
    ALGORITHMS,
    ALL_SOURCES,
    DEFAULT_ALGORITHM,
    FENCE_MARGIN_M,
    ApfParams,
    AvoidanceParams,
    AvoiderParams,
    OrcaParams,
)
from fcc.commander import CommanderParams
from fcc.estimation import EstimatorConfig
from fcc.estimation.inertial_nav import InertialNavGains
from fcc.estimation.innovation import InnovationGates
from fcc.guidance import GuidanceParams
from fcc.params import ParamRegistry, ParamSpec

_C = CommanderParams()
_G = GuidanceParams()
_E = EstimatorConfig()
_N = InertialNavGains()
_A = AvoidanceParams()
_I = InnovationGates()

SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("NAV_SPEED_M_S", _C.cruise_speed_m_s, 0.5, 15.0, "m/s", "cruise speed along mission legs (u_max)"),
    ParamSpec("NAV_SIDE_M_S", _C.max_side_speed_m_s, 0.5, 15.0, "m/s", "largest side speed (v_max, eq. 17)"),
    ParamSpec("NAV_ACC_RAD_M", _C.acceptance_radius_m, 0.5, 20.0, "m", "waypoint acceptance radius"),
    ParamSpec("NAV_ACC_ALT_M", _C.acceptance_alt_m, 0.2, 10.0, "m", "waypoint altitude acceptance"),
    ParamSpec("NAV_FINISH_RAD_M", _C.finish_radius_m, 0.0, 50.0, "m",
              "a waypoint flown through is also passed at its finish line this near it (0: off)"),
    ParamSpec("NAV_LOOKAHEAD_S", _G.lookahead_s, 0.2, 5.0, "s", "future-position look-ahead T (eq. 12)"),
    ParamSpec("NAV_TUBE_M", _G.tube_m, 0.2, 20.0, "m", "cross-track tube d_tube (eq. 15)"),
    ParamSpec("NAV_DECEL_M_S2", _G.decel_m_s2, 0.2, 5.0, "m/s^2", "planned braking before a stop"),
    ParamSpec("NAV_BRAKE_LAG_S", _G.brake_lag_s, 0.0, 3.0, "s",
              "the velocity loop's lag, its distance taken off the braking's (0: none)"),
    ParamSpec("NAV_OA_RESTART", int(_C.restart_leg_after_avoid), 0, 1, "",
              "1: a leg goes on from where the avoidance let go, 0: back onto its line", integer=True),
    ParamSpec("MIS_TAKEOFF_ALT", _C.takeoff_alt_m, 1.0, 100.0, "m", "default take-off height above home"),
    ParamSpec("MPC_CLIMB_M_S", _C.climb_rate_m_s, 0.2, 5.0, "m/s", "climb rate in take-off and RTL"),
    ParamSpec("LND_SPEED_M_S", _C.land_speed_m_s, 0.2, 3.0, "m/s", "descent rate when landing"),
    ParamSpec("LND_SLOW_M_S", _C.land_slow_speed_m_s, 0.1, 2.0, "m/s", "descent rate in the last metres"),
    ParamSpec("LND_SLOW_ALT_M", _C.land_slow_height_m, 0.5, 10.0, "m", "height where the slow descent starts"),
    ParamSpec("RTL_ALT_M", _C.rtl_alt_m, 2.0, 120.0, "m", "return altitude above home"),
    ParamSpec("COM_DISARM_S", _C.disarm_after_idle_s, 2.0, 60.0, "s", "auto-disarm when armed idle on ground"),
    ParamSpec("FS_GCS_ACT", _C.gcs_failsafe_action, 0, 2, "", "GCS loss: 0 none, 1 RTL, 2 RTL unless mission",
              integer=True),  # fmt: skip
    ParamSpec("FS_GCS_TIMEOUT_S", 5.0, 1.0, 60.0, "s", "no GCS HEARTBEAT this long (wall clock): link lost"),
    ParamSpec("FS_EKF_HOLD_S", _C.estimate_hold_s, 1.0, 60.0, "s", "untrusted estimate: HOLD this long, then LAND"),
    ParamSpec("EKF_GATE_SD", _I.gate_sigma, 1.0, 20.0, "SD", "innovation gates, GPS and baro (EKF2_*_GATE)"),
    ParamSpec("EKF_RESET_S", _I.reset_after_s, 0.2, 10.0, "s", "checks failing this long: reset to the sensor"),
    ParamSpec("FS_GPS_TIMEOUT_S", _E.gps_timeout_s, 0.2, 10.0, "s", "no valid GPS fix this long: GPS lost"),
    ParamSpec("EKF_GPS_DELAY_S", _N.gps_delay_s, 0.0, 0.5, "s", "GPS receiver latency"),
    ParamSpec("EKF_MAG_DECL_DEG", math.degrees(_E.declination_rad), -180.0, 180.0, "deg", "magnetic declination"),
    ParamSpec("OA_ENABLE", 1, 0, 1, "", "obstacle avoidance on (the OA_ALGO algorithm)", integer=True),
    ParamSpec("OA_ALGO", ALGORITHMS[DEFAULT_ALGORITHM], 0, max(ALGORITHMS.values()), "",
              "avoider: " + ", ".join(f"{v} {k}" for k, v in ALGORITHMS.items()), integer=True),  # fmt: skip
    ParamSpec("OA_SOURCES", ALL_SOURCES, 0, ALL_SOURCES, "", "obstacles avoided: 1 fence, 2 range scan, 4 ADS-B",
              integer=True),  # fmt: skip
    ParamSpec("OA_LDMIN_M", _A.l_dmin_m, 1.0, 100.0, "m", "detection box minimum length l_dmin"),
    ParamSpec("OA_SL_S", _A.look_ahead_s, 0.0, 20.0, "s", "detection box look-ahead S_l (l_d = l_dmin + G_s S_l)"),
    ParamSpec("OA_BW_M_S", _A.braking_weight_m_s, 0.0, 5.0, "m/s", "braking weight B_w"),
    # The margin flown is wider than the 1.0 m a run is judged by (docs/cli.md): a helicopter tracks an
    # avoidance path to within about half a metre, and that must not come out of the required clearance.
    ParamSpec("OA_MARGIN_M", _A.safety_margin_m, 0.0, 10.0, "m", "safety margin around the vehicle (every OA_ALGO)"),
    ParamSpec("OA_LAT_GAIN", _A.lateral_gain_1_s, 0.0, 5.0, "1/s", "lateral force L_f (m) to speed (m/s)"),
    ParamSpec("OA_ADSB_RAD_M", 0.775, 0.1, 50.0, "m", "radius assumed for an ADS-B target"),
    ParamSpec("OA_FENCE_M", FENCE_MARGIN_M, 0.0, 5.0, "m",
              "a fence circle is avoided this much wider: placed through the GPS fix, it carries the fix's error"),
    # the steering behaviours beyond the paper (docs/avoidance.md; OA_ALGO 4 `paper` flies without them)
    ParamSpec("OA_ROW_FRAC", _A.right_of_way_fraction, 0.0, 1.0, "",
              "a mover with |C_y| below this x E_br is passed right (right of way)"),  # fmt: skip
    ParamSpec("OA_COMMIT_S", _A.side_commit_s, 0.0, 60.0, "s", "keep the last side this long for the next obstacle"),
    ParamSpec("OA_MAXTURN_DEG", _A.max_turn_deg, 30.0, 180.0, "deg",
              "largest turn off the desired course; beyond it the vehicle slows"),  # fmt: skip
    ParamSpec("OA_DEADLOCK_S", _A.deadlock_s, 0.5, 60.0, "s", "braked this long with both sides blocked: creep on"),
    ParamSpec("OA_CREEP_M_S", _A.creep_speed_m_s, 0.1, 5.0, "m/s", "speed of the deadlock breaker's creep"),
    ParamSpec("OA_RECIP", _A.reciprocity, 0.3, 1.0, "", "share of the avoidance taken against ADS-B traffic"),
    ParamSpec("OA_CHAIN_N", _A.chain_length, 1, 16, "", "obstacles of a group one side is held through",
              integer=True),  # fmt: skip
    ParamSpec("OA_MOVER_M", _A.mover_margin_m, 0.0, 5.0, "m", "extra waypoint margin around a mover"),
    ParamSpec("OA_TURN_ACC", _A.turn_accel_m_s2, 0.5, 10.0, "m/s/s",
              "acceleration a turn is predicted with (onto the desired velocity; onto a guarded command)"),  # fmt: skip
    ParamSpec("OA_CROWD_FRAC", _A.crowd_speed_fraction, 0.1, 1.0, "",
              "right of way held through other RUAVs: at most this share of the speed"),  # fmt: skip
    ParamSpec("OA_CROWD_T_S", _A.crowd_horizon_s, 0.0, 10.0, "s",
              "movers' guard: no command that enters a mover's E_br within this (0: off)"),  # fmt: skip
    ParamSpec("OA_FORCE_CHK", int(_A.force_check), 0, 1, "",
              "leave out the lateral force where it would turn the command into another obstacle", integer=True),
    ParamSpec("OA_STAT_FORCE", _A.static_force, 0.0, 1.0, "",
              "share of the lateral force flown against a static obstacle (the tangent clears it)"),
    ParamSpec("OA_RESIDE_FRAC", _A.reside_fraction, 0.0, 1.0, "",
              "a held static obstacle this share of E_br across the way to the goal: pass it there (0: off)"),
    ParamSpec("OA_RESIDE_SLOW", _A.reside_wait_fraction, 0.1, 1.0, "",
              "share of the speed flown while rule 20's change of side waits for room to turn"),
    ParamSpec("OA_STOP_MOVERS", int(_A.stop_for_movers), 0, 1, "",
              "the stopping guard on the movers too (their approach relative to each)", integer=True),
    ParamSpec("OA_STOP_SHARE", _A.stop_traffic_share, 0.3, 1.0, "",
              "of the stopping guard's cut on the approach to another RUAV, the share taken (it takes the rest)"),
    ParamSpec("OA_ESCAPE_M_S", _A.escape_speed_m_s, 0.0, 10.0, "m/s",
              "a vehicle stopped in a mover's way leaves it at up to this (0: it stays)"),  # fmt: skip
    ParamSpec("OA_FOLLOW_DEG", _A.follow_cone_deg, 0.0, 90.0, "deg",
              "a mover ahead going our way within this may turn back: its reversed cone is checked (0: off)"),
    ParamSpec("OA_FOLLOW_CLOSE", _A.follow_closing_m_s, 0.0, 5.0, "m/s",
              "... when the vehicle catches up on it by this much (a RUAV flying on in the stream is not checked)"),
    ParamSpec("OA_STOP_ACC", _A.stop_accel_m_s2, 0.5, 10.0, "m/s/s", "stopping guard: the braking counted on"),
    ParamSpec("OA_STOP_LAG_S", _A.stop_reaction_s, 0.0, 3.0, "s", "stopping guard: the lag before braking"),
    ParamSpec("OA_STOP_CLR_M", _A.stop_clearance_m, 0.0, 5.0, "m", "stopping guard: the gap left when stopped"),
)


def make_registry() -> ParamRegistry:
    return ParamRegistry(SPECS)


def commander_params(r: ParamRegistry) -> CommanderParams:
    guidance = GuidanceParams(
        lookahead_s=r.get("NAV_LOOKAHEAD_S"), tube_m=r.get("NAV_TUBE_M"), decel_m_s2=r.get("NAV_DECEL_M_S2"),
        brake_lag_s=r.get("NAV_BRAKE_LAG_S"),
    )  # fmt: skip
    return CommanderParams(
        cruise_speed_m_s=r.get("NAV_SPEED_M_S"),
        max_side_speed_m_s=r.get("NAV_SIDE_M_S"),
        acceptance_radius_m=r.get("NAV_ACC_RAD_M"),
        acceptance_alt_m=r.get("NAV_ACC_ALT_M"),
        finish_radius_m=r.get("NAV_FINISH_RAD_M"),
        takeoff_alt_m=r.get("MIS_TAKEOFF_ALT"),
        climb_rate_m_s=r.get("MPC_CLIMB_M_S"),
        land_speed_m_s=r.get("LND_SPEED_M_S"),
        land_slow_speed_m_s=r.get("LND_SLOW_M_S"),
        land_slow_height_m=r.get("LND_SLOW_ALT_M"),
        rtl_alt_m=r.get("RTL_ALT_M"),
        disarm_after_idle_s=r.get("COM_DISARM_S"),
        restart_leg_after_avoid=bool(r.get("NAV_OA_RESTART")),
        gcs_failsafe_action=int(r.get("FS_GCS_ACT")),
        guidance=guidance,
        estimate_hold_s=r.get("FS_EKF_HOLD_S"),
    )


def avoidance_params(r: ParamRegistry) -> AvoidanceParams:
    return replace(
        _A,
        enabled=bool(r.get("OA_ENABLE")),
        sources=int(r.get("OA_SOURCES")),
        l_dmin_m=r.get("OA_LDMIN_M"),
        look_ahead_s=r.get("OA_SL_S"),
        braking_weight_m_s=r.get("OA_BW_M_S"),
        safety_margin_m=r.get("OA_MARGIN_M"),
        lateral_gain_1_s=r.get("OA_LAT_GAIN"),
        max_speed_m_s=r.get("NAV_SPEED_M_S"),
        right_of_way_fraction=r.get("OA_ROW_FRAC"),
        side_commit_s=r.get("OA_COMMIT_S"),
        max_turn_deg=r.get("OA_MAXTURN_DEG"),
        deadlock_s=r.get("OA_DEADLOCK_S"),
        creep_speed_m_s=r.get("OA_CREEP_M_S"),
        reciprocity=r.get("OA_RECIP"),
        chain_length=int(r.get("OA_CHAIN_N")),
        mover_margin_m=r.get("OA_MOVER_M"),
        turn_accel_m_s2=r.get("OA_TURN_ACC"),
        crowd_speed_fraction=r.get("OA_CROWD_FRAC"),
        crowd_horizon_s=r.get("OA_CROWD_T_S"),
        force_check=bool(r.get("OA_FORCE_CHK")),
        escape_speed_m_s=r.get("OA_ESCAPE_M_S"),
        follow_cone_deg=r.get("OA_FOLLOW_DEG"),
        follow_closing_m_s=r.get("OA_FOLLOW_CLOSE"),
        static_force=r.get("OA_STAT_FORCE"),
        reside_fraction=r.get("OA_RESIDE_FRAC"),
        reside_wait_fraction=r.get("OA_RESIDE_SLOW"),
        stop_for_movers=bool(r.get("OA_STOP_MOVERS")),
        stop_traffic_share=r.get("OA_STOP_SHARE"),
        stop_accel_m_s2=r.get("OA_STOP_ACC"),
        stop_reaction_s=r.get("OA_STOP_LAG_S"),
        stop_clearance_m=r.get("OA_STOP_CLR_M"),
    )


def avoider_params(r: ParamRegistry) -> AvoiderParams:
    """The parameters of the avoider OA_ALGO selects (None: none, or OA_ENABLE 0); their type says which."""
    name = ALGORITHM_NAMES[int(r.get("OA_ALGO"))]
    if not r.get("OA_ENABLE") or name == "none":
        return None
    sources, margin, vmax = int(r.get("OA_SOURCES")), r.get("OA_MARGIN_M"), r.get("NAV_SPEED_M_S")
    if name == "apf":
        return ApfParams(sources=sources, safety_margin_m=margin, max_speed_m_s=vmax)
    if name == "orca":
        return OrcaParams(sources=sources, safety_margin_m=margin, max_speed_m_s=vmax)
    return replace(avoidance_params(r), paper=name == "paper")


def estimator_config(r: ParamRegistry) -> EstimatorConfig:
    return replace(
        _E,
        nav=replace(_N, gps_delay_s=r.get("EKF_GPS_DELAY_S")),
        declination_rad=math.radians(r.get("EKF_MAG_DECL_DEG")),
        gps_timeout_s=r.get("FS_GPS_TIMEOUT_S"),
        gates=replace(_I, gate_sigma=r.get("EKF_GATE_SD"), reset_after_s=r.get("EKF_RESET_S")),
    )
