<?xml version="1.0" encoding="UTF-8"?>
<!-- A three-lane motorway with an on-ramp: the ramp joins at 2 km through a 300 m acceleration lane. -->
<nodes>
    <node id="m0" x="0.0" y="0.0" type="priority"/>
    <node id="m1" x="2000.0" y="0.0" type="priority"/>
    <node id="m2" x="2300.0" y="0.0" type="priority"/>
    <node id="m3" x="10000.0" y="0.0" type="priority"/>
    <node id="ramp0" x="1200.0" y="-120.0" type="priority"/>
</nodes>
