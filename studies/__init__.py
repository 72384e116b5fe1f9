"""Studies over many runs: the frequency sweep on Dask, its chaos test, the figures (Figs. 8-16), the
accuracy check, the report of the paper's claims, and the delay study."""
