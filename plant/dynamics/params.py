"""Airframe parameters of a small helicopter: Gavrilets' X-Cell 60, and the control-to-blade-pitch mapping.

Sources, cited per field:
  [G]   V. Gavrilets, B. Mettler, E. Feron, "Nonlinear model for a small-size acrobatic helicopter", AIAA 2001-4333,
        and Gavrilets, "Dynamic model for a miniature aerobatic helicopter", Handbook of UAVs, Springer 2015.
  [HM]  R. K. Heffley, M. A. Mnich, "Minimum-complexity helicopter simulation math model", NASA CR-177476, 1988.
  [ISA] International Standard Atmosphere, sea level.
  [P]   a choice of this project (no source claims it), kept physically plausible and documented in docs/plant-model.md.
A value marked *unconfirmed* is quoted from [G] but was not checked against a primary source
(docs/plant-model.md, "Parameters and their sources", marks them *u*).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant.dynamics.state import RotorControls


@dataclass(frozen=True, slots=True)
class HeliParams:
    """Everything the minimum-complexity model needs, SI units, angles in radians."""

    # Environment
    air_density_kg_m3: float = 1.225  # [ISA]
    gravity_m_s2: float = 9.80665  # standard gravity

    # Rigid body
    mass_kg: float = 8.2  # [G]
    ixx_kg_m2: float = 0.18  # [G] roll inertia
    iyy_kg_m2: float = 0.34  # [G] pitch inertia
    izz_kg_m2: float = 0.28  # [G] yaw inertia

    # Main rotor (turns clockwise seen from above, as the X-Cell's: its reaction torque yaws the nose left)
    main_rotor_radius_m: float = 0.775  # [G]
    main_rotor_speed_rad_s: float = 167.0  # [G] ~1600 rpm, held constant by an ideal governor [P]
    main_rotor_blades: int = 2  # [G]
    main_rotor_chord_m: float = 0.058  # [G] *unconfirmed*
    main_rotor_lift_slope_per_rad: float = 5.5  # [G] *unconfirmed*
    main_rotor_cd0: float = 0.024  # [G] profile drag coefficient *unconfirmed*
    wake_contraction_eta_w: float = 0.9  # [G] non-ideal wake coefficient eta_w of eq. 6 *unconfirmed*
    hub_height_m: float = 0.235  # [G] hub above the CG
    hub_stiffness_n_m_rad: float = 54.0  # [G] effective torsional stiffness K_beta *unconfirmed*

    # Tip-path-plane flapping (first order, with the stabilizer bar lumped in)
    flapping_tau_s: float = 0.1  # [G] effective rotor time constant tau_e, ~16/(gamma_fb Omega) *unconfirmed*
    lateral_cyclic_gain_rad_rad: float = 4.2  # [G] B_dlat: b1s per rad of lateral cyclic *unconfirmed*
    longitudinal_cyclic_gain_rad_rad: float = 4.2  # [G] A_dlon: a1s per rad of longitudinal cyclic *unconfirmed*
    flap_speed_scale_k_mu: float = 0.2  # [G] K_mu, scales the blow-back derivatives *unconfirmed*

    # Tail rotor (thrust to the left pushes the nose right; spins top blade aft [P])
    tail_gear_ratio: float = 4.66  # [G] tail rotor speed / main rotor speed
    tail_rotor_radius_m: float = 0.13  # [G]
    tail_arm_m: float = 0.91  # [G] tail hub behind the CG
    tail_height_m: float = 0.08  # [G] tail hub above the CG
    tail_rotor_blades: int = 2  # [G]
    tail_rotor_chord_m: float = 0.029  # [G] *unconfirmed*
    tail_rotor_lift_slope_per_rad: float = 5.0  # [G] *unconfirmed*
    tail_rotor_cd0: float = 0.024  # [G] *unconfirmed*

    # Fuselage flat-plate areas (eq. 11)
    fuselage_area_x_m2: float = 0.10  # [G]
    fuselage_area_y_m2: float = 0.22  # [G]
    fuselage_area_z_m2: float = 0.15  # [G]

    # Control mapping: normalized [-1, 1] -> blade pitch, linear between the end points [P]
    collective_min_rad: float = math.radians(-4.0)  # [P] input -1; hover needs about +5.6 deg
    collective_max_rad: float = math.radians(12.0)  # [P] input +1; about 2.7 g of thrust
    lateral_cyclic_max_rad: float = math.radians(6.0)  # [P] +-, at input +-1
    longitudinal_cyclic_max_rad: float = math.radians(6.0)  # [P] +-, at input +-1
    tail_pitch_min_rad: float = math.radians(-8.0)  # [P] input -1
    tail_pitch_max_rad: float = math.radians(24.0)  # [P] input +1; hover needs about +11 deg

    @property
    def vehicle_radius_m(self) -> float:
        """The vehicle's size for collision tests: its main-rotor radius (docs/plant-world.md)."""
        return self.main_rotor_radius_m


def blade_pitch_rad(params: HeliParams, controls: RotorControls) -> tuple[float, float, float, float]:
    """(collective, lateral cyclic, longitudinal cyclic, tail pitch) in radians from sanitized normalized controls."""
    col_mid = 0.5 * (params.collective_max_rad + params.collective_min_rad)
    col_half = 0.5 * (params.collective_max_rad - params.collective_min_rad)
    tail_mid = 0.5 * (params.tail_pitch_max_rad + params.tail_pitch_min_rad)
    tail_half = 0.5 * (params.tail_pitch_max_rad - params.tail_pitch_min_rad)
    return (
        col_mid + col_half * controls.collective,
        params.lateral_cyclic_max_rad * controls.lateral_cyclic,
        params.longitudinal_cyclic_max_rad * controls.longitudinal_cyclic,
        tail_mid + tail_half * controls.tail_pitch,
    )


X_CELL_60 = HeliParams()
