"""Input and output of a run: the results file (CF-1.10 netCDF, streamed), the signal guard
that stops a run cleanly, and the console progress messages.
"""
