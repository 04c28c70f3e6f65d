<?xml version="1.0"?>
<!--
  hfsim: wing leveler for the whole flight (the pilot flies pitch only). With
  fcs/fbw-override = 1 the stock roll channel is a direct aileron path; this holds the bank at
  zero with bank and roll-rate feedback:

      aileron_cmd_norm = -(K_phi * phi + K_p * p)
-->
<system name="hfsim-wing-leveler">
  <property value="0.05">hfsim/wl/bank-gain-per-deg</property>
  <property value="0.02">hfsim/wl/roll-rate-gain-per-degps</property>

  <channel name="Wing leveler">
    <fcs_function name="hfsim/wl/aileron-cmd-norm">
      <function>
        <product>
          <value>-1.0</value>
          <sum>
            <product>
              <property>hfsim/wl/bank-gain-per-deg</property>
              <property>attitude/phi-deg</property>
            </product>
            <product>
              <property>hfsim/wl/roll-rate-gain-per-degps</property>
              <property>velocities/p-aero-rad_sec</property>
              <value>57.29577951308232</value>
            </product>
          </sum>
        </product>
      </function>
      <clipto>
        <min>-1.0</min>
        <max>1.0</max>
      </clipto>
      <output>fcs/aileron-cmd-norm</output>
    </fcs_function>
  </channel>
</system>
