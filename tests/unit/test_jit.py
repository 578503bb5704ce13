"""Where the compiled kernels cache: beside the source where it can be written, else a folder that can."""

import os

import pytest

from platoon.core import jit


@pytest.fixture
def read_only_package(monkeypatch):
    # As root every folder passes os.access, so the install's read-only folder is what os.access says of it.
    real = os.access
    monkeypatch.setattr(jit.os, "access", lambda path, mode: False if path == jit.PACKAGE_DIR else real(path, mode))
    monkeypatch.delenv(jit.CACHE_ENV, raising=False)


def test_a_writable_install_and_a_named_folder_are_left_to_numba(monkeypatch, tmp_path):
    monkeypatch.delenv(jit.CACHE_ENV, raising=False)
    assert jit.cache_dir() is None
    monkeypatch.setenv(jit.CACHE_ENV, str(tmp_path))
    assert jit.cache_dir() is None


def test_a_read_only_install_caches_in_the_users_cache(read_only_package, monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert jit.cache_dir() == tmp_path / "platoon" / "numba"
    assert (tmp_path / "platoon" / "numba").is_dir()


def test_without_a_writable_home_the_temporary_folder_serves(read_only_package, monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    monkeypatch.setattr(jit.tempfile, "gettempdir", lambda: str(tmp_path))
    assert jit.cache_dir() == tmp_path / f"platoon-numba-{os.getuid()}"
