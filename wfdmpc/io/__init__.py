"""Files at the edge: crash-safe time series and summaries of runs."""
