"""An output folder that one run owns: a lock while the run writes, and a manifest of its files.

:class:`RunFolder` is a context manager. Entering it
- creates the folder;
- takes an exclusive lock on ``.breakmat.lock`` in it (``fcntl.flock``, released when the
  process ends, however it ends), so that a second run into the same folder stops at once with
  a clear error instead of mixing its files with the first one's;
- when the folder holds the manifest of an earlier run, refuses to start (a new run would leave
  the old run's files beside its own), unless ``overwrite`` (the files the manifest names are
  removed, and nothing else) or ``resume`` (the run continues that one's files).

The run then names every file it writes with :meth:`RunFolder.add` (a file in the folder or in
a subfolder of it, e.g. a sweep's ``runs/run_0000.csv``; :meth:`RunFolder.add_all` names many
at once); the manifest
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
    resumable : bool
        The command can resume an earlier run (its message then says so).
    """

    def __init__(
        self,
        path,
        command: str,
        overwrite: bool = False,
        resume: bool = False,
        resumable: bool = True,
    ):
        self.path, self._given = Path(path), path
        self.command = command
        self.overwrite, self.resume, self.resumable = bool(overwrite), bool(resume), resumable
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
            self._remove(self.files)
            for name in (MANIFEST_NAME, LOCK_NAME):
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
            resume = ", --resume to continue that run," if self.resumable else ""
            raise ValueError(
                f"output folder {str(self.path)!r} holds the {len(earlier.get('files', []))} "
                f"files of an earlier run ({earlier.get('command', 'breakmat')}); give --overwrite "
                f"to replace them{resume} or another --out"
            )
        self._remove(earlier.get("files", []))
        self._write_manifest()

    def _remove(self, names) -> None:
        """Remove the files ``names`` (paths relative to the folder, none outside it), then
        the subfolders they leave empty."""
        root = self.path.resolve()
        folders = set()
        for name in names:
            target = self.path / name
            if root not in target.resolve().parents:
                continue
            folders.update(p for p in target.parents if root in p.resolve().parents)
            if target.is_file():
                target.unlink()
        for folder in sorted(folders, key=lambda p: len(p.parts), reverse=True):
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty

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
        """Record a file of the run (a path in the folder or a subfolder of it); returns it."""
        self.add_all([path])
        return Path(path)

    def add_all(self, paths) -> None:
        """Record many files of the run at once (one rewrite of the manifest)."""
        new = [n for n in map(self._name, paths) if n not in self.files]
        if new:
            self.files.extend(dict.fromkeys(new))
            self._write_manifest()

    def _name(self, path) -> str:
        """The manifest's name of ``path``: its path relative to the folder (the file name for
        a file in the folder itself, ``runs/run_0000.csv`` in a subfolder)."""
        path = Path(path)
        try:
            rel = path.parent.resolve().relative_to(self.path.resolve()) / path.name
        except ValueError:
            raise ValueError(
                f"{str(path)!r} is not in the run's folder {str(self.path)!r}"
            ) from None
        if rel.name in ("", ".", "..") or str(rel) in (MANIFEST_NAME, LOCK_NAME):
            raise ValueError(f"{str(path)!r} cannot be a file of the run")
        return rel.as_posix()

    def _write_manifest(self) -> None:
        text = json.dumps({"command": self.command, "files": self.files}, indent=1) + "\n"
        atomic_write_text(self.manifest, text, durable=False)
