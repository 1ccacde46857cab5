r"""What wall friction does to an oedometer test: the calibrated slag in a smooth, a Coulomb and
a bonded ring.

Objective
    Quantify the side friction of a steel ring on a crushable material: how much of the platen
    load the ring carries, how the breakage varies with depth, and how far the compression
    curve an oedometer test reports (against the platen stress) is from the specimen's own
    (against its mean vertical stress). The specimen is the FE default (the calibrated slag of
    ``examples/hagerty_slag.py``, R = 25 mm, H = 20 mm, lam_min = 0.25, D = 1.0), loaded by a
    rigid platen under force control (a loading frame) to 690 MPa and unloaded to 1 MPa, in
    five rings: smooth, Coulomb with mu = tan(delta) = 0.1, 0.2 and 0.4, and bonded (rough).

Equations (THEORY section 9)
    Ring r = R: u_r = 0, :math:`|\tau| \le \mu\,\sigma_n` (stick or slip, exact at the converged
    state, :class:`fem.boundary.CoulombFriction`). Statics of the specimen:
    :math:`F_{platen} = F_{base} + F_{ring}`. At small mu, :math:`F_{base}/F_{platen} \approx
    1 - 2\mu K_0 H/R`; Janssen's :math:`\exp(-2\mu K H/R)` with the ring's lateral ratio K.

What to look at
    ``wall_friction.png``: (a) F_base/F_platen against the platen stress, (b) D against the
    height above the base at about 50 MPa (breakage under way) and at 690 MPa (near the
    ultimate gradation), (c) the apparent compression curves (solid: e against the
    platen stress; dashed: against the specimen-mean vertical stress), (d) the lateral ratio on
    the ring. The returned dict has, per ring, the peak shares (``share_ring``,
    ``ratio_base``), Janssen's prediction (``janssen``), D at the top and the bottom slab
    (``D_top``, ``D_bottom``; ``*_mid`` at ``mid_load``), the specimen-mean stress at the peak (``sigma_mean_peak``), the
    Newton iterations per step and the cuts. A ring whose unloading fails (step cut limit)
    keeps its computed part and says where it stopped (``unloading_failed_at``, Pa); the
    loading branch must finish.

Run time
    ``python examples/wall_friction.py OUTDIR``: a 12 x 16 mesh, 40 + 20 steps per ring,
    about 1-2 min in all on this machine; ``main(outdir, coarse=True)`` (the default 8 x 6 mesh,
    16 + 8 steps, what the tests run) about 10 s. ``docs/wall_friction.png`` (in
    ``docs/wall_friction.md``) is this figure (``main(OUTDIR)``, dpi 100).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from breakmat.app import friction_plots as fp
from breakmat.app import plots
from fem.oedometer import build, programme
from fem.solver import StepCutLimitError
from fem.tuning import process_tuning

RINGS = {
    "smooth": {"wall": "smooth"},
    "mu = 0.1": {"wall": "coulomb", "wall_friction": 0.1},
    "mu = 0.2": {"wall": "coulomb", "wall_friction": 0.2},
    "mu = 0.4": {"wall": "coulomb", "wall_friction": 0.4},
    "bonded": {"wall": "rough"},
}
PEAK = 690e6  # Pa
MID = 50e6  # Pa: the depth profiles are also drawn at the first step at or above it
UNLOAD = 1e6  # Pa


def run_ring(boundary: dict, mesh: dict, steps) -> dict:
    """Response table, the depth profile at the peak and the Newton counts of one ring."""
    oed = build(
        {
            "boundary": boundary,
            "mesh": mesh,
            "loading": {"control": "force", "targets": [PEAK, UNLOAD], "steps": list(steps)},
        }
    )
    c = oed.initial()
    rows, iterations, cuts, profile, failed = [oed.response(c)], [], 0, None, None
    mid = None
    for t in programme(c.t, oed.config.targets, oed.config.steps, oed.config.spacing):
        try:
            c, report = oed.advance(c, t)
        except StepCutLimitError as exc:
            if profile is None:
                raise  # the loading branch must finish
            failed = (exc.committed.t, str(exc))  # keep the computed part of the unloading
            break
        rows.append(oed.response(c))
        iterations.append(report.iterations)
        cuts += report.cuts
        if t == PEAK:
            profile = oed.depth_profile(c)
        if mid is None and t >= MID:
            mid = (t, oed.depth_profile(c))
    table = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    return {
        "table": table,
        "profile": profile,
        "mid": mid,
        "iterations": iterations,
        "cuts": cuts,
        "oed": oed,
        "failed": failed,
    }


def main(outdir, coarse: bool = False, dpi: int = 100) -> dict:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    mesh = {"nr": 8, "nz": 6} if coarse else {"nr": 12, "nz": 16}
    steps = (16, 8) if coarse else (40, 20)
    with process_tuning():  # the process settings of `breakmat oedometer` (fem.tuning)
        runs = {label: run_ring(b, mesh, steps) for label, b in RINGS.items()}
    oed = runs["smooth"]["oed"]
    H, R = oed.height, oed.radius
    e0 = oed.config.material["e0"]

    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 8.5), layout="constrained")
    ax = [fig.add_subplot(2, 2, i + 1) for i in range(4)]
    summary = {}
    for k, (label, r) in enumerate(runs.items()):
        t = r["table"]
        color = f"C{k}"
        fp.draw_forces(ax[0], None, t, label, color=color)
        fp.draw_depth(ax[1], r["profile"], "D", H, label, color=color, marker="o", ms=3)
        fp.draw_depth(ax[1], r["mid"][1], "D", H, None, color=color, marker="s", ms=3, ls="--")
        if label in ("smooth", "mu = 0.2", "bonded"):
            fp.draw_apparent(ax[2], t, e0, label, color=color)
        s = t["sigma_v_platen"] / 1e6
        load = np.arange(len(s)) <= int(np.argmax(s))
        ax[3].semilogx(s[load][1:], t["lateral_ratio"][load][1:], color=color, label=label)
        i = int(np.argmax(t["F_platen"]))
        mu = RINGS[label].get("wall_friction", 0.0)
        summary[label] = {
            "share_ring": float(t["F_ring"][i] / t["F_platen"][i]),
            "ratio_base": float(t["F_base"][i] / t["F_platen"][i]),
            "janssen": float(np.exp(-2 * mu * t["lateral_ratio"][i] * H / R)),
            "lateral_ratio": float(t["lateral_ratio"][i]),
            "sigma_mean_peak": float(t["sigma_v_mean"][i]),
            "D_top": float(r["profile"]["D"][-1]),
            "D_bottom": float(r["profile"]["D"][0]),
            "mid_load": float(r["mid"][0]),
            "D_top_mid": float(r["mid"][1]["D"][-1]),
            "D_bottom_mid": float(r["mid"][1]["D"][0]),
            "D_mean": float(t["mean_D"][i]) if "mean_D" in t else float("nan"),
            "iterations_per_step": float(np.mean(r["iterations"])),
            "max_iterations": int(np.max(r["iterations"])),
            "cuts": int(r["cuts"]),
            "unloading_failed_at": None if r["failed"] is None else float(r["failed"][0]),
            "statics": float(
                np.max(np.abs(t["F_platen"] - t["F_base"] - t["F_ring"])[1:] / t["F_platen"][1:])
            ),
        }
    ax[0].set_ylabel(r"$F_{base}/F_{platen}$ (-)")
    ax[0].set_title("(a) Load reaching the base (rigid platen, force control)")
    ax[1].set_xlabel("fractal dimension D (-)")
    ax[1].set_ylabel("height above the base z/H (-)")
    mid_mpa = runs["smooth"]["mid"][0] / 1e6
    ax[1].set_title(f"(b) D against depth at {mid_mpa:.0f} (dashed) and {PEAK / 1e6:.0f} MPa")
    ax[2].set_ylabel("void ratio e (-)")
    ax[2].set_title("(c) Apparent (platen, solid) and specimen-mean (dashed) curves")
    ax[2].legend(fontsize=7)
    ax[3].set_ylabel(r"lateral ratio $\sigma_{h,ring}/\bar\sigma_v$ (-)")
    ax[3].set_title("(d) Lateral ratio on the ring (loading)")
    for a in (ax[0], ax[2], ax[3]):
        a.set_xlabel(r"platen stress $\sigma_v$ (MPa)" if a is not ax[2] else r"$\sigma_v$ (MPa)")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=8)
    path = plots.save(fig, outdir / "wall_friction.png", dpi=dpi)
    return {"files": {"figure": path}, "summary": summary, "height": H, "radius": R}


if __name__ == "__main__":
    out = main(sys.argv[1] if len(sys.argv) > 1 else "wall_friction_out")
    for label, s in out["summary"].items():
        print(
            f"{label:9s} ring carries {100 * s['share_ring']:5.1f} % at {PEAK / 1e6:.0f} MPa; "
            f"F_base/F_platen {s['ratio_base']:.4f} (Janssen {s['janssen']:.4f}, K "
            f"{s['lateral_ratio']:.3f}); D top {s['D_top']:.3f} bottom {s['D_bottom']:.3f} "
            f"(at {s['mid_load'] / 1e6:.0f} MPa: {s['D_top_mid']:.3f}, {s['D_bottom_mid']:.3f}); "
            f"specimen-mean sigma_v {s['sigma_mean_peak'] / 1e6:.0f} MPa; "
            f"{s['iterations_per_step']:.2f} it/step (max {s['max_iterations']}), "
            f"{s['cuts']} cuts; statics {s['statics']:.1e}"
            + (
                ""
                if s["unloading_failed_at"] is None
                else f"; unloading stopped at {s['unloading_failed_at'] / 1e6:.3g} MPa"
            )
        )
    print(out["files"]["figure"])
