<?xml version="1.0" encoding="UTF-8"?>
<!-- A two-lane ring road, 2 km round, for runs of any length. -->
<nodes>
    <node id="r0" x="318.310" y="0.000" type="priority"/>
    <node id="r1" x="294.080" y="121.812" type="priority"/>
    <node id="r2" x="225.079" y="225.079" type="priority"/>
    <node id="r3" x="121.812" y="294.080" type="priority"/>
    <node id="r4" x="0.000" y="318.310" type="priority"/>
    <node id="r5" x="-121.812" y="294.080" type="priority"/>
    <node id="r6" x="-225.079" y="225.079" type="priority"/>
    <node id="r7" x="-294.080" y="121.812" type="priority"/>
    <node id="r8" x="-318.310" y="0.000" type="priority"/>
    <node id="r9" x="-294.080" y="-121.812" type="priority"/>
    <node id="r10" x="-225.079" y="-225.079" type="priority"/>
    <node id="r11" x="-121.812" y="-294.080" type="priority"/>
    <node id="r12" x="-0.000" y="-318.310" type="priority"/>
    <node id="r13" x="121.812" y="-294.080" type="priority"/>
    <node id="r14" x="225.079" y="-225.079" type="priority"/>
    <node id="r15" x="294.080" y="-121.812" type="priority"/>
</nodes>
