<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="main0" from="m0" to="m1" numLanes="3" speed="36.11" priority="10"/>
    <edge id="merge" from="m1" to="m2" numLanes="4" speed="36.11" priority="10"/>
    <edge id="main1" from="m2" to="m3" numLanes="3" speed="36.11" priority="10"/>
    <edge id="ramp" from="ramp0" to="m1" numLanes="1" speed="22.22" priority="5"/>
</edges>
