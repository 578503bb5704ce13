"""Controllers: the Chapter 6 platoon protocol and its spacing policies."""
