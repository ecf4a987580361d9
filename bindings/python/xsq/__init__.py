"""libxsq for Python, over its C ABI (ctypes). See README.md "Python"."""

from ._lib import (XsqError, XsqIndexError, XsqKeyError, XsqOSError, XsqRuntimeError,
                   XsqTypeError, XsqValueError)
from .core import Agent, Config, Env, abi_version, algorithms, config_keys, version

__all__ = ["Agent", "Config", "Env", "XsqError", "XsqIndexError", "XsqKeyError", "XsqOSError",
           "XsqRuntimeError", "XsqTypeError", "XsqValueError", "abi_version", "algorithms",
           "config_keys", "version"]
