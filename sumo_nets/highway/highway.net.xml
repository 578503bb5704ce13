<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-12T08:03:45.032177+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="highway.nod.xml"/>
        <edge-files value="highway.edg.xml"/>
    </input>

    <output>
        <output-file value="highway.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,20000.00,0.00" origBoundary="0.00,0.00,20000.00,0.00" projParameter="!"/>

    <edge id=":n1_0" function="internal">
        <lane id=":n1_0_0" index="0" speed="36.11" length="0.10" shape="5000.00,-8.00 5000.00,-8.00"/>
        <lane id=":n1_0_1" index="1" speed="36.11" length="0.10" shape="5000.00,-4.80 5000.00,-4.80"/>
        <lane id=":n1_0_2" index="2" speed="36.11" length="0.10" shape="5000.00,-1.60 5000.00,-1.60"/>
    </edge>
    <edge id=":n2_0" function="internal">
        <lane id=":n2_0_0" index="0" speed="36.11" length="0.10" shape="10000.00,-8.00 10000.00,-8.00"/>
        <lane id=":n2_0_1" index="1" speed="36.11" length="0.10" shape="10000.00,-4.80 10000.00,-4.80"/>
        <lane id=":n2_0_2" index="2" speed="36.11" length="0.10" shape="10000.00,-1.60 10000.00,-1.60"/>
    </edge>
    <edge id=":n3_0" function="internal">
        <lane id=":n3_0_0" index="0" speed="36.11" length="0.10" shape="15000.00,-8.00 15000.00,-8.00"/>
        <lane id=":n3_0_1" index="1" speed="36.11" length="0.10" shape="15000.00,-4.80 15000.00,-4.80"/>
        <lane id=":n3_0_2" index="2" speed="36.11" length="0.10" shape="15000.00,-1.60 15000.00,-1.60"/>
    </edge>

    <edge id="h0" from="n0" to="n1" priority="10">
        <lane id="h0_0" index="0" speed="36.11" length="5000.00" shape="0.00,-8.00 5000.00,-8.00"/>
        <lane id="h0_1" index="1" speed="36.11" length="5000.00" shape="0.00,-4.80 5000.00,-4.80"/>
        <lane id="h0_2" index="2" speed="36.11" length="5000.00" shape="0.00,-1.60 5000.00,-1.60"/>
    </edge>
    <edge id="h1" from="n1" to="n2" priority="10">
        <lane id="h1_0" index="0" speed="36.11" length="5000.00" shape="5000.00,-8.00 10000.00,-8.00"/>
        <lane id="h1_1" index="1" speed="36.11" length="5000.00" shape="5000.00,-4.80 10000.00,-4.80"/>
        <lane id="h1_2" index="2" speed="36.11" length="5000.00" shape="5000.00,-1.60 10000.00,-1.60"/>
    </edge>
    <edge id="h2" from="n2" to="n3" priority="10">
        <lane id="h2_0" index="0" speed="36.11" length="5000.00" shape="10000.00,-8.00 15000.00,-8.00"/>
        <lane id="h2_1" index="1" speed="36.11" length="5000.00" shape="10000.00,-4.80 15000.00,-4.80"/>
        <lane id="h2_2" index="2" speed="36.11" length="5000.00" shape="10000.00,-1.60 15000.00,-1.60"/>
    </edge>
    <edge id="h3" from="n3" to="n4" priority="10">
        <lane id="h3_0" index="0" speed="36.11" length="5000.00" shape="15000.00,-8.00 20000.00,-8.00"/>
        <lane id="h3_1" index="1" speed="36.11" length="5000.00" shape="15000.00,-4.80 20000.00,-4.80"/>
        <lane id="h3_2" index="2" speed="36.11" length="5000.00" shape="15000.00,-1.60 20000.00,-1.60"/>
    </edge>

    <junction id="n0" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-9.60"/>
    <junction id="n1" type="priority" x="5000.00" y="0.00" incLanes="h0_0 h0_1 h0_2" intLanes=":n1_0_0 :n1_0_1 :n1_0_2" shape="5000.00,0.00 5000.00,-9.60 5000.00,0.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="n2" type="priority" x="10000.00" y="0.00" incLanes="h1_0 h1_1 h1_2" intLanes=":n2_0_0 :n2_0_1 :n2_0_2" shape="10000.00,0.00 10000.00,-9.60 10000.00,0.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="n3" type="priority" x="15000.00" y="0.00" incLanes="h2_0 h2_1 h2_2" intLanes=":n3_0_0 :n3_0_1 :n3_0_2" shape="15000.00,0.00 15000.00,-9.60 15000.00,0.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="n4" type="dead_end" x="20000.00" y="0.00" incLanes="h3_0 h3_1 h3_2" intLanes="" shape="20000.00,-9.60 20000.00,0.00"/>

    <connection from="h0" to="h1" fromLane="0" toLane="0" via=":n1_0_0" dir="s" state="M"/>
    <connection from="h0" to="h1" fromLane="1" toLane="1" via=":n1_0_1" dir="s" state="M"/>
    <connection from="h0" to="h1" fromLane="2" toLane="2" via=":n1_0_2" dir="s" state="M"/>
    <connection from="h1" to="h2" fromLane="0" toLane="0" via=":n2_0_0" dir="s" state="M"/>
    <connection from="h1" to="h2" fromLane="1" toLane="1" via=":n2_0_1" dir="s" state="M"/>
    <connection from="h1" to="h2" fromLane="2" toLane="2" via=":n2_0_2" dir="s" state="M"/>
    <connection from="h2" to="h3" fromLane="0" toLane="0" via=":n3_0_0" dir="s" state="M"/>
    <connection from="h2" to="h3" fromLane="1" toLane="1" via=":n3_0_1" dir="s" state="M"/>
    <connection from="h2" to="h3" fromLane="2" toLane="2" via=":n3_0_2" dir="s" state="M"/>

    <connection from=":n1_0" to="h1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n1_0" to="h1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n1_0" to="h1" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":n2_0" to="h2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n2_0" to="h2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n2_0" to="h2" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":n3_0" to="h3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n3_0" to="h3" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n3_0" to="h3" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
