<?xml version="1.0"?>
<!--
  hfsim: altitude hold, from A until the hand-over at B (hfsim/ap/altitude-hold-engaged).

      pitch_cmd = pitch_trim + clip(K_h * (h_target - h) - K_hdot * hdot, +-5 deg)
      elevator  = PI(pitch - pitch_cmd)          [deg, positive nose down]

  The command goes to the pilot interface, which passes it through the hand's lag so that the
  pilot takes over from exactly where the autopilot left the elevator.

  The channel runs while hfsim/ap/active is 1: the flight sets it to 0 at B, where the pilot
  interface stops reading the command, so that the hold costs nothing from B to D.
-->
<system name="hfsim-altitude-hold">
  <property value="9842.52">hfsim/ap/altitude-target-ft</property>
  <property value="0">hfsim/ap/pitch-trim-deg</property>
  <property value="0.02">hfsim/ap/altitude-gain-deg_ft</property>
  <property value="0.05">hfsim/ap/climb-rate-gain-deg_fps</property>
  <property value="1.5">hfsim/ap/pitch-kp-deg_deg</property>
  <property value="0.5">hfsim/ap/pitch-ki-deg_degs</property>
  <property value="1">hfsim/ap/active</property>

  <channel name="Altitude hold" execute="hfsim/ap/active">
    <fcs_function name="hfsim/ap/pitch-offset-deg">
      <function>
        <difference>
          <product>
            <property>hfsim/ap/altitude-gain-deg_ft</property>
            <difference>
              <property>hfsim/ap/altitude-target-ft</property>
              <property>position/h-sl-ft</property>
            </difference>
          </product>
          <product>
            <property>hfsim/ap/climb-rate-gain-deg_fps</property>
            <property>velocities/h-dot-fps</property>
          </product>
        </difference>
      </function>
      <clipto>
        <min>-5.0</min>
        <max>5.0</max>
      </clipto>
    </fcs_function>

    <summer name="hfsim/ap/pitch-error-deg">
      <input>attitude/theta-deg</input>
      <input>-hfsim/ap/pitch-trim-deg</input>
      <input>-hfsim/ap/pitch-offset-deg</input>
    </summer>

    <!-- JSBSim's pid integrates while its trigger is 0 and resets it while < 0 -->
    <fcs_function name="hfsim/ap/integrator-trigger">
      <function>
        <difference>
          <property>hfsim/ap/altitude-hold-engaged</property>
          <value>1</value>
        </difference>
      </function>
    </fcs_function>

    <pid name="hfsim/ap/elevator-cmd-deg">
      <trigger>hfsim/ap/integrator-trigger</trigger>
      <input>hfsim/ap/pitch-error-deg</input>
      <kp>hfsim/ap/pitch-kp-deg_deg</kp>
      <ki>hfsim/ap/pitch-ki-deg_degs</ki>
      <kd>0.0</kd>
      <clipto>
        <min>-15.0</min>
        <max>15.0</max>
      </clipto>
    </pid>
  </channel>
</system>
