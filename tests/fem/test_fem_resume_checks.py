"""--resume verifies what it resumes from (issue 14, defect 4): a damaged VTU before the
checkpoint, a torn CSV row, a truncated checkpoint or PVD are clear errors naming the file and
saying what to do (before: a "successful" resume, a zip() error, or exit 3 "a bug")."""

from __future__ import annotations

import pytest
from fem_helpers import interrupt_after

from breakmat.app import cli
from fem.run import run

LINEAR = {
    "material": {"model": "linear_elastic", "E": 80e6, "nu": 0.3, "p0": 2e3},
    "mesh": {"nr": 2, "nz": 2},
    "loading": {"control": "pressure", "targets": [1e6, 2e5], "steps": [3, 2]},
}


def _interrupted(out, k=3):
    stop = interrupt_after(k)

    with pytest.raises(KeyboardInterrupt):
        run(LINEAR, out, progress=False, checkpoint=True, on_step=stop)


def _truncate(path, keep=0.5):
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def test_an_intact_run_resumes(tmp_path):
    _interrupted(tmp_path)
    res = run(LINEAR, tmp_path, progress=False, resume=True)
    assert res.resumed_from == 3 and len(res.table["step"]) == 6


def test_a_truncated_vtu_before_the_checkpoint_is_named(tmp_path):
    _interrupted(tmp_path)
    _truncate(tmp_path / "oedometer_0001.vtu")
    with pytest.raises(ValueError, match=r"oedometer_0001\.vtu.*differs.*--overwrite"):
        run(LINEAR, tmp_path, progress=False, resume=True)


def test_a_missing_vtu_is_named(tmp_path):
    _interrupted(tmp_path)
    (tmp_path / "oedometer_0002.vtu").unlink()
    with pytest.raises(ValueError, match=r"oedometer_0002\.vtu.*missing"):
        run(LINEAR, tmp_path, progress=False, resume=True)


def test_an_edited_csv_is_refused(tmp_path):
    _interrupted(tmp_path)
    csv = tmp_path / "oedometer.csv"
    csv.write_text(csv.read_text().replace("\n1,", "\n1,9", 1))
    with pytest.raises(ValueError, match="oedometer.csv.*differs"):
        run(LINEAR, tmp_path, progress=False, resume=True)


def test_a_torn_csv_row_is_a_clear_error(tmp_path):
    _interrupted(tmp_path)
    csv = tmp_path / "oedometer.csv"
    lines = csv.read_text().splitlines(keepends=True)
    lines[3] = lines[3][: len(lines[3]) // 2] + "\n"  # the stamp, the header, step 0, step 1
    csv.write_text("".join(lines))
    with pytest.raises(ValueError, match="oedometer.csv"):
        run(LINEAR, tmp_path, progress=False, resume=True)


@pytest.mark.parametrize(
    "name, words", [("oedometer_checkpoint.npz", "damaged"), ("oedometer.pvd", "damaged")]
)
def test_a_truncated_checkpoint_or_pvd_is_bad_input_not_a_bug(tmp_path, capsys, name, words):
    _interrupted(tmp_path)
    _truncate(tmp_path / name, 0.3)
    assert cli.main(["oedometer", "--out", str(tmp_path), "--resume", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert words in err and name in err and "bug" not in err
