"""The shared numeric core: graphs, gain design, adaptive laws, signals, integration, metrics, plots.

Nothing here imports a simulator, a web framework or a database.
"""
