"""The archive of a campaign: Parquet results, time series, provenance, the archive lock."""
