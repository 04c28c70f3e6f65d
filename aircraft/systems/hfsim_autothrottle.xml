<?xml version="1.0"?>
<!--
  hfsim: autothrottle, holding true airspeed for the whole flight.

      throttle = throttle_trim + PI(v_target - v_true)      clipped to [0, 1]

  While hfsim/at/engaged is 0 (during the trim at A) the throttle command is passed through
  untouched, so that JSBSim's trim sets it.
-->
<system name="hfsim-autothrottle">
  <property value="0">hfsim/at/engaged</property>
  <property value="862.86">hfsim/at/speed-target-fps</property>
  <property value="0.5">hfsim/at/throttle-trim-norm</property>
  <property value="0.01">hfsim/at/kp-per-fps</property>
  <property value="0.002">hfsim/at/ki-per-ft</property>

  <channel name="Autothrottle">
    <summer name="hfsim/at/speed-error-fps">
      <input>hfsim/at/speed-target-fps</input>
      <input>-velocities/vt-fps</input>
    </summer>

    <!-- JSBSim's pid integrates while its trigger is 0 and resets it while < 0 -->
    <fcs_function name="hfsim/at/integrator-trigger">
      <function>
        <difference>
          <property>hfsim/at/engaged</property>
          <value>1</value>
        </difference>
      </function>
    </fcs_function>

    <pid name="hfsim/at/pi-norm">
      <trigger>hfsim/at/integrator-trigger</trigger>
      <input>hfsim/at/speed-error-fps</input>
      <kp>hfsim/at/kp-per-fps</kp>
      <ki>hfsim/at/ki-per-ft</ki>
      <kd>0.0</kd>
      <clipto>
        <min>-1.0</min>
        <max>1.0</max>
      </clipto>
    </pid>

    <summer name="hfsim/at/throttle-demand-norm">
      <input>hfsim/at/throttle-trim-norm</input>
      <input>hfsim/at/pi-norm</input>
      <clipto>
        <min>0.0</min>
        <max>1.0</max>
      </clipto>
    </summer>

    <switch name="hfsim/at/throttle-out-norm">
      <default value="fcs/throttle-cmd-norm"/>
      <test value="hfsim/at/throttle-demand-norm">
        hfsim/at/engaged == 1
      </test>
      <output>fcs/throttle-cmd-norm</output>
    </switch>
  </channel>
</system>
