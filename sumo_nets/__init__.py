"""SUMO networks: each folder holds a .net.xml, its plain-XML sources, a netconvert configuration and routes."""
