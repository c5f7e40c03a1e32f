<?xml version="1.0"?>
<!--
  ACOAPF cooperative-search dialect: ArduPilot's dialect plus the search sensor's reports
  and the ground station's search records. Generated with pymavlink's mavgen into
  pymavlink/dialects/v20/acoapf.py, so `mavlogdump.py -dialect acoapf LOG` decodes every
  message of a mission log. Message ids 43000-43004 are unused by every dialect pymavlink
  ships.
-->
<mavlink>
  <include>ardupilotmega.xml</include>
  <version>3</version>
  <dialect>43</dialect>
  <enums>
    <enum name="SEARCH_RULE">
      <description>Which ACOAPF rule chose a decision.</description>
      <entry value="0" name="SEARCH_RULE_HEURISTIC">
        <description>Eq. 14: pheromone and coverage gain.</description>
      </entry>
      <entry value="1" name="SEARCH_RULE_DETERMINISTIC">
        <description>Eq. 13: along the potential force.</description>
      </entry>
      <entry value="2" name="SEARCH_RULE_ESCAPE">
        <description>N_T rule: towards the nearest unsearched cell.</description>
      </entry>
      <entry value="3" name="SEARCH_RULE_HOLD">
        <description>No admissible neighbour: stay on the current cell.</description>
      </entry>
      <entry value="4" name="SEARCH_RULE_LOST">
        <description>Not a decision: the UAV was declared lost and left the search.</description>
      </entry>
      <entry value="5" name="SEARCH_RULE_END">
        <description>Not a decision: the UAV's last scan was taken in; its search is over.</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="43000" name="SEARCH_SCAN">
      <description>One scan of the search sensor, taken when the vehicle passed the centre of a grid cell. Every cell whose centre lies within radius of the scanned cell's centre was looked at; the cells listed by their offsets gave a detection, all others did not. A scan with more detections than fit is sent in several parts with the same scan_seq.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (time since system boot).</field>
      <field type="uint16_t" name="scan_seq">Scan counter of this vehicle, from 0.</field>
      <field type="uint16_t" name="cell_x">Scanned cell, column (east) index in the search grid.</field>
      <field type="uint16_t" name="cell_y">Scanned cell, row (north) index in the search grid.</field>
      <field type="int32_t" name="lat" units="degE7">Vehicle latitude when the scan was taken.</field>
      <field type="int32_t" name="lon" units="degE7">Vehicle longitude when the scan was taken.</field>
      <field type="float" name="radius" units="m">Sensor radius R used for this scan.</field>
      <field type="uint8_t" name="part">Index of this part, from 0.</field>
      <field type="uint8_t" name="parts">Number of parts of this scan.</field>
      <field type="uint8_t" name="det_count">Detections listed in this part.</field>
      <field type="int8_t[40]" name="det_dx">Column offsets of the cells that gave a detection.</field>
      <field type="int8_t[40]" name="det_dy">Row offsets of the cells that gave a detection.</field>
      <extensions/>
      <field type="uint8_t" name="threats">Number of SEARCH_THREAT messages sent with this scan (same scan_seq), so that a receiver knows the scan is whole; 0 for none.</field>
    </message>
    <message id="43001" name="SEARCH_THREAT">
      <description>A threat seen by the search sensor (any part of its disc within the sensor radius), sent with the scan that saw it.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (time since system boot).</field>
      <field type="uint16_t" name="scan_seq">The scan that saw it.</field>
      <field type="uint8_t" name="threat_id">Identifier of the threat, stable across scans.</field>
      <field type="int32_t" name="lat" units="degE7">Latitude of the threat's centre.</field>
      <field type="int32_t" name="lon" units="degE7">Longitude of the threat's centre.</field>
      <field type="float" name="radius" units="m">Radius of the threat's disc.</field>
    </message>
    <message id="43002" name="SEARCH_MISSION">
      <description>Ground station: the search mission being flown, sent at start so that a log describes itself.</description>
      <field type="uint32_t" name="mission_hash">Fingerprint of the mission file (without its ground truth).</field>
      <field type="uint32_t" name="seed">Seed of the agents' tie-breaking.</field>
      <field type="int32_t" name="origin_lat" units="degE7">Latitude of the grid's south-west corner.</field>
      <field type="int32_t" name="origin_lon" units="degE7">Longitude of the grid's south-west corner.</field>
      <field type="float" name="cell_size" units="m">Grid cell size.</field>
      <field type="float" name="sensor_radius" units="m">Sensor radius R.</field>
      <field type="float" name="d_min" units="m">Minimum separation of the UAVs' paths (scoring of collisions).</field>
      <field type="uint16_t" name="cols">Grid columns (east).</field>
      <field type="uint16_t" name="rows">Grid rows (north).</field>
      <field type="uint16_t" name="steps">Decision steps of the search.</field>
      <field type="uint8_t" name="uav_count">Number of UAVs in the mission.</field>
      <field type="uint8_t" name="search_case">1 or 2, the paper's case.</field>
      <field type="char[16]" name="name">Mission name.</field>
      <extensions/>
      <field type="uint8_t" name="method">Search method: 0 the paper's ACOAPF (search_case gives the case), other values as swarm_common.mission.METHOD_IDS.</field>
    </message>
    <message id="43003" name="SEARCH_DECISION">
      <description>Ground station: one entry of the planner's decision journal, normally one ACOAPF decision of one UAV's agent, sent with its position target. Entries with the same batch were decided together: their scans were shared first, then they decided in system-id order.</description>
      <field type="uint8_t" name="uav_sysid">System id of the UAV the decision is for.</field>
      <field type="uint16_t" name="batch">Decision batch (round) counter, from 0.</field>
      <field type="uint16_t" name="step">Decision step, from 0.</field>
      <field type="uint16_t" name="scan_seq">The UAV's scan that the decision used.</field>
      <field type="uint16_t" name="from_x">Current cell, column.</field>
      <field type="uint16_t" name="from_y">Current cell, row.</field>
      <field type="uint16_t" name="to_x">Next cell, column.</field>
      <field type="uint16_t" name="to_y">Next cell, row.</field>
      <field type="uint8_t" name="rule" enum="SEARCH_RULE">Rule that chose the next cell.</field>
      <field type="float" name="known_coverage">Fraction of the grid this agent knows to be searched.</field>
    </message>
    <message id="43004" name="SEARCH_TARGET">
      <description>Ground station: a UAV's agent confirmed a target in a cell.</description>
      <field type="uint8_t" name="uav_sysid">System id of the UAV whose agent confirmed it.</field>
      <field type="uint16_t" name="step">Decision step of the confirmation.</field>
      <field type="uint16_t" name="cell_x">Cell, column.</field>
      <field type="uint16_t" name="cell_y">Cell, row.</field>
      <field type="float" name="probability">Target probability at confirmation.</field>
    </message>
  </messages>
</mavlink>
