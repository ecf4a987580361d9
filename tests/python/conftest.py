"""Fixtures shared by the Python tests (pytest loads this file itself)."""

import os
import shutil
import tempfile

import pytest


@pytest.fixture
def memory_tmp_path(tmp_path, request):
    """A folder in memory (/dev/shm) where there is one, else pytest's tmp_path: the tuning tests
    write an Optuna storage that syncs on every commit (SQLite after every report, the journal on
    every record), and a disk's syncs would make them several times slower."""
    if not os.access("/dev/shm", os.W_OK):
        yield tmp_path
        return
    prefix = "xsq-%s-" % request.module.__name__.replace("_", "-")
    folder = tempfile.mkdtemp(prefix=prefix, dir="/dev/shm")
    try:
        yield type(tmp_path)(folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
