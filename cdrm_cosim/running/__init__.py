"""Stepping and recording a run: the run directory and run.json (:mod:`.runner`), the parts
stepped in turns and their rows merged (:mod:`.stepping`), in parallel processes
(:mod:`.parallel_parts`), paced to real time (:mod:`.pacing`), checked against the limits
(:mod:`.limits`), written as they come (:mod:`.results`); work in forked children
(:mod:`.background`), the garbage collector's pauses (:mod:`.collector`) and the Dask client of
the commands that spread work (:mod:`.dask_cluster`)."""
