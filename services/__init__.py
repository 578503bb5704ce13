"""The REST scenario service: FastAPI in front, runs in worker processes, state in a SQL database."""
