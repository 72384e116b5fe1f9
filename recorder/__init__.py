"""MCAP recorder, replay and Rerun export. Not built yet."""
