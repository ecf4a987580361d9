"""libxsq for Python, over its C ABI (ctypes). See README.md "Python"."""

from ._lib import (XsqError, XsqIndexError, XsqKeyError, XsqMemoryError, XsqOSError,
                   XsqRuntimeError, XsqTypeError, XsqValueError)
from .core import (Agent, Config, Env, Registry, Similarity, abi_version, algorithms, config_keys,
                   environments, version)

__all__ = ["Agent", "Config", "Env", "Registry", "Similarity", "XsqError", "XsqIndexError",
           "XsqKeyError", "XsqMemoryError", "XsqOSError", "XsqRuntimeError", "XsqTypeError",
           "XsqValueError", "abi_version", "algorithms", "config_keys", "environments", "version"]
