"""Vehicle models, one physical layer per module."""
