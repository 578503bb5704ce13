<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-12T08:03:45.209210+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="ring.nod.xml"/>
        <edge-files value="ring.edg.xml"/>
    </input>

    <output>
        <output-file value="ring.net.xml"/>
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

    <location netOffset="318.31,318.31" convBoundary="0.00,0.00,636.62,636.62" origBoundary="-318.31,-318.31,318.31,318.31" projParameter="!"/>

    <edge id=":r0_0" function="internal">
        <lane id=":r0_0_0" index="0" speed="27.78" length="0.16" shape="641.42,318.19 641.42,318.43"/>
        <lane id=":r0_0_1" index="1" speed="27.78" length="0.16" shape="638.22,318.27 638.22,318.35"/>
    </edge>
    <edge id=":r1_0" function="internal">
        <lane id=":r1_0_0" index="0" speed="27.78" length="0.16" shape="616.87,441.85 616.78,442.07"/>
        <lane id=":r1_0_1" index="1" speed="27.78" length="0.16" shape="613.88,440.70 613.85,440.77"/>
    </edge>
    <edge id=":r10_0" function="internal">
        <lane id=":r10_0_0" index="0" speed="27.78" length="0.16" shape="89.75,89.92 89.92,89.75"/>
        <lane id=":r10_0_1" index="1" speed="27.78" length="0.16" shape="92.07,92.13 92.13,92.07"/>
    </edge>
    <edge id=":r11_0" function="internal">
        <lane id=":r11_0_0" index="0" speed="27.78" length="0.16" shape="194.55,19.84 194.77,19.75"/>
        <lane id=":r11_0_1" index="1" speed="27.78" length="0.16" shape="195.85,22.77 195.92,22.74"/>
    </edge>
    <edge id=":r12_0" function="internal">
        <lane id=":r12_0_0" index="0" speed="27.78" length="0.16" shape="318.19,-4.80 318.43,-4.80"/>
        <lane id=":r12_0_1" index="1" speed="27.78" length="0.16" shape="318.27,-1.60 318.35,-1.60"/>
    </edge>
    <edge id=":r13_0" function="internal">
        <lane id=":r13_0_0" index="0" speed="27.78" length="0.16" shape="441.85,19.75 442.07,19.84"/>
        <lane id=":r13_0_1" index="1" speed="27.78" length="0.16" shape="440.70,22.74 440.77,22.77"/>
    </edge>
    <edge id=":r14_0" function="internal">
        <lane id=":r14_0_0" index="0" speed="27.78" length="0.16" shape="546.70,89.75 546.87,89.92"/>
        <lane id=":r14_0_1" index="1" speed="27.78" length="0.16" shape="544.49,92.07 544.55,92.13"/>
    </edge>
    <edge id=":r15_0" function="internal">
        <lane id=":r15_0_0" index="0" speed="27.78" length="0.16" shape="616.78,194.55 616.87,194.77"/>
        <lane id=":r15_0_1" index="1" speed="27.78" length="0.16" shape="613.85,195.85 613.88,195.92"/>
    </edge>
    <edge id=":r2_0" function="internal">
        <lane id=":r2_0_0" index="0" speed="27.78" length="0.16" shape="546.87,546.70 546.70,546.87"/>
        <lane id=":r2_0_1" index="1" speed="27.78" length="0.16" shape="544.55,544.49 544.49,544.55"/>
    </edge>
    <edge id=":r3_0" function="internal">
        <lane id=":r3_0_0" index="0" speed="27.78" length="0.16" shape="442.07,616.78 441.85,616.87"/>
        <lane id=":r3_0_1" index="1" speed="27.78" length="0.16" shape="440.77,613.85 440.70,613.88"/>
    </edge>
    <edge id=":r4_0" function="internal">
        <lane id=":r4_0_0" index="0" speed="27.78" length="0.16" shape="318.43,641.42 318.19,641.42"/>
        <lane id=":r4_0_1" index="1" speed="27.78" length="0.16" shape="318.35,638.22 318.27,638.22"/>
    </edge>
    <edge id=":r5_0" function="internal">
        <lane id=":r5_0_0" index="0" speed="27.78" length="0.16" shape="194.77,616.87 194.55,616.78"/>
        <lane id=":r5_0_1" index="1" speed="27.78" length="0.16" shape="195.92,613.88 195.85,613.85"/>
    </edge>
    <edge id=":r6_0" function="internal">
        <lane id=":r6_0_0" index="0" speed="27.78" length="0.16" shape="89.92,546.87 89.75,546.70"/>
        <lane id=":r6_0_1" index="1" speed="27.78" length="0.16" shape="92.13,544.55 92.07,544.49"/>
    </edge>
    <edge id=":r7_0" function="internal">
        <lane id=":r7_0_0" index="0" speed="27.78" length="0.16" shape="19.84,442.07 19.75,441.85"/>
        <lane id=":r7_0_1" index="1" speed="27.78" length="0.16" shape="22.77,440.77 22.74,440.70"/>
    </edge>
    <edge id=":r8_0" function="internal">
        <lane id=":r8_0_0" index="0" speed="27.78" length="0.16" shape="-4.80,318.43 -4.80,318.19"/>
        <lane id=":r8_0_1" index="1" speed="27.78" length="0.16" shape="-1.60,318.35 -1.60,318.27"/>
    </edge>
    <edge id=":r9_0" function="internal">
        <lane id=":r9_0_0" index="0" speed="27.78" length="0.16" shape="19.75,194.77 19.84,194.55"/>
        <lane id=":r9_0_1" index="1" speed="27.78" length="0.16" shape="22.74,195.92 22.77,195.85"/>
    </edge>

    <edge id="c0" from="r0" to="r1" priority="10" shape="636.62,318.31 636.24,333.93 635.09,349.51 633.17,365.02 630.50,380.41 627.08,395.65 622.91,410.71 618.01,425.54 612.39,440.12">
        <lane id="c0_0" index="0" speed="27.78" length="126.08" shape="641.42,318.43 641.04,334.17 639.87,349.98 637.92,365.73 635.21,381.35 631.74,396.82 627.50,412.10 622.53,427.16 616.87,441.85"/>
        <lane id="c0_1" index="1" speed="27.78" length="126.08" shape="638.22,318.35 637.84,334.01 636.68,349.67 634.75,365.26 632.07,380.72 628.63,396.04 624.44,411.17 619.52,426.08 613.88,440.70"/>
    </edge>
    <edge id="c1" from="r1" to="r2" priority="10" shape="612.39,440.12 606.06,454.40 599.03,468.36 591.33,481.95 582.97,495.15 573.98,507.93 564.37,520.24 554.16,532.07 543.39,543.39">
        <lane id="c1_0" index="0" speed="27.78" length="126.09" shape="616.78,442.07 610.40,456.45 603.26,470.62 595.45,484.42 586.96,497.82 577.84,510.79 568.08,523.29 557.72,535.29 546.87,546.70"/>
        <lane id="c1_1" index="1" speed="27.78" length="126.09" shape="613.85,440.77 607.51,455.08 600.44,469.11 592.70,482.77 584.30,496.04 575.27,508.88 565.61,521.26 555.35,533.14 544.55,544.49"/>
    </edge>
    <edge id="c10" from="r10" to="r11" priority="10" shape="93.23,93.23 104.55,82.46 116.38,72.25 128.69,62.64 141.47,53.65 154.67,45.29 168.26,37.59 182.22,30.56 196.50,24.23">
        <lane id="c10_0" index="0" speed="27.78" length="126.09" shape="89.92,89.75 101.33,78.90 113.33,68.54 125.83,58.78 138.80,49.66 152.20,41.17 166.00,33.36 180.17,26.22 194.55,19.84"/>
        <lane id="c10_1" index="1" speed="27.78" length="126.09" shape="92.13,92.07 103.48,81.27 115.36,71.01 127.74,61.35 140.58,52.32 153.85,43.92 167.51,36.18 181.54,29.11 195.85,22.77"/>
    </edge>
    <edge id="c11" from="r11" to="r12" priority="10" shape="196.50,24.23 211.08,18.61 225.91,13.71 240.97,9.54 256.21,6.12 271.60,3.44 287.11,1.53 302.69,0.38 318.31,0.00">
        <lane id="c11_0" index="0" speed="27.78" length="126.09" shape="194.77,19.75 209.46,14.09 224.52,9.12 239.80,4.88 255.27,1.41 270.89,-1.31 286.64,-3.25 302.45,-4.42 318.19,-4.80"/>
        <lane id="c11_1" index="1" speed="27.78" length="126.09" shape="195.92,22.74 210.54,17.10 225.45,12.18 240.58,7.99 255.90,4.55 271.36,1.86 286.95,-0.06 302.61,-1.22 318.27,-1.60"/>
    </edge>
    <edge id="c12" from="r12" to="r13" priority="10" shape="318.31,0.00 333.93,0.38 349.51,1.53 365.02,3.44 380.41,6.12 395.65,9.54 410.71,13.71 425.54,18.61 440.12,24.23">
        <lane id="c12_0" index="0" speed="27.78" length="126.09" shape="318.43,-4.80 334.17,-4.42 349.98,-3.25 365.73,-1.31 381.35,1.41 396.82,4.88 412.10,9.12 427.16,14.09 441.85,19.75"/>
        <lane id="c12_1" index="1" speed="27.78" length="126.09" shape="318.35,-1.60 334.01,-1.22 349.67,-0.06 365.26,1.86 380.72,4.55 396.04,7.99 411.17,12.18 426.08,17.10 440.70,22.74"/>
    </edge>
    <edge id="c13" from="r13" to="r14" priority="10" shape="440.12,24.23 454.40,30.56 468.36,37.59 481.95,45.29 495.15,53.65 507.93,62.64 520.24,72.25 532.07,82.46 543.39,93.23">
        <lane id="c13_0" index="0" speed="27.78" length="126.09" shape="442.07,19.84 456.45,26.22 470.62,33.36 484.42,41.17 497.82,49.66 510.79,58.78 523.29,68.54 535.29,78.90 546.70,89.75"/>
        <lane id="c13_1" index="1" speed="27.78" length="126.09" shape="440.77,22.77 455.08,29.11 469.11,36.18 482.77,43.92 496.04,52.32 508.88,61.35 521.26,71.01 533.14,81.27 544.49,92.07"/>
    </edge>
    <edge id="c14" from="r14" to="r15" priority="10" shape="543.39,93.23 554.16,104.55 564.37,116.38 573.98,128.69 582.97,141.47 591.33,154.67 599.03,168.26 606.06,182.22 612.39,196.50">
        <lane id="c14_0" index="0" speed="27.78" length="126.09" shape="546.87,89.92 557.72,101.33 568.08,113.33 577.84,125.83 586.96,138.80 595.45,152.20 603.26,166.00 610.40,180.17 616.78,194.55"/>
        <lane id="c14_1" index="1" speed="27.78" length="126.09" shape="544.55,92.13 555.35,103.48 565.61,115.36 575.27,127.74 584.30,140.58 592.70,153.85 600.44,167.51 607.51,181.54 613.85,195.85"/>
    </edge>
    <edge id="c15" from="r15" to="r0" priority="10" shape="612.39,196.50 618.01,211.08 622.91,225.91 627.08,240.97 630.50,256.21 633.17,271.60 635.09,287.11 636.24,302.69 636.62,318.31">
        <lane id="c15_0" index="0" speed="27.78" length="126.08" shape="616.87,194.77 622.53,209.46 627.50,224.52 631.74,239.80 635.21,255.27 637.92,270.89 639.87,286.64 641.04,302.45 641.42,318.19"/>
        <lane id="c15_1" index="1" speed="27.78" length="126.08" shape="613.88,195.92 619.52,210.54 624.44,225.45 628.63,240.58 632.07,255.90 634.75,271.36 636.68,286.95 637.84,302.61 638.22,318.27"/>
    </edge>
    <edge id="c2" from="r2" to="r3" priority="10" shape="543.39,543.39 532.07,554.16 520.24,564.37 507.93,573.98 495.15,582.97 481.95,591.33 468.36,599.03 454.40,606.06 440.12,612.39">
        <lane id="c2_0" index="0" speed="27.78" length="126.09" shape="546.70,546.87 535.29,557.72 523.29,568.08 510.79,577.84 497.82,586.96 484.42,595.45 470.62,603.26 456.45,610.40 442.07,616.78"/>
        <lane id="c2_1" index="1" speed="27.78" length="126.09" shape="544.49,544.55 533.14,555.35 521.26,565.61 508.88,575.27 496.04,584.30 482.77,592.70 469.11,600.44 455.08,607.51 440.77,613.85"/>
    </edge>
    <edge id="c3" from="r3" to="r4" priority="10" shape="440.12,612.39 425.54,618.01 410.71,622.91 395.65,627.08 380.41,630.50 365.02,633.17 349.51,635.09 333.93,636.24 318.31,636.62">
        <lane id="c3_0" index="0" speed="27.78" length="126.08" shape="441.85,616.87 427.16,622.53 412.10,627.50 396.82,631.74 381.35,635.21 365.73,637.92 349.98,639.87 334.17,641.04 318.43,641.42"/>
        <lane id="c3_1" index="1" speed="27.78" length="126.08" shape="440.70,613.88 426.08,619.52 411.17,624.44 396.04,628.63 380.72,632.07 365.26,634.75 349.67,636.68 334.01,637.84 318.35,638.22"/>
    </edge>
    <edge id="c4" from="r4" to="r5" priority="10" shape="318.31,636.62 302.69,636.24 287.11,635.09 271.60,633.17 256.21,630.50 240.97,627.08 225.91,622.91 211.08,618.01 196.50,612.39">
        <lane id="c4_0" index="0" speed="27.78" length="126.08" shape="318.19,641.42 302.45,641.04 286.64,639.87 270.89,637.92 255.27,635.21 239.80,631.74 224.52,627.50 209.46,622.53 194.77,616.87"/>
        <lane id="c4_1" index="1" speed="27.78" length="126.08" shape="318.27,638.22 302.61,637.84 286.95,636.68 271.36,634.75 255.90,632.07 240.58,628.63 225.45,624.44 210.54,619.52 195.92,613.88"/>
    </edge>
    <edge id="c5" from="r5" to="r6" priority="10" shape="196.50,612.39 182.22,606.06 168.26,599.03 154.67,591.33 141.47,582.97 128.69,573.98 116.38,564.37 104.55,554.16 93.23,543.39">
        <lane id="c5_0" index="0" speed="27.78" length="126.09" shape="194.55,616.78 180.17,610.40 166.00,603.26 152.20,595.45 138.80,586.96 125.83,577.84 113.33,568.08 101.33,557.72 89.92,546.87"/>
        <lane id="c5_1" index="1" speed="27.78" length="126.09" shape="195.85,613.85 181.54,607.51 167.51,600.44 153.85,592.70 140.58,584.30 127.74,575.27 115.36,565.61 103.48,555.35 92.13,544.55"/>
    </edge>
    <edge id="c6" from="r6" to="r7" priority="10" shape="93.23,543.39 82.46,532.07 72.25,520.24 62.64,507.93 53.65,495.15 45.29,481.95 37.59,468.36 30.56,454.40 24.23,440.12">
        <lane id="c6_0" index="0" speed="27.78" length="126.09" shape="89.75,546.70 78.90,535.29 68.54,523.29 58.78,510.79 49.66,497.82 41.17,484.42 33.36,470.62 26.22,456.45 19.84,442.07"/>
        <lane id="c6_1" index="1" speed="27.78" length="126.09" shape="92.07,544.49 81.27,533.14 71.01,521.26 61.35,508.88 52.32,496.04 43.92,482.77 36.18,469.11 29.11,455.08 22.77,440.77"/>
    </edge>
    <edge id="c7" from="r7" to="r8" priority="10" shape="24.23,440.12 18.61,425.54 13.71,410.71 9.54,395.65 6.12,380.41 3.44,365.02 1.53,349.51 0.38,333.93 0.00,318.31">
        <lane id="c7_0" index="0" speed="27.78" length="126.09" shape="19.75,441.85 14.09,427.16 9.12,412.10 4.88,396.82 1.41,381.35 -1.31,365.73 -3.25,349.98 -4.42,334.17 -4.80,318.43"/>
        <lane id="c7_1" index="1" speed="27.78" length="126.09" shape="22.74,440.70 17.10,426.08 12.18,411.17 7.99,396.04 4.55,380.72 1.86,365.26 -0.06,349.67 -1.22,334.01 -1.60,318.35"/>
    </edge>
    <edge id="c8" from="r8" to="r9" priority="10" shape="0.00,318.31 0.38,302.69 1.53,287.11 3.44,271.60 6.12,256.21 9.54,240.97 13.71,225.91 18.61,211.08 24.23,196.50">
        <lane id="c8_0" index="0" speed="27.78" length="126.09" shape="-4.80,318.19 -4.42,302.45 -3.25,286.64 -1.31,270.89 1.41,255.27 4.88,239.80 9.12,224.52 14.09,209.46 19.75,194.77"/>
        <lane id="c8_1" index="1" speed="27.78" length="126.09" shape="-1.60,318.27 -1.22,302.61 -0.06,286.95 1.86,271.36 4.55,255.90 7.99,240.58 12.18,225.45 17.10,210.54 22.74,195.92"/>
    </edge>
    <edge id="c9" from="r9" to="r10" priority="10" shape="24.23,196.50 30.56,182.22 37.59,168.26 45.29,154.67 53.65,141.47 62.64,128.69 72.25,116.38 82.46,104.55 93.23,93.23">
        <lane id="c9_0" index="0" speed="27.78" length="126.09" shape="19.84,194.55 26.22,180.17 33.36,166.00 41.17,152.20 49.66,138.80 58.78,125.83 68.54,113.33 78.90,101.33 89.75,89.92"/>
        <lane id="c9_1" index="1" speed="27.78" length="126.09" shape="22.77,195.85 29.11,181.54 36.18,167.51 43.92,153.85 52.32,140.58 61.35,127.74 71.01,115.36 81.27,103.48 92.07,92.13"/>
    </edge>

    <junction id="r0" type="priority" x="636.62" y="318.31" incLanes="c15_0 c15_1" intLanes=":r0_0_0 :r0_0_1" shape="643.02,318.10 636.62,318.25 636.62,318.37 643.02,318.52">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r1" type="priority" x="612.39" y="440.12" incLanes="c0_0 c0_1" intLanes=":r1_0_0 :r1_0_1" shape="618.38,442.37 612.41,440.07 612.37,440.17 618.22,442.77">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r10" type="priority" x="93.23" y="93.23" incLanes="c9_0 c9_1" intLanes=":r10_0_0 :r10_0_1" shape="93.27,93.19 88.86,88.55 88.55,88.86 93.19,93.27">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r11" type="priority" x="196.50" y="24.23" incLanes="c10_0 c10_1" intLanes=":r11_0_0 :r11_0_1" shape="196.55,24.21 194.25,18.24 193.85,18.40 196.45,24.25">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r12" type="priority" x="318.31" y="0.00" incLanes="c11_0 c11_1" intLanes=":r12_0_0 :r12_0_1" shape="318.37,0.00 318.52,-6.40 318.10,-6.40 318.25,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r13" type="priority" x="440.12" y="24.23" incLanes="c12_0 c12_1" intLanes=":r13_0_0 :r13_0_1" shape="440.17,24.25 442.77,18.40 442.37,18.24 440.07,24.21">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r14" type="priority" x="543.39" y="93.23" incLanes="c13_0 c13_1" intLanes=":r14_0_0 :r14_0_1" shape="543.43,93.27 548.07,88.86 547.76,88.55 543.35,93.19">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r15" type="priority" x="612.39" y="196.50" incLanes="c14_0 c14_1" intLanes=":r15_0_0 :r15_0_1" shape="612.41,196.55 618.38,194.25 618.22,193.85 612.37,196.45">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r2" type="priority" x="543.39" y="543.39" incLanes="c1_0 c1_1" intLanes=":r2_0_0 :r2_0_1" shape="548.07,547.76 543.43,543.35 543.35,543.43 547.76,548.07">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r3" type="priority" x="440.12" y="612.39" incLanes="c2_0 c2_1" intLanes=":r3_0_0 :r3_0_1" shape="442.77,618.22 440.17,612.37 440.07,612.41 442.37,618.38">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r4" type="priority" x="318.31" y="636.62" incLanes="c3_0 c3_1" intLanes=":r4_0_0 :r4_0_1" shape="318.52,643.02 318.37,636.62 318.25,636.62 318.10,643.02">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r5" type="priority" x="196.50" y="612.39" incLanes="c4_0 c4_1" intLanes=":r5_0_0 :r5_0_1" shape="194.25,618.38 196.55,612.41 196.45,612.37 193.85,618.22">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r6" type="priority" x="93.23" y="543.39" incLanes="c5_0 c5_1" intLanes=":r6_0_0 :r6_0_1" shape="88.86,548.07 93.27,543.43 93.19,543.35 88.55,547.76">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r7" type="priority" x="24.23" y="440.12" incLanes="c6_0 c6_1" intLanes=":r7_0_0 :r7_0_1" shape="18.40,442.77 24.25,440.17 24.21,440.07 18.24,442.37">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r8" type="priority" x="0.00" y="318.31" incLanes="c7_0 c7_1" intLanes=":r8_0_0 :r8_0_1" shape="-6.40,318.52 0.00,318.37 0.00,318.25 -6.40,318.10">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="r9" type="priority" x="24.23" y="196.50" incLanes="c8_0 c8_1" intLanes=":r9_0_0 :r9_0_1" shape="24.25,196.45 18.40,193.85 18.24,194.25 24.21,196.55">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>

    <connection from="c0" to="c1" fromLane="0" toLane="0" via=":r1_0_0" dir="s" state="M"/>
    <connection from="c0" to="c1" fromLane="1" toLane="1" via=":r1_0_1" dir="s" state="M"/>
    <connection from="c1" to="c2" fromLane="0" toLane="0" via=":r2_0_0" dir="s" state="M"/>
    <connection from="c1" to="c2" fromLane="1" toLane="1" via=":r2_0_1" dir="s" state="M"/>
    <connection from="c10" to="c11" fromLane="0" toLane="0" via=":r11_0_0" dir="s" state="M"/>
    <connection from="c10" to="c11" fromLane="1" toLane="1" via=":r11_0_1" dir="s" state="M"/>
    <connection from="c11" to="c12" fromLane="0" toLane="0" via=":r12_0_0" dir="s" state="M"/>
    <connection from="c11" to="c12" fromLane="1" toLane="1" via=":r12_0_1" dir="s" state="M"/>
    <connection from="c12" to="c13" fromLane="0" toLane="0" via=":r13_0_0" dir="s" state="M"/>
    <connection from="c12" to="c13" fromLane="1" toLane="1" via=":r13_0_1" dir="s" state="M"/>
    <connection from="c13" to="c14" fromLane="0" toLane="0" via=":r14_0_0" dir="s" state="M"/>
    <connection from="c13" to="c14" fromLane="1" toLane="1" via=":r14_0_1" dir="s" state="M"/>
    <connection from="c14" to="c15" fromLane="0" toLane="0" via=":r15_0_0" dir="s" state="M"/>
    <connection from="c14" to="c15" fromLane="1" toLane="1" via=":r15_0_1" dir="s" state="M"/>
    <connection from="c15" to="c0" fromLane="0" toLane="0" via=":r0_0_0" dir="s" state="M"/>
    <connection from="c15" to="c0" fromLane="1" toLane="1" via=":r0_0_1" dir="s" state="M"/>
    <connection from="c2" to="c3" fromLane="0" toLane="0" via=":r3_0_0" dir="s" state="M"/>
    <connection from="c2" to="c3" fromLane="1" toLane="1" via=":r3_0_1" dir="s" state="M"/>
    <connection from="c3" to="c4" fromLane="0" toLane="0" via=":r4_0_0" dir="s" state="M"/>
    <connection from="c3" to="c4" fromLane="1" toLane="1" via=":r4_0_1" dir="s" state="M"/>
    <connection from="c4" to="c5" fromLane="0" toLane="0" via=":r5_0_0" dir="s" state="M"/>
    <connection from="c4" to="c5" fromLane="1" toLane="1" via=":r5_0_1" dir="s" state="M"/>
    <connection from="c5" to="c6" fromLane="0" toLane="0" via=":r6_0_0" dir="s" state="M"/>
    <connection from="c5" to="c6" fromLane="1" toLane="1" via=":r6_0_1" dir="s" state="M"/>
    <connection from="c6" to="c7" fromLane="0" toLane="0" via=":r7_0_0" dir="s" state="M"/>
    <connection from="c6" to="c7" fromLane="1" toLane="1" via=":r7_0_1" dir="s" state="M"/>
    <connection from="c7" to="c8" fromLane="0" toLane="0" via=":r8_0_0" dir="s" state="M"/>
    <connection from="c7" to="c8" fromLane="1" toLane="1" via=":r8_0_1" dir="s" state="M"/>
    <connection from="c8" to="c9" fromLane="0" toLane="0" via=":r9_0_0" dir="s" state="M"/>
    <connection from="c8" to="c9" fromLane="1" toLane="1" via=":r9_0_1" dir="s" state="M"/>
    <connection from="c9" to="c10" fromLane="0" toLane="0" via=":r10_0_0" dir="s" state="M"/>
    <connection from="c9" to="c10" fromLane="1" toLane="1" via=":r10_0_1" dir="s" state="M"/>

    <connection from=":r0_0" to="c0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r0_0" to="c0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r1_0" to="c1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r1_0" to="c1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r10_0" to="c10" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r10_0" to="c10" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r11_0" to="c11" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r11_0" to="c11" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r12_0" to="c12" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r12_0" to="c12" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r13_0" to="c13" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r13_0" to="c13" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r14_0" to="c14" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r14_0" to="c14" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r15_0" to="c15" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r15_0" to="c15" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r2_0" to="c2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r2_0" to="c2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r3_0" to="c3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r3_0" to="c3" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r4_0" to="c4" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r4_0" to="c4" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r5_0" to="c5" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r5_0" to="c5" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r6_0" to="c6" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r6_0" to="c6" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r7_0" to="c7" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r7_0" to="c7" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r8_0" to="c8" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r8_0" to="c8" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":r9_0" to="c9" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":r9_0" to="c9" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
