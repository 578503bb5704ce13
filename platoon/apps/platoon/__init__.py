"""Chapter 6: platoons assembled once per run for any backend; their results, metrics, plots and V2V channel."""
