"""Settings, database and security of the service."""
