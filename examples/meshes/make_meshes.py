"""Make the shipped ``.msh`` files from their ``.geo`` scripts with gmsh, and check them.

    python examples/meshes/make_meshes.py            # every .geo of this folder -> .msh here
    python examples/meshes/make_meshes.py --out DIR  # into DIR instead

gmsh is optional (``pip install gmsh`` or the extra ``breakmat[gmsh]``): without it the
script says so and exits cleanly, and the ``.msh`` files shipped beside the ``.geo`` files
are the ones to use. Each mesh made is read back with :func:`fem.meshfile.read_mesh`, which
refuses what breakmat cannot solve on (``docs/meshes.md``), and summarised.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def have_gmsh() -> bool:
    """True when the gmsh Python module imports (its wheel needs a few system libraries)."""
    try:
        import gmsh  # noqa: F401
    except (ImportError, OSError):
        return False
    return True


def make(geo, msh, numbers=None) -> Path:
    """Mesh ``geo`` in 2-D with gmsh and write ``msh``; ``numbers`` set the script's
    ``DefineConstant`` values (as ``gmsh -setnumber NAME VALUE``).

    gmsh's library sets SIGPIPE to its default action (the process dies when it writes to a
    closed pipe, e.g. to a worker process that exited) and does not restore it; the handlers
    of SIGPIPE and SIGINT are put back as they were, so that a process that made a mesh
    behaves as before."""
    import gmsh

    argv = ["gmsh"]
    for name, value in (numbers or {}).items():
        argv += ["-setnumber", str(name), repr(float(value))]
    saved = {s: signal.getsignal(s) for s in (signal.SIGPIPE, signal.SIGINT)}
    gmsh.initialize(argv, readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(geo))
        gmsh.model.mesh.generate(2)
        gmsh.write(str(msh))
    finally:
        gmsh.finalize()
        for s, handler in saved.items():
            signal.signal(s, handler)
    return Path(msh)


def summary(path) -> str:
    """One line on a mesh file: its element kind, sizes and physical groups."""
    from fem.meshfile import read_mesh

    m = read_mesh(path)
    lines = ", ".join(f"{k} ({len(v)})" for k, v in m.boundaries.items())
    regions = ", ".join(f"{k} ({len(v)})" for k, v in m.subdomains.items())
    size = Path(path).stat().st_size / 1024
    return (
        f"{Path(path).name}: {type(m).__name__}, {m.nelements} elements, {m.p.shape[1]} nodes, "
        f"{size:.0f} KB; boundaries {lines}; regions {regions}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=HERE, help="folder of the .msh files")
    args = ap.parse_args(argv)
    if not have_gmsh():
        print(
            "gmsh is not installed (pip install gmsh): the shipped .msh files are used as they are"
        )
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    for geo in sorted(HERE.glob("*.geo")):
        msh = make(geo, args.out / geo.with_suffix(".msh").name)
        print(summary(msh))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parents[1]))  # the repository, for fem
    sys.exit(main())
