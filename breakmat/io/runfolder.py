"""An output folder that one run owns: a lock while the run writes, and a manifest of its files.

:class:`RunFolder` is a context manager. Entering it
- creates the folder;
- takes an exclusive lock on ``.breakmat.lock`` in it (``fcntl.flock``, released when the
  process ends, however it ends), so that a second run into the same folder stops at once with
  a clear error instead of mixing its files with the first one's;
- when the folder holds the manifest of an earlier run, refuses to start (a new run would leave
  the old run's files beside its own), unless ``overwrite`` (the files the manifest names are
  removed, and nothing else) or ``resume`` (the run continues that one's files).

The run then names every file it writes with :meth:`RunFolder.add`; the manifest
``.breakmat-manifest.json`` is rewritten atomically at each new name, so it is complete even
after a kill. A folder that the run created and in which no result was kept (:meth:`keep`:
bad input found before the first result) is removed again on exit, with the files it named:
bad input leaves no output folder.

:func:`output_folder` is the check of a folder name before anything is computed (every
command's ``--out``, and :class:`RunFolder` itself): not empty, not a file, not under a file.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
from pathlib import Path

from .atomic import atomic_write_text

__all__ = ["LOCK_NAME", "MANIFEST_NAME", "FolderInUse", "RunFolder", "output_folder"]

LOCK_NAME = ".breakmat.lock"
MANIFEST_NAME = ".breakmat-manifest.json"


class FolderInUse(RuntimeError):
    """Another run holds the lock of the output folder."""


def output_folder(path, option: str = "output folder") -> Path:
    """``path`` as the Path of an output folder that can be created or used; ValueError
    naming ``option`` (e.g. ``"--out"``) when it is empty (``--out ""`` would write into the
    working directory), an existing file, or under a file (``--out s.toml/sub``)."""
    if isinstance(path, str) and not path.strip():
        raise ValueError(f"{option} is empty; give the name of a folder")
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{option} {str(out)!r} exists and is not a folder")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(
                    f"{option} {str(out)!r} lies under {str(parent)!r}, which is a file, not a "
                    "folder"
                )
            break
    return out


class RunFolder:
    """The output folder ``path`` of one run (module docstring).

    Parameters
    ----------
    path : path-like
        The folder; created if missing.
    command : str
        What writes there (e.g. ``"breakmat oedometer"``), recorded in the manifest.
    overwrite : bool
        Remove the files of an earlier run's manifest before starting.
    resume : bool
        Continue the earlier run in the folder (its manifest is kept and extended).
    """

    def __init__(self, path, command: str, overwrite: bool = False, resume: bool = False):
        self.path, self._given = Path(path), path
        self.command = command
        self.overwrite, self.resume = bool(overwrite), bool(resume)
        self.files: list[str] = []
        self._lock = None
        self._created = False
        self._kept = False

    @property
    def manifest(self) -> Path:
        return self.path / MANIFEST_NAME

    def __enter__(self) -> RunFolder:
        output_folder(self._given)
        if self.resume and not self.path.is_dir():
            raise ValueError(
                f"cannot resume: there is no output folder {str(self.path)!r} (and so no config "
                "of the interrupted run)"
            )
        self._created = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.path / LOCK_NAME, "a+")  # noqa: SIM115 (held until __exit__)
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            self._lock = None
            raise FolderInUse(
                f"output folder {str(self.path)!r} is in use by another breakmat run; wait for "
                "it to finish or choose another --out"
            ) from None
        try:
            self._claim()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc) -> None:
        if self._lock is None:
            return
        if self._created and not self._kept:
            for name in (*self.files, MANIFEST_NAME, LOCK_NAME):
                (self.path / name).unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                self.path.rmdir()  # only if nothing else was put there meanwhile
        fcntl.flock(self._lock, fcntl.LOCK_UN)
        self._lock.close()
        self._lock = None

    def _claim(self) -> None:
        earlier = self._read_manifest()
        if earlier is None:
            self._write_manifest()
            return
        if self.resume:  # the earlier run's manifest goes on, under its command
            self.files = list(earlier.get("files", []))
            self.command = str(earlier.get("command", self.command))
            return
        if not self.overwrite:
            raise ValueError(
                f"output folder {str(self.path)!r} holds the {len(earlier.get('files', []))} "
                f"files of an earlier run ({earlier.get('command', 'breakmat')}); give --overwrite "
                "to replace them, --resume to continue that run, or another --out"
            )
        for name in earlier.get("files", []):
            target = self.path / name
            if target.parent == self.path and target.is_file():
                target.unlink()
        self._write_manifest()

    def _read_manifest(self) -> dict | None:
        if not self.manifest.is_file():
            return None
        try:
            data = json.loads(self.manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ValueError(
                f"{str(self.manifest)!r} (the list of an earlier run's files) is damaged ({exc}); "
                "remove the folder's old files by hand, or choose another --out"
            ) from exc
        if not isinstance(data, dict) or not isinstance(data.get("files", []), list):
            raise ValueError(f"{str(self.manifest)!r} is not a breakmat manifest")
        return data

    def keep(self) -> None:
        """The run has results on disk: keep the folder whatever happens next."""
        self._kept = True

    def add(self, path) -> Path:
        """Record a file of the run (a path in the folder); returns it."""
        path = Path(path)
        if path.parent.resolve() != self.path.resolve():
            raise ValueError(f"{str(path)!r} is not in the run's folder {str(self.path)!r}")
        if path.name not in self.files:
            self.files.append(path.name)
            self._write_manifest()
        return path

    def _write_manifest(self) -> None:
        text = json.dumps({"command": self.command, "files": self.files}, indent=1) + "\n"
        atomic_write_text(self.manifest, text, durable=False)
