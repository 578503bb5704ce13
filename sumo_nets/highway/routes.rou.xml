<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <route id="main" edges="h0 h1 h2 h3"/>
</routes>
