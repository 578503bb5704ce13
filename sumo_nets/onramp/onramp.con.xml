<?xml version="1.0" encoding="UTF-8"?>
<!-- The ramp feeds the acceleration lane (lane 0 of "merge"); the main lanes keep their order. -->
<connections>
    <connection from="ramp" to="merge" fromLane="0" toLane="0"/>
    <connection from="main0" to="merge" fromLane="0" toLane="1"/>
    <connection from="main0" to="merge" fromLane="1" toLane="2"/>
    <connection from="main0" to="merge" fromLane="2" toLane="3"/>
    <connection from="merge" to="main1" fromLane="0" toLane="0"/>
    <connection from="merge" to="main1" fromLane="1" toLane="0"/>
    <connection from="merge" to="main1" fromLane="2" toLane="1"/>
    <connection from="merge" to="main1" fromLane="3" toLane="2"/>
</connections>
