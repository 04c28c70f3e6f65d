<?xml version="1.0"?>
<!--
  hfsim: pitch stability augmentation on the F-16's direct elevator path (fcs/fbw-override = 1).

  The bare F-16 is statically unstable in pitch (the error doubles about every 0.8 s), and the
  stock fly-by-wire turns the stick into a pitch-rate command. This SAS gives the airframe the
  stiffness and damping of a conventional aircraft, so that a held elevator deflection settles to
  a new trim:

      elevator = hand + K_alpha * alpha + K_q * q      [deg]

  The trim at A absorbs K_alpha * alpha_trim into fcs/pitch-trim-cmd-norm. The actuator adds the
  surface's rate limit and saturation (the aircraft file's elevator_range_deg); its output is
  normalised to the stock command (elevator_scale_deg: the deflection at -1 and at +1, which the
  stock maps piecewise). The values below are the F-16's; the aircraft file's [sas] sets them.
-->
<system name="hfsim-pitch-sas">
  <property value="2.0">hfsim/sas/alpha-gain-deg_deg</property>
  <property value="0.6">hfsim/sas/pitch-rate-gain-deg_degps</property>
  <property value="60.0">hfsim/sas/elevator-rate-limit-deg_sec</property>
  <property value="-25.0">hfsim/sas/elevator-min-deg</property>
  <property value="25.0">hfsim/sas/elevator-max-deg</property>
  <property value="0.04">hfsim/sas/elevator-norm-per-deg-up</property>
  <property value="0.04">hfsim/sas/elevator-norm-per-deg-down</property>

  <channel name="Pitch SAS">
    <fcs_function name="hfsim/sas/alpha-term-deg">
      <function>
        <product>
          <property>hfsim/sas/alpha-gain-deg_deg</property>
          <property>aero/alpha-deg</property>
        </product>
      </function>
    </fcs_function>

    <fcs_function name="hfsim/sas/pitch-rate-term-deg">
      <function>
        <product>
          <property>hfsim/sas/pitch-rate-gain-deg_degps</property>
          <property>velocities/q-aero-rad_sec</property>
          <value>57.29577951308232</value>
        </product>
      </function>
    </fcs_function>

    <summer name="hfsim/sas/elevator-demand-deg">
      <input>hfsim/pilot/hand-elevator-deg</input>
      <input>hfsim/sas/alpha-term-deg</input>
      <input>hfsim/sas/pitch-rate-term-deg</input>
    </summer>

    <actuator name="hfsim/sas/elevator-actuator-deg">
      <input>hfsim/sas/elevator-demand-deg</input>
      <rate_limit>hfsim/sas/elevator-rate-limit-deg_sec</rate_limit>
      <clipto>
        <min>hfsim/sas/elevator-min-deg</min>
        <max>hfsim/sas/elevator-max-deg</max>
      </clipto>
    </actuator>

    <!-- the F-16's stock range is +-0.436 rad = +-25 deg for a normalised command of +-1 -->
    <fcs_function name="hfsim/sas/elevator-cmd-norm">
      <function>
        <product>
          <property>hfsim/sas/elevator-actuator-deg</property>
          <ifthen>
            <lt>
              <property>hfsim/sas/elevator-actuator-deg</property>
              <value>0.0</value>
            </lt>
            <property>hfsim/sas/elevator-norm-per-deg-up</property>
            <property>hfsim/sas/elevator-norm-per-deg-down</property>
          </ifthen>
        </product>
      </function>
      <output>fcs/elevator-cmd-norm</output>
    </fcs_function>
  </channel>
</system>
