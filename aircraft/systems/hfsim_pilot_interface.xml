<?xml version="1.0"?>
<!--
  hfsim: the pilot's hand on the elevator (Eqs 9-10 of Yang et al. 2014).

  Before B the altitude hold's command, from B on the pilot's command, passes through the
  first-order neuromuscular lag 1/(tau_NS s + 1); from B on the motor error is added. The result
  is the elevator deflection the hand asks for, in degrees (positive trailing edge down, nose
  down). hfsim_pitch_sas.xml adds the augmentation and drives the elevator actuator.

  Python writes hfsim/pilot/elevator-cmd-deg and hfsim/pilot/motor-error-deg only at pilot
  events; everything here runs every JSBSim step.
-->
<system name="hfsim-pilot-interface">
  <property value="0">hfsim/pilot/elevator-cmd-deg</property>
  <property value="0">hfsim/pilot/motor-error-deg</property>
  <property value="5.0">hfsim/pilot/neuromuscular-bandwidth-rad_sec</property>
  <property value="0">hfsim/ap/altitude-hold-engaged</property>

  <channel name="Pilot elevator">
    <!-- the hand follows the altitude hold until B, so that the hand-over is bumpless -->
    <switch name="hfsim/pilot/hand-input-deg">
      <default value="hfsim/pilot/elevator-cmd-deg"/>
      <test value="hfsim/ap/elevator-cmd-deg">
        hfsim/ap/altitude-hold-engaged == 1
      </test>
    </switch>

    <!-- Eq 9: C1/(s + C1) with C1 = 1/tau_NS -->
    <lag_filter name="hfsim/pilot/hand-lagged-deg">
      <input>hfsim/pilot/hand-input-deg</input>
      <c1>hfsim/pilot/neuromuscular-bandwidth-rad_sec</c1>
    </lag_filter>

    <!-- Eq 10: the motor error acts only while the pilot flies -->
    <switch name="hfsim/pilot/motor-error-active-deg">
      <default value="hfsim/pilot/motor-error-deg"/>
      <test value="0">
        hfsim/ap/altitude-hold-engaged == 1
      </test>
    </switch>

    <summer name="hfsim/pilot/hand-elevator-deg">
      <input>hfsim/pilot/hand-lagged-deg</input>
      <input>hfsim/pilot/motor-error-active-deg</input>
    </summer>
  </channel>
</system>
