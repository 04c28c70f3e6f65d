<?xml version="1.0"?>
<!--
  hfsim: a twin's second engine follows the first. The autothrottle (hfsim_autothrottle.xml) drives
  fcs/throttle-cmd-norm, which is engine 0's; this sets engine 1's to the same command every step,
  so that the thrust stays symmetric. List it after hfsim_autothrottle in the aircraft's systems.
-->
<system name="hfsim-throttle-follow">
  <channel name="Second engine throttle">
    <pure_gain name="hfsim/at/throttle-engine-1-norm">
      <input>fcs/throttle-cmd-norm</input>
      <gain>1.0</gain>
      <output>fcs/throttle-cmd-norm[1]</output>
    </pure_gain>
  </channel>
</system>
