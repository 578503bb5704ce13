<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <route id="main" edges="main0 merge main1"/>
    <route id="ramp" edges="ramp merge main1"/>
</routes>
