"""Chapter 4: two-layer formation-containment."""
