"""Fixtures shared by test modules."""

import pytest

from consjump.motions.library import MotionLibrary


@pytest.fixture(scope="module")
def default_clips(tmp_path_factory):
    """The built-in library, synthesised into a fresh cache once per test module (the user's cache is left alone)."""
    mp = pytest.MonkeyPatch()
    mp.setenv("CONSJUMP_CACHE", str(tmp_path_factory.mktemp("cache")))
    yield MotionLibrary.load(None, "cpu")
    mp.undo()
