"""Training: the runner (:func:`train`), its collectors per backend, the run directory.

- :mod:`anima.train.runner`: ``train(spec, run_dir, ...)``, the one loop;
- :mod:`anima.train.host` and :mod:`anima.train.device`: the collectors;
- :mod:`anima.train.tally`: the report sums every collector hands over;
- :mod:`anima.train.rundir`: fresh runs, resumes, the checkpoint's run record;
- :mod:`anima.train.lock`: one writer per run directory;
- :mod:`anima.train.logger`, :mod:`anima.train.signals`: the sinks, SIGINT/SIGTERM.
"""

from anima.train.runner import CHECKPOINT_SECONDS, CHECKPOINT_STEPS, KEEP, REPORT_STEPS, cli, train

__all__ = ["CHECKPOINT_SECONDS", "CHECKPOINT_STEPS", "KEEP", "REPORT_STEPS", "cli", "train"]
