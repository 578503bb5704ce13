<?xml version="1.0" encoding="UTF-8"?>
<!-- A straight three-lane motorway, 20 km in four 5 km sections: a 10 minute run at 30 m/s fits. -->
<nodes>
    <node id="n0" x="0.0" y="0.0" type="priority"/>
    <node id="n1" x="5000.0" y="0.0" type="priority"/>
    <node id="n2" x="10000.0" y="0.0" type="priority"/>
    <node id="n3" x="15000.0" y="0.0" type="priority"/>
    <node id="n4" x="20000.0" y="0.0" type="priority"/>
</nodes>
