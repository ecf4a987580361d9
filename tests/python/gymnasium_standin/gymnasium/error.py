"""Gymnasium's error classes used by xsq.gym and the stand-in (stand-in)."""


class Error(Exception):
    """Every Gymnasium error."""


class ResetNeeded(Error):
    """step or render called before reset."""


class UnregisteredEnv(Error):
    """An id that is not registered."""
