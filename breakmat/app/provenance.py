"""Where a result came from: the versions, the git revision, the command line, the date and
the merged config, written beside the results of every run (``<stem>_provenance.json``)."""

from __future__ import annotations

import json
import platform
import sys
from importlib import metadata

import numpy as np
import scipy

import breakmat

from ..io.stamp import git_revision, now

__all__ = ["git_revision", "provenance", "provenance_json"]


def provenance(command: str, config_toml: str | None = None, argv=None, extra=None) -> dict:
    """The record of a run: ``command`` (e.g. ``"breakmat oedometer"``), the merged config
    text, the command line (``sys.argv`` unless ``argv``), the software it ran on (MKL and
    pypardiso where installed: the default linear solver of the FE host uses them) and the
    entries of ``extra`` (e.g. the linear solver a config's ``"auto"`` stood for)."""
    versions = {
        "breakmat": breakmat.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }
    try:  # the FE host's version from the package metadata, without importing it
        versions["scikit-fem"] = metadata.version("scikit-fem")
    except metadata.PackageNotFoundError:  # pragma: no cover - a dependency of the install
        pass
    for optional in ("pypardiso", "mkl"):
        try:
            versions[optional] = metadata.version(optional)
        except metadata.PackageNotFoundError:
            pass
    return {
        "command": command,
        "command_line": list(sys.argv if argv is None else argv),
        "date": now(),
        "git_revision": git_revision(),
        "versions": versions,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "config_toml": config_toml,
        **(extra or {}),
    }


def provenance_json(
    command: str, config_toml: str | None = None, argv=None, earlier=None, extra=None
) -> str:
    """The JSON text of the sidecar: ``{"runs": [record, ...]}``, the records of ``earlier``
    (the text of the sidecar of the run this one resumes) followed by this run's
    (:func:`provenance`, with ``extra``)."""
    runs = []
    if earlier:
        try:
            runs = list(json.loads(earlier).get("runs", []))
        except (ValueError, AttributeError):
            runs = []
    runs.append(provenance(command, config_toml, argv, extra))
    return json.dumps({"runs": runs}, indent=1) + "\n"
