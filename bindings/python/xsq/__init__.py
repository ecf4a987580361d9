"""libxsq for Python, over its C ABI (ctypes). See docs/python.md.

`xsq.__version__` is the loaded library's version (`xsq.version()`); the package's own version
(`xsq._version.VERSION`, its pip metadata) is the same release.
"""

from ._lib import (XsqError, XsqIndexError, XsqKeyError, XsqMemoryError, XsqOSError,
                   XsqRuntimeError, XsqTypeError, XsqValueError)
from . import _version  # noqa: F401 - xsq._version.VERSION, the pip metadata's version
from .core import (Agent, Config, CsvLogger, Env, Evaluation, Model, Registry, Similarity,
                   SparseModel, abi_version, algorithms, config_keys, environments, version)
from . import experimental, gym, spaces, wrappers

__version__: str = version()


def __getattr__(name: str):  # type: ignore[no-untyped-def]
    """xsq.tune (the Optuna tuner, docs/tutorials/tune.md) is imported on first use."""
    if name == "tune":
        import importlib
        return importlib.import_module(".tune", __name__)
    raise AttributeError("module 'xsq' has no attribute '%s'" % name)


__all__ = ["Agent", "Config", "CsvLogger", "Env", "Evaluation", "Model", "Registry", "Similarity",
           "SparseModel", "XsqError", "XsqIndexError",
           "XsqKeyError", "XsqMemoryError", "XsqOSError", "XsqRuntimeError", "XsqTypeError",
           "XsqValueError", "__version__", "abi_version", "algorithms", "config_keys",
           "environments", "experimental", "gym", "spaces", "version", "wrappers"]
