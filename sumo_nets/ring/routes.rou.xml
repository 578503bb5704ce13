<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <!-- 2 km a lap; 1000 laps are 2,000 km, more than any run needs. -->
    <route id="main" edges="c0 c1 c2 c3 c4 c5 c6 c7 c8 c9 c10 c11 c12 c13 c14 c15" repeat="1000"/>
</routes>
