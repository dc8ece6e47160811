"""Sweeps: many independent tasks (Monte Carlo samples, design grids) on dask.distributed.

:mod:`.engine` runs the tasks (an embedded cluster of processes or an existing Dask
cluster) and records one Parquet row per finished task, so that an interrupted sweep
resumes where it stopped (docs/sweeps.md). No ROS.
"""
