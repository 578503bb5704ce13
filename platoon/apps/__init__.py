"""Applications of the core, one per chapter: what a scenario kind assembles into, its metrics and its plots.

The platoon (Chapter 6) runs on any platoon backend; Chapters 3-5 carry their
own simulation, registered as the ``ode`` backend of their kind.
"""
