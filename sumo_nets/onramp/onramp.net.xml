<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-12T08:03:45.359696+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="onramp.nod.xml"/>
        <edge-files value="onramp.edg.xml"/>
        <connection-files value="onramp.con.xml"/>
    </input>

    <output>
        <output-file value="onramp.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,120.00" convBoundary="0.00,0.00,10000.00,120.00" origBoundary="0.00,-120.00,10000.00,0.00" projParameter="!"/>

    <edge id=":m1_0" function="internal">
        <lane id=":m1_0_0" index="0" speed="29.16" length="3.24" shape="1934.52,108.56 1935.47,108.70 1936.12,108.77 1936.78,108.80 1937.74,108.80"/>
    </edge>
    <edge id=":m1_1" function="internal">
        <lane id=":m1_1_0" index="0" speed="36.11" length="3.24" shape="1934.50,112.00 1937.74,112.00"/>
        <lane id=":m1_1_1" index="1" speed="36.11" length="3.24" shape="1934.50,115.20 1937.74,115.20"/>
        <lane id=":m1_1_2" index="2" speed="36.11" length="3.24" shape="1934.50,118.40 1937.74,118.40"/>
    </edge>
    <edge id=":m2_0" function="internal">
        <lane id=":m2_0_0" index="0" speed="36.11" length="8.20" shape="2296.00,108.80 2298.46,109.30 2300.00,110.40 2301.54,111.50 2304.00,112.00"/>
        <lane id=":m2_0_1" index="1" speed="36.11" length="8.20" shape="2296.00,112.00 2304.00,112.00"/>
        <lane id=":m2_0_2" index="2" speed="36.11" length="8.20" shape="2296.00,115.20 2304.00,115.20"/>
        <lane id=":m2_0_3" index="3" speed="36.11" length="8.20" shape="2296.00,118.40 2304.00,118.40"/>
    </edge>

    <edge id="main0" from="m0" to="m1" priority="10">
        <lane id="main0_0" index="0" speed="36.11" length="1934.50" shape="0.00,112.00 1934.50,112.00"/>
        <lane id="main0_1" index="1" speed="36.11" length="1934.50" shape="0.00,115.20 1934.50,115.20"/>
        <lane id="main0_2" index="2" speed="36.11" length="1934.50" shape="0.00,118.40 1934.50,118.40"/>
    </edge>
    <edge id="main1" from="m2" to="m3" priority="10">
        <lane id="main1_0" index="0" speed="36.11" length="7696.00" shape="2304.00,112.00 10000.00,112.00"/>
        <lane id="main1_1" index="1" speed="36.11" length="7696.00" shape="2304.00,115.20 10000.00,115.20"/>
        <lane id="main1_2" index="2" speed="36.11" length="7696.00" shape="2304.00,118.40 10000.00,118.40"/>
    </edge>
    <edge id="merge" from="m1" to="m2" priority="10">
        <lane id="merge_0" index="0" speed="36.11" length="358.26" acceleration="1" shape="1937.74,108.80 2296.00,108.80"/>
        <lane id="merge_1" index="1" speed="36.11" length="358.26" shape="1937.74,112.00 2296.00,112.00"/>
        <lane id="merge_2" index="2" speed="36.11" length="358.26" shape="1937.74,115.20 2296.00,115.20"/>
        <lane id="merge_3" index="3" speed="36.11" length="358.26" shape="1937.74,118.40 2296.00,118.40"/>
    </edge>
    <edge id="ramp" from="ramp0" to="m1" priority="5">
        <lane id="ramp_0" index="0" speed="22.22" length="742.50" shape="1200.24,-1.58 1934.52,108.56"/>
    </edge>

    <junction id="m0" type="dead_end" x="0.00" y="120.00" incLanes="" intLanes="" shape="0.00,120.00 0.00,110.40"/>
    <junction id="m1" type="priority" x="2000.00" y="120.00" incLanes="ramp_0 main0_0 main0_1 main0_2" intLanes=":m1_0_0 :m1_1_0 :m1_1_1 :m1_1_2" shape="1937.74,120.00 1937.74,107.20 1936.63,107.19 1936.24,107.17 1935.85,107.13 1935.39,107.07 1934.76,106.98 1934.28,110.14 1934.50,110.40 1934.50,120.00">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="m2" type="priority" x="2300.00" y="120.00" incLanes="merge_0 merge_1 merge_2 merge_3" intLanes=":m2_0_0 :m2_0_1 :m2_0_2 :m2_0_3" shape="2304.00,120.00 2304.00,110.40 2300.97,109.57 2299.03,108.03 2297.79,107.44 2296.00,107.20 2296.00,120.00">
        <request index="0" response="0010" foes="0010" cont="0"/>
        <request index="1" response="0000" foes="0001" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="m3" type="dead_end" x="10000.00" y="120.00" incLanes="main1_0 main1_1 main1_2" intLanes="" shape="10000.00,110.40 10000.00,120.00"/>
    <junction id="ramp0" type="dead_end" x="1200.00" y="0.00" incLanes="" intLanes="" shape="1200.00,-0.00 1200.47,-3.16"/>

    <connection from="main0" to="merge" fromLane="0" toLane="1" via=":m1_1_0" dir="s" state="M"/>
    <connection from="main0" to="merge" fromLane="1" toLane="2" via=":m1_1_1" dir="s" state="M"/>
    <connection from="main0" to="merge" fromLane="2" toLane="3" via=":m1_1_2" dir="s" state="M"/>
    <connection from="merge" to="main1" fromLane="0" toLane="0" via=":m2_0_0" dir="s" state="m"/>
    <connection from="merge" to="main1" fromLane="1" toLane="0" keepClear="0" via=":m2_0_1" dir="s" state="M"/>
    <connection from="merge" to="main1" fromLane="2" toLane="1" keepClear="0" via=":m2_0_2" dir="s" state="M"/>
    <connection from="merge" to="main1" fromLane="3" toLane="2" keepClear="0" via=":m2_0_3" dir="s" state="M"/>
    <connection from="ramp" to="merge" fromLane="0" toLane="0" via=":m1_0_0" dir="s" state="M"/>

    <connection from=":m1_0" to="merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":m1_1" to="merge" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":m1_1" to="merge" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":m1_1" to="merge" fromLane="2" toLane="3" dir="s" state="M"/>
    <connection from=":m2_0" to="main1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":m2_0" to="main1" fromLane="1" toLane="0" dir="s" state="M"/>
    <connection from=":m2_0" to="main1" fromLane="2" toLane="1" dir="s" state="M"/>
    <connection from=":m2_0" to="main1" fromLane="3" toLane="2" dir="s" state="M"/>

</net>
