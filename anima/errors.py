"""User mistakes: one line naming what is wrong and the rule; the CLI exits 2."""


class UsageError(Exception):
    """A user mistake (spec, command line, run directory): printed as one line, exit 2."""
