"""Sweeps: one scenario over crossed (or zipped) axes of seeds, settings and arms; each cell is an
ordinary run directory, and the cells run as tasks on Dask (``dask.distributed``).

A sweep file (TOML; relative paths resolve against its folder)::

    scenario = "paper-4.1-obstacle"   # the base: a built-in name or a scenario TOML
    mode = "product"                  # "product": every combination; "zip": the axes side by side
    figures = false                   # the PNG figures of each cell's run directory
    retries = 2                       # resubmissions of a cell whose task died with its worker

    [set]                             # settings of every cell, as --set takes them
    generations = 100

    [axes]                            # one value of each axis per cell
    seed = [0, 1, 2, 3, 4]            # the run's seed (as `run --seed`)
    segments = [20, 50, 100]          # any scenario setting: segments, weights, kp, "search.gains", ...
    scenario = ["paper-4.1-free", "paper-4.1-obstacle"]   # the base itself
    arm = ["paper-3r", "my_arm.urdf", { links = [2, 4, 6], passive = [-1] }]

An ``arm`` value is a shipped robot name or a URDF file (its passive joints from the URDF), a
table ``{ robot = NAME_OR_FILE, passive = [...] }``, or a table of ``ArmSpec.uniform`` settings
(``links``, an integer or a list of them, one arm each, in order; ``passive``; ``length``,
``mass``, ``com``, and the other ``ArmSpec`` fields but ``lengths``, ``masses``, ``coms``). Passive
joints are names or 0-based indices, negative ones counting from the tip (``-1``: the last). Any
arm table may hold a ``set`` table of scenario settings for that arm. An arm's passive joints
replace the base scenario's ``passive``; for an arm with another number of joints than the base
scenario's, the per-joint settings the cell does not set are adapted: ``x0`` and ``goal`` repeat
the base's first joint's position and velocity, ``weights`` its first position and velocity
weight, and ``kp``, ``kv`` and ``torque_limit`` fall back to their defaults. Dotted keys
(``search.gains``, ``ga.population``) work in ``[set]`` and ``[axes]``.

- ``load_sweep`` reads and checks a sweep; ``cells`` expands it into ``Cell`` s, each checked
  (every axis value on its own first, so that an error names its axis) before any cell starts.
- ``sweep`` runs the cells on a Dask client (default: an embedded ``LocalCluster`` of one
  single-threaded worker process per core) and returns the ``SweepTable``. A cell's directory is
  ``OUT/cells/<hash>``, named by a hash of its full config; a cell whose ``result.json`` is there
  is not run again, a cell whose worker died resumes from its checkpoint on another worker, and a
  cell that fails on its own is recorded with its error while the others go on. A sweep ends
  whatever the cluster does (``watch``): a scheduler lost or not answering, or no worker for
  ``NO_WORKERS_WAIT`` s, ends it with ``ClusterLost``, and SIGINT / SIGTERM with
  ``SweepInterrupted``; either way after the table is written, the cells not finished recorded as
  failed (the same sweep run again continues them).
- ``run_cell`` is the task: the same ``optimize`` and ``Result.save`` as ``underactuated run``, so
  a cell's genes and metrics equal that run's bit for bit.

Workers must see ``OUT`` (one machine, or a shared file system on a cluster) and run the same
version of ``underactuated``.

The files, one job each, data flowing one way (each imports only those before it): ``spec`` (the
sweep file: ``SweepSpec``, ``load_sweep``, its keys and limits), ``cells`` (a spec expanded into
checked ``Cell`` s), ``worker`` (the Dask task ``run_cell`` and the cell's lock), ``table``
(``SweepTable``, ``read_table``, the summary figure), ``watch`` (the bounded wait on the tasks:
submissions, retries, the scheduler's liveness, signals) and ``driver`` (``sweep``: the folder,
the client, the progress and the outputs).
"""

from .cells import Cell, axis_sizes, cells, check_cost_terms
from .driver import CLOSE_TIMEOUT, claim, close_local, connect, default_out, local_client, sweep
from .spec import (
    ARM_TABLE_KEYS,
    CONNECT_TIMEOUT,
    LOG_FILE,
    MAX_CELLS,
    MODES,
    SPECIAL_AXES,
    SWEEP_FILE,
    SWEEP_KEYS,
    TABLE_CSV,
    TABLE_JSONL,
    TABLE_MD,
    SweepSpec,
    check_scheduler,
    load_sweep,
)
from .table import ROW_HEAD, SUMMARY_METRICS, SweepTable, read_table, summary_figure
from .watch import NO_WORKERS_WAIT, PROBE_TIMEOUT, ClusterLost, SweepInterrupted
from .worker import BUSY_WAIT, CellBusy, prepare_worker, run_cell

#: The name benchmarks/sweep_bench.py imports (``sweep()``'s embedded LocalCluster and its client).
_local_client = local_client

__all__ = [
    "ARM_TABLE_KEYS",
    "BUSY_WAIT",
    "CLOSE_TIMEOUT",
    "CONNECT_TIMEOUT",
    "LOG_FILE",
    "MAX_CELLS",
    "MODES",
    "NO_WORKERS_WAIT",
    "PROBE_TIMEOUT",
    "ROW_HEAD",
    "SPECIAL_AXES",
    "SUMMARY_METRICS",
    "SWEEP_FILE",
    "SWEEP_KEYS",
    "TABLE_CSV",
    "TABLE_JSONL",
    "TABLE_MD",
    "Cell",
    "CellBusy",
    "ClusterLost",
    "SweepInterrupted",
    "SweepSpec",
    "SweepTable",
    "axis_sizes",
    "cells",
    "check_cost_terms",
    "check_scheduler",
    "claim",
    "close_local",
    "connect",
    "default_out",
    "load_sweep",
    "prepare_worker",
    "read_table",
    "run_cell",
    "summary_figure",
    "sweep",
]
