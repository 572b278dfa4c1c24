"""Output folders: the toolkit replaces only its own files, never writes through links, publishes atomically."""

import json
import os

import pytest

from active_airbag.errors import InputFileError
from active_airbag.outputs import MANIFEST, STAGING_PREFIX, OutputFolder, file_digest, write_file


def _write(folder, names, text="new", **options):
    with OutputFolder.open(folder, names, **options) as out:
        for name in names:
            (out.staging / name).parent.mkdir(exist_ok=True)
            (out.staging / name).write_text(text)
    return out


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def test_a_new_folder_gets_the_files_a_manifest_of_checksums_and_one_mode(tmp_path):
    folder = tmp_path / "a" / "b"
    _write(folder, ["x.csv", "y.png"])
    assert sorted(p.name for p in folder.iterdir()) == sorted([MANIFEST, "x.csv", "y.png"])
    manifest = json.loads((folder / MANIFEST).read_text())["files"]
    assert manifest == {n: [file_digest(folder / n)] for n in ("x.csv", "y.png")}
    assert {p.stat().st_mode & 0o777 for p in folder.iterdir()} == {_umask()}


def test_the_toolkits_own_files_are_replaced_without_force(tmp_path):
    _write(tmp_path / "o", ["x.csv"], text="first")
    _write(tmp_path / "o", ["x.csv"], text="second")
    assert (tmp_path / "o" / "x.csv").read_text() == "second"


def test_a_failed_run_leaves_the_folder_as_it_was(tmp_path):
    folder = tmp_path / "o"
    _write(folder, ["x.csv"], text="old")
    with pytest.raises(RuntimeError), OutputFolder.open(folder, ["x.csv"]) as out:
        (out.staging / "x.csv").write_text("half")
        raise RuntimeError("interrupted")
    assert (folder / "x.csv").read_text() == "old"
    assert not list(folder.glob(STAGING_PREFIX + "*"))
    fresh = tmp_path / "fresh"
    with pytest.raises(RuntimeError), OutputFolder.open(fresh, ["x.csv"]):
        raise RuntimeError("failed before writing")
    assert not fresh.exists()  # no empty folder left behind


def test_a_staging_folder_left_by_an_interrupted_run_is_the_toolkits(tmp_path):
    folder = tmp_path / "o"
    _write(folder, ["x.csv"])
    (folder / (STAGING_PREFIX + "killed")).mkdir()
    (folder / (STAGING_PREFIX + "killed") / "x.csv").write_text("partial")
    _write(folder, ["x.csv"], text="again")  # no --force needed
    assert not list(folder.glob(STAGING_PREFIX + "*"))


def test_a_foreign_file_of_an_outputs_name_is_never_replaced_unless_named(tmp_path):
    folder = tmp_path / "o"
    folder.mkdir()
    (folder / "report.html").write_text("mine")
    for force in (False, True):
        with pytest.raises(InputFileError, match=r"report\.html.*--replace-foreign"):
            OutputFolder.open(folder, ["report.html"], force=force)
    assert (folder / "report.html").read_text() == "mine"
    _write(folder, ["report.html"], replace_foreign=["report.html"])
    assert (folder / "report.html").read_text() == "new"


def test_an_edited_output_is_no_longer_the_toolkits(tmp_path):
    folder = tmp_path / "o"
    _write(folder, ["x.csv"])
    (folder / "x.csv").write_text("edited")
    with pytest.raises(InputFileError, match=r"x\.csv"):
        OutputFolder.open(folder, ["x.csv"], force=True)


def test_foreign_files_of_other_names_need_force_and_are_kept(tmp_path):
    folder = tmp_path / "o"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep")
    with pytest.raises(InputFileError, match=r"not this toolkit's \(notes\.txt\); pass --force"):
        OutputFolder.open(folder, ["x.csv"])
    _write(folder, ["x.csv"], force=True)
    assert (folder / "notes.txt").read_text() == "keep" and (folder / "x.csv").exists()


def test_nothing_is_written_through_links(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    with pytest.raises(InputFileError, match="symbolic link"):
        OutputFolder.open(tmp_path / "link", ["x.csv"])
    folder = tmp_path / "o"
    folder.mkdir()
    target = tmp_path / "elsewhere.csv"
    (folder / "x.csv").symlink_to(target)  # dangling
    with pytest.raises(InputFileError, match=r"x\.csv"):
        OutputFolder.open(folder, ["x.csv"], force=True)
    _write(folder, ["x.csv"], replace_foreign=["x.csv"])
    assert not target.exists()  # the link was replaced, its target never created
    assert not (folder / "x.csv").is_symlink() and (folder / "x.csv").read_text() == "new"


def test_an_output_name_taken_by_a_folder_is_refused(tmp_path):
    folder = tmp_path / "o"
    (folder / "x.csv").mkdir(parents=True)
    with pytest.raises(InputFileError, match="a folder"):
        OutputFolder.open(folder, ["x.csv"], force=True, replace_foreign=["x.csv"])


def test_the_out_place_must_be_a_folder(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputFileError, match="is a file"):
        OutputFolder.open(tmp_path / "file", ["x.csv"])
    with pytest.raises(InputFileError, match="cannot be created"):
        OutputFolder.open(tmp_path / "file" / "sub", ["x.csv"])
    with pytest.raises(InputFileError, match="must name a folder"):
        OutputFolder.open("", ["x.csv"])


def test_write_file_is_atomic_and_refuses_links_folders_and_missing_parents(tmp_path):
    p = tmp_path / "s.toml"
    write_file(p, b"a = 1\n", overwrite=False)
    with pytest.raises(InputFileError, match="exists; pass --force"):
        write_file(p, b"a = 2\n", overwrite=False)
    write_file(p, b"a = 2\n", overwrite=True)
    assert p.read_text() == "a = 2\n" and p.stat().st_mode & 0o777 == _umask()
    link = tmp_path / "l.toml"
    link.symlink_to(tmp_path / "target.toml")
    with pytest.raises(InputFileError, match="symbolic link"):
        write_file(link, b"", overwrite=True)
    assert not (tmp_path / "target.toml").exists()
    with pytest.raises(InputFileError, match="is a folder"):
        write_file(tmp_path, b"", overwrite=True)
    with pytest.raises(InputFileError, match="does not exist"):
        write_file(tmp_path / "nodir" / "x.toml", b"", overwrite=False)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["l.toml", "s.toml"]  # no temporary file left


def test_permission_denied_gives_one_line(tmp_path, monkeypatch, capsys):
    """As root the file system never refuses, so the refusal is staged: the rename into place is denied."""
    from active_airbag.cli import main

    def denied(src, dst):
        raise PermissionError(13, "Permission denied", str(dst))

    monkeypatch.setattr(os, "replace", denied)
    assert main(["simulate", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Permission denied" in err[0] and "run" in err[0]
    assert main(["export-scenario", str(tmp_path / "s.toml")]) == 2
    assert "Permission denied" in capsys.readouterr().err
    assert not (tmp_path / "s.toml").exists()


def test_earlier_outputs_stay_listed_while_unchanged(tmp_path):
    folder = tmp_path / "o"
    _write(folder, ["a.csv", "b.csv"])
    _write(folder, ["a.csv"], text="again")  # b.csv not written this time: kept, still the toolkit's
    manifest = json.loads((folder / MANIFEST).read_text())["files"]
    assert manifest == {n: [file_digest(folder / n)] for n in ("a.csv", "b.csv")}
    (folder / "b.csv").write_text("edited")
    _write(folder, ["a.csv"], force=True)  # b.csv is the user's now: written beside, dropped from the manifest
    assert set(json.loads((folder / MANIFEST).read_text())["files"]) == {"a.csv"}
    assert (folder / "b.csv").read_text() == "edited"


def test_a_linked_subfolder_is_never_written_through(tmp_path):
    folder = tmp_path / "o"
    folder.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (folder / "Channel").symlink_to(elsewhere)
    with pytest.raises(InputFileError, match="link"):
        _write(folder, ["t.mme", "Channel/t.001"], force=True)
    assert list(elsewhere.iterdir()) == [] and not (folder / "t.mme").exists()  # nothing published at all
    _write(tmp_path / "fresh", ["t.mme", "Channel/t.001"])
    assert (tmp_path / "fresh" / "Channel" / "t.001").read_text() == "new"
