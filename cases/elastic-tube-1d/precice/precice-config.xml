<?xml version="1.0" encoding="UTF-8" ?>
<!-- The elastic tube (DESIGN.md 6) with the settings of preCICE 3.4.1's reference run
     (../reference/README.md), as a preCICE v3 configuration:
       coupler run precice-config.xml        (then, each in its own folder:)
       cd fluid && python3 fluid.py           cd solid && python3 solid.py -->
<precice-configuration>
  <log>
    <sink filter="%Severity% > debug" format="---[precice] %ColorizedSeverity% %Message%" enabled="true" />
  </log>

  <!-- waveform-degree: preCICE 3's default 1 (linear in time within a window) -->
  <data:scalar name="cross-section" />
  <data:scalar name="pressure" />

  <mesh name="fluid-nodes" dimensions="2">
    <use-data name="cross-section" />
    <use-data name="pressure" />
  </mesh>

  <mesh name="solid-nodes" dimensions="2">
    <use-data name="cross-section" />
    <use-data name="pressure" />
  </mesh>

  <participant name="fluid">
    <provide-mesh name="fluid-nodes" />
    <receive-mesh name="solid-nodes" from="solid" />
    <write-data name="pressure" mesh="fluid-nodes" />
    <read-data name="cross-section" mesh="fluid-nodes" />
    <mapping:nearest-neighbor direction="write" from="fluid-nodes" to="solid-nodes" constraint="consistent" />
    <mapping:nearest-neighbor direction="read" from="solid-nodes" to="fluid-nodes" constraint="consistent" />
  </participant>

  <participant name="solid">
    <provide-mesh name="solid-nodes" />
    <write-data name="cross-section" mesh="solid-nodes" />
    <read-data name="pressure" mesh="solid-nodes" />
  </participant>

  <m2n:sockets acceptor="fluid" connector="solid" exchange-directory=".." />

  <coupling-scheme:serial-implicit>
    <participants first="fluid" second="solid" />
    <max-time value="1.0" />
    <time-window-size value="0.01" />
    <max-iterations value="40" />
    <exchange data="pressure" mesh="solid-nodes" from="fluid" to="solid" />
    <exchange data="cross-section" mesh="solid-nodes" from="solid" to="fluid" initialize="yes" />
    <relative-convergence-measure data="pressure" mesh="solid-nodes" limit="1e-5" strict="1" />
    <relative-convergence-measure data="cross-section" mesh="solid-nodes" limit="1e-5" strict="1" />
    <acceleration:IQN-ILS>
      <data name="cross-section" mesh="solid-nodes" />
      <initial-relaxation value="0.01" />
      <max-used-iterations value="50" />
      <time-windows-reused value="8" />
      <filter type="QR2" limit="1e-3" />
      <preconditioner type="constant" />
    </acceleration:IQN-ILS>
  </coupling-scheme:serial-implicit>
</precice-configuration>
