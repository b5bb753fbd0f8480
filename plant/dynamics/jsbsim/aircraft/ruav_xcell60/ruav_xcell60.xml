<?xml version="1.0"?>
<!--
  ruav-hil: X-Cell 60 class small helicopter for JSBSim (docs/plant-jsbsim.md).
  JSBSim integrates the rigid body and the skid contacts; the rotor, tail and fuselage loads come from the
  project's rotor equations (plant/dynamics/heli.py) and are applied as the external force/moment below,
  updated every JSBSim step by plant/dynamics/jsbsim_model.py.
  Structural frame: X aft, Y right, Z up, inches; the CG is the origin.
  Mass and inertia = HeliParams: 8.2 kg, Ixx 0.18, Iyy 0.34, Izz 0.28 kg m^2 (checked by the adapter at load).
-->
<fdm_config name="ruav_xcell60" version="2.0" release="ALPHA">
  <fileheader>
    <author>ruav-hil</author>
    <description>Small helicopter rigid body with skids; rotor loads applied externally</description>
  </fileheader>

  <metrics>
    <wingarea unit="FT2"> 20.22 </wingarea>   <!-- rotor disc, pi 0.775^2 m^2; unused (no aero tables) -->
    <wingspan unit="FT"> 5.085 </wingspan>
    <chord unit="FT"> 0.19 </chord>
    <location name="AERORP" unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="EYEPOINT" unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="VRP" unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="SLUG*FT2"> 0.132761 </ixx>
    <iyy unit="SLUG*FT2"> 0.250770 </iyy>
    <izz unit="SLUG*FT2"> 0.206517 </izz>
    <ixy unit="SLUG*FT2"> 0 </ixy>
    <ixz unit="SLUG*FT2"> 0 </ixz>
    <iyz unit="SLUG*FT2"> 0 </iyz>
    <emptywt unit="LBS"> 18.077843 </emptywt>
    <location name="CG" unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </mass_balance>

  <!-- Skids: four corners 0.20 m fore/aft, 0.18 m left/right, 0.30 m below the CG.
       Spring: 8.2 kg on four points, about 2 mm static deflection (10000 N/m = 685 lbf/ft each);
       damping about 0.8 of critical per corner (230 N s/m = 15.7 lbf s/ft). BOGEY contacts with the brake held
       (set by the adapter) give static friction in both directions: the skids neither slide nor rotate. -->
  <ground_reactions>
    <contact type="BOGEY" name="SKID_LF">
      <location unit="M"> <x> -0.20 </x> <y> -0.18 </y> <z> -0.30 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.6 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 685 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 15.7 </damping_coeff>
      <rolling_friction> 0.8 </rolling_friction> <max_steer unit="DEG"> 0 </max_steer> <brake_group> LEFT </brake_group> <retractable>0</retractable>
    </contact>
    <contact type="BOGEY" name="SKID_RF">
      <location unit="M"> <x> -0.20 </x> <y> 0.18 </y> <z> -0.30 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.6 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 685 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 15.7 </damping_coeff>
      <rolling_friction> 0.8 </rolling_friction> <max_steer unit="DEG"> 0 </max_steer> <brake_group> LEFT </brake_group> <retractable>0</retractable>
    </contact>
    <contact type="BOGEY" name="SKID_LA">
      <location unit="M"> <x> 0.20 </x> <y> -0.18 </y> <z> -0.30 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.6 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 685 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 15.7 </damping_coeff>
      <rolling_friction> 0.8 </rolling_friction> <max_steer unit="DEG"> 0 </max_steer> <brake_group> LEFT </brake_group> <retractable>0</retractable>
    </contact>
    <contact type="BOGEY" name="SKID_RA">
      <location unit="M"> <x> 0.20 </x> <y> 0.18 </y> <z> -0.30 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.6 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 685 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 15.7 </damping_coeff>
      <rolling_friction> 0.8 </rolling_friction> <max_steer unit="DEG"> 0 </max_steer> <brake_group> LEFT </brake_group> <retractable>0</retractable>
    </contact>
  </ground_reactions>

  <propulsion/>

  <!-- Rotor + tail + fuselage loads in body axes (FRD), at the CG; set by the adapter each step through
       external_reactions/rotor/{magnitude,x,y,z} and external_reactions/rotor_moment/{magnitude-lbsft,l,m,n}. -->
  <external_reactions>
    <force name="rotor" frame="BODY" unit="LBS">
      <location unit="IN"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="rotor_moment" frame="BODY" unit="LBSFT">
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
    </moment>
  </external_reactions>

  <aerodynamics>
    <axis name="DRAG"/> <axis name="SIDE"/> <axis name="LIFT"/>
    <axis name="ROLL"/> <axis name="PITCH"/> <axis name="YAW"/>
  </aerodynamics>
</fdm_config>
