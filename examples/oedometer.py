r"""Oedometer test of a crushable slag with the Shen & Liu (2019) model, through the Python API.

Objective
    Run the boundary-value problem behind every one-dimensional compression test: a cylindrical
    specimen (R = 25 mm, H = 20 mm) in a rigid ring, loaded through the top platen by a pressure
    to 690 MPa and unloaded to 1 MPa (the embedded default of :mod:`fem.config`: the calibrated
    Black Beauty slag of ``examples/hagerty_slag.py``). The material law is evaluated at every
    Gauss point by :meth:`breakmat.ShenLiu2019.update`; with a smooth ring the specimen stays
    homogeneous, so the result equals the material-point oedometer path of
    :func:`breakmat.driver.oedometer` (``tests/fem/test_fem_homogeneous.py`` checks this to 1e-9).
    Change ``boundary={"wall": "rough"}`` or give a layered ``gradation`` to make it
    non-homogeneous, which is what the FE host is for.

Equations
    Axisymmetric small-strain equilibrium on the meridian section :math:`\Omega` (r, z), with
    the strain vector :math:`\varepsilon = [u_{r,r},\ u_{z,z},\ u_r/r,\ u_{r,z}+u_{z,r}]`
    (engineering shear, layout ``[rr, zz, tt, rz]``) and the weight :math:`2\pi r`:

    .. math:: R(u) = \int_\Omega \varepsilon(v)^T\sigma(\varepsilon(u))\,2\pi r\,dA
              - \int_{\Gamma_{top}} v_z\,(-p_{platen})\,2\pi r\,ds = 0 \quad\forall v,

    solved by Newton's method with the material's consistent tangent
    :math:`\partial\sigma/\partial\varepsilon` (quadratic convergence),
    :math:`u_r = 0` on the axis and on the ring (smooth: :math:`u_z` free), :math:`u_z = 0` at
    the base. The stress comes from the Hertz strain and the gradation (Lam, D) walks along its
    breakage path where the yield (41) is reached (:mod:`breakmat.models.shen_liu_2019.material`).
    Each converged step is committed and written (VTU + PVD, CSV) before the next begins. The run
    is made inside :func:`fem.tuning.process_tuning`, with the process settings that
    ``breakmat oedometer`` applies (the allocator keeps the memory it frees, MKL's threads sleep
    between calls): the same answer, in less time.

What to look at
    ``oedometer_e_logp.png`` (void ratio against log vertical stress: the elastic, breakage and
    stiffer unloading branches) and ``oedometer.pvd`` in ParaView (colour by D or lam_min).

Run time
    ``python examples/oedometer.py OUTDIR``: 60 steps on an 8 x 6 mesh of 9-node quadrilaterals,
    about 4 s; ``main(outdir, coarse=True)`` (2 x 2 mesh, 16 steps, what the tests run) about 1 s.
"""

from __future__ import annotations

import sys
from pathlib import Path

from fem.run import run
from fem.tuning import process_tuning

COARSE = {"mesh": {"nr": 2, "nz": 2}, "loading": {"steps": [12, 4]}}


def main(outdir, coarse: bool = False, progress: bool = True, **sections):
    """Run the example into ``outdir``; returns the :class:`fem.run.OedometerResult`.

    ``sections`` override config sections, e.g. ``material={...}``.
    """
    config = {**(COARSE if coarse else {}), **sections}
    outdir = Path(outdir)
    with process_tuning():
        result = run(config, outdir, progress=progress)
    plot(result, outdir / "oedometer_e_logp.png")
    print(f"wrote {result.files['csv']} and {result.files.get('pvd', '(no VTU)')}")
    print(result.summary())
    return result


def plot(result, path):
    """Void ratio (or axial strain) against vertical stress, log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.table
    fig, ax = plt.subplots(figsize=(5, 4))
    if "mean_e" in t:
        ax.semilogx(t["sigma_v_platen"] / 1e6, t["mean_e"], "o-", ms=3)
        ax.set_ylabel("void ratio e")
    else:
        ax.semilogx(t["sigma_v_platen"] / 1e6, t["axial_strain"], "o-", ms=3)
        ax.set_ylabel("axial strain")
        ax.invert_yaxis()
    ax.set_xlabel("vertical stress (MPa)")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python examples/oedometer.py OUTDIR")
    main(sys.argv[1])
