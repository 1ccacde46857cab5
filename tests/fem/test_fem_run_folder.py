"""One run per output folder: a second run into a folder in use is refused, a re-run into a
used folder refuses unless told to overwrite, and then removes exactly the earlier run's files
(issue 14, defects 1 and 2: before, both runs exited 0 and mixed or left stale files)."""

from __future__ import annotations

import json

import pytest

from breakmat.io.runfolder import FolderInUse, RunFolder
from fem.run import run

LINEAR = {
    "material": {"model": "linear_elastic", "E": 80e6, "nu": 0.3, "p0": 2e3},
    "mesh": {"nr": 2, "nz": 2},
    "loading": {"control": "pressure", "targets": [1e5], "steps": 4, "spacing": "linear"},
}


def _visible(folder):
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path):
    with RunFolder(tmp_path, "another breakmat run"):
        with pytest.raises(FolderInUse, match="in use by another breakmat run"):
            run(LINEAR, tmp_path, progress=False)
    assert _visible(tmp_path) == []  # the refused run wrote nothing


def test_a_rerun_refuses_then_overwrite_removes_exactly_the_old_files(tmp_path):
    run(LINEAR, tmp_path, progress=False)
    first = _visible(tmp_path)
    assert "oedometer_0004.vtu" in first
    (tmp_path / "notes.txt").write_text("mine")  # not the run's: must survive
    with pytest.raises(ValueError, match="files of an earlier run.*--overwrite"):
        run(LINEAR, tmp_path, progress=False)
    shorter = {**LINEAR, "loading": {**LINEAR["loading"], "steps": 2}}
    run(shorter, tmp_path, progress=False, overwrite=True)
    after = _visible(tmp_path)
    assert "oedometer_0004.vtu" not in after and "oedometer_0002.vtu" in after
    assert "notes.txt" in after
    manifest = json.loads((tmp_path / ".breakmat-manifest.json").read_text())
    assert sorted(manifest["files"]) == sorted(set(after) - {"notes.txt"})


def test_a_damaged_manifest_is_a_clear_error(tmp_path):
    (tmp_path / ".breakmat-manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="damaged"):
        run(LINEAR, tmp_path, progress=False, overwrite=True)
