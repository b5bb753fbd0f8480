"""JSBSim backend behind the `Dynamics` protocol (issue 7; docs/plant-jsbsim.md).

JSBSim integrates the rigid body and the skid contacts of the shipped aircraft `ruav_xcell60`; the rotor, tail and
fuselage loads come from the custom model's rotor equations (`SmallHelicopter.loads`) and are applied as one
external body force and one external body moment, refreshed every JSBSim step. The flapping (a1s, b1s) is
integrated here (explicit Euler at the JSBSim step, the rate from the same equations); the inflows are the
converged fixed points of eq. 6, carried in the state as warm starts. JSBSim works in ft, slug, lbf: every
conversion stays in this module.

Wind: the wind given to `step` (steady and gusts) is written into JSBSim's atmosphere (atmosphere/wind-*-fps);
with `turbulence` set, JSBSim adds its own Milspec Dryden turbulence (turb-type 3, W20 from the intensity); the
rotor loads see the body velocity through JSBSim's total wind (atmosphere/total-wind-*-fps).

JSBSim is stateful: one FGFDMExec per vehicle. The model keeps a pool of them keyed by the state each returned
last; a state it did not return (a new vehicle, a reset) re-initializes a free FGFDMExec from that state.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from plant.dynamics.controls import sanitize_controls
from plant.dynamics.heli import SmallHelicopter, rotate_ned_to_body
from plant.dynamics.params import HeliParams
from plant.dynamics.state import CALM, RotorControls, RotorcraftState, Vec3
from plant.dynamics.trim import euler_from_quat, quat_from_euler

ROOT_DIR = Path(__file__).resolve().parent / "jsbsim"
AIRCRAFT = "ruav_xcell60"

FT_M = 0.3048
LBF_N = 4.4482216152605
KG_LB = 0.45359237
SLUG_KG = LBF_N / FT_M  # 14.5939 kg
SLUG_FT2_KG_M2 = SLUG_KG * FT_M * FT_M  # 1.35582 kg m^2
LBF_FT_N_M = LBF_N * FT_M

# Skid geometry of the aircraft file: the contact points 0.30 m below the CG, about 2 mm static deflection.
SKID_DEPTH_M = 0.30
STATIC_DEFLECTION_M = 8.2 * 9.80665 / (4.0 * 685.0 * LBF_N / FT_M)
KT_FPS = 1852.0 / 3600.0 / FT_M
# MIL-F-8785C's intensities as JSBSim's Milspec inputs: W20 (kt, used below 1000 ft) and the probability-of-
# exceedance severity (used above 2000 ft): light 10^-2 = 3, moderate 10^-3 = 4, severe 10^-5 = 6.
TURBULENCE_MILSPEC = {"light": (15.0, 3), "moderate": (30.0, 4), "severe": (45.0, 6)}
TURB_TYPE_MILSPEC = 3
# WGS84, for lat/lon -> local north/east around the initial point (the flights span a few km at most).
_A_M = 6378137.0
_E2 = 6.69437999014e-3


class JSBSimModelError(RuntimeError):
    """The JSBSim aircraft cannot be used: missing or broken file, or mass properties unlike HeliParams."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"JSBSim aircraft {path}: {reason}")
        self.path = path


@dataclass(frozen=True, slots=True)
class _Origin:
    """The geodetic point where JSBSim's local frame has NED (0, 0, 0), and the metres per radian there."""

    lat_rad: float
    lon_rad: float
    north_m_per_rad: float
    east_m_per_rad: float


def _origin(lat_rad: float, lon_rad: float) -> _Origin:
    s2 = math.sin(lat_rad) ** 2
    w = math.sqrt(1.0 - _E2 * s2)
    return _Origin(lat_rad, lon_rad, _A_M * (1.0 - _E2) / (w * w * w), _A_M / w * math.cos(lat_rad))


class _Vehicle:
    """One FGFDMExec with the adapter's own states (flapping, inflows) and its last returned state."""

    __slots__ = ("fdm", "last", "flapping", "inflow_m_s", "tail_inflow_m_s", "origin_ne_m", "used", "wind_ned_m_s")

    def __init__(self, fdm: Any) -> None:
        self.fdm = fdm
        self.wind_ned_m_s: Vec3 = CALM  # JSBSim's total wind (steady, gusts, turbulence) at the last step
        self.last: RotorcraftState | None = None
        self.flapping = (0.0, 0.0)
        self.inflow_m_s = 0.0
        self.tail_inflow_m_s = 0.0
        self.origin_ne_m = (0.0, 0.0)
        self.used = 0


class JSBSimHelicopter:
    """The `Dynamics` protocol over JSBSim. Not pure (JSBSim keeps the state), but deterministic per vehicle.

    jsbsim_dt_s: JSBSim's own step; the outer dt is run as whole JSBSim steps (4 ms -> 2 steps of 2 ms).
    turbulence: "none" or a MIL-F-8785C intensity ("light", "moderate", "severe") for JSBSim's Milspec model;
    seed: its random seed; the n-th FGFDMExec built gets seed + n (one per vehicle, in the order they first step).
    """

    def __init__(
        self,
        params: HeliParams | None = None,
        jsbsim_dt_s: float = 0.002,
        root_dir: Path | None = None,
        aircraft: str = AIRCRAFT,
        turbulence: str = "none",
        seed: int = 0,
    ) -> None:
        if turbulence != "none" and turbulence not in TURBULENCE_MILSPEC:
            raise ValueError(f"turbulence must be none, {', '.join(TURBULENCE_MILSPEC)}, got {turbulence!r}")
        self.turbulence = turbulence
        self.seed = int(seed)
        self._built = 0
        self.params = params if params is not None else HeliParams()
        self.rotor = SmallHelicopter(self.params)  # the rotor equations; its integrator is not used
        self.jsbsim_dt_s = float(jsbsim_dt_s)
        self.root_dir = Path(root_dir) if root_dir is not None else ROOT_DIR
        self.aircraft = aircraft
        self.aircraft_path = self.root_dir / "aircraft" / aircraft / f"{aircraft}.xml"
        self.origin = _origin(math.radians(45.0), 0.0)  # WGS84 gravity there is 9.806 m/s^2, as HeliParams
        self._pool: dict[int, _Vehicle] = {}  # id(last returned state) -> vehicle
        self._free: list[_Vehicle] = []
        self._clock = 0
        self._free.append(self._new_fdm())  # fail at construction, not in the first step

    @property
    def vehicle_radius_m(self) -> float:
        return self.params.vehicle_radius_m

    @property
    def makes_turbulence(self) -> bool:
        return self.turbulence != "none"

    # ----------------------------------------------------------------------------------------------- JSBSim set-up
    def _new_fdm(self) -> _Vehicle:
        if not self.aircraft_path.is_file():
            raise JSBSimModelError(self.aircraft_path, "no such file")
        import jsbsim  # heavy import, only when this model is chosen

        os.environ.setdefault("JSBSIM_DEBUG", "0")
        jsbsim.FGJSBBase().debug_lvl = 0  # silence the banner and the load messages
        fdm = jsbsim.FGFDMExec(str(self.root_dir))
        fdm.set_debug_level(0)
        try:
            ok = fdm.load_model(self.aircraft)
        except Exception as exc:  # JSBSim raises its own BaseError on XML it cannot parse
            raise JSBSimModelError(self.aircraft_path, f"cannot load ({exc})") from exc
        if not ok:
            raise JSBSimModelError(self.aircraft_path, "JSBSim cannot load it")
        fdm.set_dt(self.jsbsim_dt_s)
        if self.turbulence != "none":
            w20_kt, severity = TURBULENCE_MILSPEC[self.turbulence]
            fdm["atmosphere/turb-type"] = TURB_TYPE_MILSPEC
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = w20_kt * KT_FPS
            fdm["atmosphere/turbulence/milspec/severity"] = severity
        fdm["fcs/left-brake-cmd-norm"] = 1.0  # skids: the brake group held makes the contacts' friction static
        veh = _Vehicle(fdm)
        self._init_ic(veh, RotorcraftState())
        # Set after run_ic (before, it does not take). JSBSim's minstd engine treats 0 as 1: a hash of (seed, n)
        # in [1, 2^31 - 2] keeps every vehicle of every run its own sequence.
        words = np.random.SeedSequence((self.seed, self._built)).generate_state(1)
        fdm["atmosphere/randomseed"] = float(1 + int(words[0]) % (2**31 - 2))
        self._built += 1
        mass_kg = fdm["inertia/mass-slugs"] * SLUG_KG
        inertia = tuple(fdm[f"inertia/i{a}-slugs_ft2"] * SLUG_FT2_KG_M2 for a in ("xx", "yy", "zz"))
        p = self.params
        want = (p.mass_kg, p.ixx_kg_m2, p.iyy_kg_m2, p.izz_kg_m2)
        if any(abs(a - b) > 1e-3 * b for a, b in zip((mass_kg, *inertia), want, strict=True)):
            raise JSBSimModelError(
                self.aircraft_path, f"mass/inertia {(mass_kg, *inertia)} differ from HeliParams {want}"
            )
        return veh

    def _init_ic(self, veh: _Vehicle, state: RotorcraftState) -> None:
        """Re-initialize JSBSim at this state (ic/ properties + run_ic); its NE offset is kept by the adapter."""
        fdm = veh.fdm
        o = self.origin
        roll, pitch, yaw = euler_from_quat(state.attitude_q)
        on_ground = state.on_ground and state.position_ned_m[2] >= -1e-3
        height_m = max(0.0, -state.position_ned_m[2])
        fdm["ic/lat-geod-rad"] = o.lat_rad
        fdm["ic/long-gc-rad"] = o.lon_rad
        fdm["ic/terrain-elevation-ft"] = 0.0
        fdm["ic/h-agl-ft"] = (height_m + SKID_DEPTH_M - STATIC_DEFLECTION_M) / FT_M
        fdm["ic/phi-rad"] = 0.0 if on_ground else roll
        fdm["ic/theta-rad"] = 0.0 if on_ground else pitch
        fdm["ic/psi-true-rad"] = yaw % (2.0 * math.pi)
        vn, ve, vd = (0.0, 0.0, 0.0) if on_ground else state.velocity_ned_m_s
        fdm["ic/vn-fps"] = vn / FT_M
        fdm["ic/ve-fps"] = ve / FT_M
        fdm["ic/vd-fps"] = vd / FT_M
        pr, qr, rr = (0.0, 0.0, 0.0) if on_ground else state.body_rates_frd_rad_s
        fdm["ic/p-rad_sec"] = pr
        fdm["ic/q-rad_sec"] = qr
        fdm["ic/r-rad_sec"] = rr
        self._set_loads(fdm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        if not fdm.run_ic():
            raise JSBSimModelError(self.aircraft_path, "run_ic failed")
        veh.origin_ne_m = (state.position_ned_m[0], state.position_ned_m[1])
        veh.flapping = state.flapping_rad
        veh.inflow_m_s = state.inflow_m_s
        veh.tail_inflow_m_s = state.tail_inflow_m_s

    @staticmethod
    def _set_loads(fdm: Any, force_frd_n: Vec3, moment_frd_n_m: Vec3) -> None:
        fx, fy, fz = (f / LBF_N for f in force_frd_n)
        mag = math.sqrt(fx * fx + fy * fy + fz * fz)
        if mag > 0.0:
            fdm["external_reactions/rotor/x"] = fx / mag
            fdm["external_reactions/rotor/y"] = fy / mag
            fdm["external_reactions/rotor/z"] = fz / mag
        fdm["external_reactions/rotor/magnitude"] = mag
        mx, my, mz = (m / LBF_FT_N_M for m in moment_frd_n_m)
        mag = math.sqrt(mx * mx + my * my + mz * mz)
        if mag > 0.0:
            fdm["external_reactions/rotor_moment/l"] = mx / mag
            fdm["external_reactions/rotor_moment/m"] = my / mag
            fdm["external_reactions/rotor_moment/n"] = mz / mag
        fdm["external_reactions/rotor_moment/magnitude-lbsft"] = mag

    # ----------------------------------------------------------------------------------------------- reading back
    def _read_state(self, veh: _Vehicle) -> RotorcraftState:
        fdm = veh.fdm
        o = self.origin
        north = (fdm["position/lat-geod-rad"] - o.lat_rad) * o.north_m_per_rad + veh.origin_ne_m[0]
        dlon = math.remainder(fdm["position/long-gc-rad"] - o.lon_rad, 2.0 * math.pi)
        east = dlon * o.east_m_per_rad + veh.origin_ne_m[1]
        down = -(fdm["position/h-agl-ft"] * FT_M - SKID_DEPTH_M + STATIC_DEFLECTION_M)
        q = quat_from_euler(fdm["attitude/phi-rad"], fdm["attitude/theta-rad"], fdm["attitude/psi-rad"])
        if q[0] < 0.0:  # psi in [0, 2 pi): keep the scalar part positive, as the custom model's
            q = (-q[0], -q[1], -q[2], -q[3])
        on_ground = bool(fdm["gear/wow"]) or down >= -1e-3
        return RotorcraftState(
            (north, east, down),
            (fdm["velocities/v-north-fps"] * FT_M, fdm["velocities/v-east-fps"] * FT_M,
             fdm["velocities/v-down-fps"] * FT_M),
            q,
            (fdm["velocities/p-rad_sec"], fdm["velocities/q-rad_sec"], fdm["velocities/r-rad_sec"]),
            veh.flapping,
            veh.inflow_m_s,
            on_ground,
            veh.tail_inflow_m_s,
        )  # fmt: skip

    # ----------------------------------------------------------------------------------------------- pool
    def _vehicle_for(self, state: RotorcraftState) -> _Vehicle:
        veh = self._pool.pop(id(state), None)
        if veh is not None and veh.last is state:
            return veh
        if veh is not None:  # an id reused by another object: that FGFDMExec is free again
            self._free.append(veh)
        # Recycle a vehicle that missed a whole round (its owner was dropped, e.g. a Simulation restart).
        for key, other in list(self._pool.items()):
            if other.used < self._clock - len(self._pool) - 1:
                del self._pool[key]
                self._free.append(other)
        veh = self._free.pop() if self._free else self._new_fdm()
        self._init_ic(veh, state)
        return veh

    # ----------------------------------------------------------------------------------------------- protocol
    def step(
        self, state: RotorcraftState, controls: RotorControls, dt_s: float, wind_ned_m_s: Vec3 = CALM
    ) -> RotorcraftState:
        """Advance by dt_s with the controls and the wind held; JSBSim runs whole steps of jsbsim_dt_s (at least
        one). The wind goes into JSBSim's atmosphere; its turbulence (if any) is added there."""
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            if dt_s == 0.0:
                return state
            raise ValueError(f"dt_s must be positive and finite, got {dt_s!r}")
        controls, _ = sanitize_controls(controls)
        veh = self._vehicle_for(state)
        fdm = veh.fdm
        h = self.jsbsim_dt_s
        cur = self._read_state(veh)
        fdm["atmosphere/wind-north-fps"] = wind_ned_m_s[0] / FT_M
        fdm["atmosphere/wind-east-fps"] = wind_ned_m_s[1] / FT_M
        fdm["atmosphere/wind-down-fps"] = wind_ned_m_s[2] / FT_M
        if not self.makes_turbulence or veh.last is not state:  # a fresh instance has no total wind of its own yet
            veh.wind_ned_m_s = wind_ned_m_s
        for _ in range(max(1, round(dt_s / h))):
            loads = self.rotor.loads(cur, controls, veh.wind_ned_m_s)
            self._set_loads(fdm, loads.aero_force_frd_n, loads.moment_frd_n_m)
            fdm.run()
            veh.wind_ned_m_s = (fdm["atmosphere/total-wind-north-fps"] * FT_M,
                                fdm["atmosphere/total-wind-east-fps"] * FT_M,
                                fdm["atmosphere/total-wind-down-fps"] * FT_M)  # fmt: skip
            da, db = loads.flapping_rate_rad_s
            veh.flapping = (veh.flapping[0] + h * da, veh.flapping[1] + h * db)
            veh.inflow_m_s, veh.tail_inflow_m_s = loads.inflow_m_s, loads.tail_inflow_m_s
            cur = self._read_state(veh)
        self._clock += 1
        veh.used = self._clock
        veh.last = cur
        self._pool[id(cur)] = veh
        return cur

    def specific_force_frd_m_s2(
        self, state: RotorcraftState, controls: RotorControls, wind_ned_m_s: Vec3 = CALM
    ) -> Vec3:
        """(aero + ground reaction) / m in body axes; the ground reaction and the wind are JSBSim's when it owns
        this state (its total wind, turbulence included), else the wind given."""
        veh = self._pool.get(id(state))
        owned = veh is not None and veh.last is state
        loads = self.rotor.loads(state, controls, veh.wind_ned_m_s if owned else wind_ned_m_s)
        inv_m = 1.0 / self.params.mass_kg
        fx, fy, fz = (f * inv_m for f in loads.aero_force_frd_n)
        if owned:
            k = LBF_N * inv_m
            fdm = veh.fdm
            return (fx + fdm["forces/fbx-gear-lbs"] * k, fy + fdm["forces/fby-gear-lbs"] * k,
                    fz + fdm["forces/fbz-gear-lbs"] * k)  # fmt: skip
        if state.on_ground:  # not one of ours (e.g. the first sample): at rest the skids cancel gravity
            g = rotate_ned_to_body(state.attitude_q, (0.0, 0.0, self.params.gravity_m_s2))
            down = self.rotor._deriv_down_accel(state, fx, fy, fz)
            if down >= 0.0:
                return (-g[0], -g[1], -g[2])
        return (fx, fy, fz)
