"""Sweeps: many trainings of a spec's variants and seeds, on Ray, into one table.

``anima sweep SWEEP.yaml`` (docs/sweeps.md): :mod:`~anima.sweep.file` reads and
validates the sweep file and expands it into trials, :mod:`~anima.sweep.trial` trains
and evaluates one trial (what a Ray task runs), :mod:`~anima.sweep.runner` drives them
and writes the table, whose numbers :mod:`~anima.sweep.table` picks and lays out.
"""


def cli(args) -> int:
    from anima.sweep.runner import cli as run_cli

    return run_cli(args)
