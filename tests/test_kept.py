"""Results kept on disk between processes: made once per key, read back with the same numbers, never trusted blindly."""

import control
import numpy as np
import pytest

from active_airbag import _kept
from active_airbag._kept import KEEP_RESULTS_ENV, kept, kept_folder


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv(KEEP_RESULTS_ENV, raising=False)
    return tmp_path


def _never():
    raise AssertionError("computed again")


def test_a_result_is_made_once_and_read_back_with_the_same_numbers(cache_home):
    calls = []

    def make():
        calls.append(1)
        a = np.array([[0.9, 0.05], [-0.2, 0.7]])
        plant = control.ss(a, [[1.0], [0.5]], [[2.0, -1.0]], [[0.3]], 1e-4)
        return {"plant": plant, "c": control.tf([1, 2], [1, 3, 5])}

    first = kept("test", b"one", make)
    again = kept("test", b"one", _never)  # python-control's systems do not pickle as they are: kept as matrices
    assert calls == [1]
    for name in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(again["plant"], name), getattr(first["plant"], name))
    assert again["plant"].dt == 1e-4
    np.testing.assert_array_equal(again["c"].num[0][0], first["c"].num[0][0])
    assert kept("test", b"two", lambda: 2) == 2  # another key, another result
    assert len(list(kept_folder("test").glob("*.pickle"))) == 2
    assert kept_folder("test").is_relative_to(cache_home / "active-airbag")


def test_a_damaged_file_is_made_again_and_keeping_can_be_turned_off(cache_home, monkeypatch):
    kept("test", b"k", lambda: [1, 2, 3])
    (path,) = kept_folder("test").glob("*.pickle")
    path.write_bytes(b"half a pickle")
    assert kept("test", b"k", lambda: [4]) == [4]
    assert kept("test", b"k", _never) == [4]
    monkeypatch.setenv(KEEP_RESULTS_ENV, "0")
    assert kept("test", b"k", lambda: "fresh") == "fresh"


def test_what_cannot_be_kept_is_still_returned(cache_home, tmp_path, monkeypatch):
    assert kept("test", b"lambda", lambda: lambda: 1)() == 1  # not picklable: returned, not kept
    assert not list(kept_folder("test").glob("*"))
    monkeypatch.setattr(_kept, "kept_folder", lambda kind: tmp_path / "a-file" / kind)
    (tmp_path / "a-file").write_text("not a folder")
    assert kept("test", b"x", lambda: 5) == 5
