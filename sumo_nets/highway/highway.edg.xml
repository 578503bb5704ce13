<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="h0" from="n0" to="n1" numLanes="3" speed="36.11" priority="10"/>
    <edge id="h1" from="n1" to="n2" numLanes="3" speed="36.11" priority="10"/>
    <edge id="h2" from="n2" to="n3" numLanes="3" speed="36.11" priority="10"/>
    <edge id="h3" from="n3" to="n4" numLanes="3" speed="36.11" priority="10"/>
</edges>
