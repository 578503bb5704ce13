"""Chapter 5: tri-rotor UAV swarms under robust feedback linearisation and an observer-based protocol."""
