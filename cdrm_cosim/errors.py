"""Errors a user causes on the command line (data-file errors are
:class:`plant_models.datafiles.ConfigError`)."""


class UsageError(ValueError):
    """A bad command-line value; the message is the one line shown to the user."""
