"""``breakmat point [config.toml] [--out DIR]``: a material-point path (CSV, PNGs, JSON
summary), optionally compared with measurements (:mod:`breakmat.app.cli` hooks it in)."""

from __future__ import annotations

import argparse
import json
import sys
import time

from ..io.atomic import atomic_write_text
from .cli_common import RunFailed, _json_ready, _outdir, _parser, _schema


def _point_parser() -> argparse.ArgumentParser:
    ap = _parser(
        "breakmat point",
        "Material-point path of the Shen & Liu (2019) model from a TOML config: oedometer\n"
        "(zero lateral strain, sigma_v [Pa] control), k0 (sigma_h = K0 sigma_v), isotropic\n"
        "(p [Pa] control), mixed (strain [-] / stress [Pa] per component), or the shear paths\n"
        "triaxial (drained, cell pressure sigma_c [Pa]), undrained (constant volume) and\n"
        "constant_p (mean stress p [Pa]) with strain targets [-] after an isotropic\n"
        "compression. Without a config:\n"
        "the calibrated slag in the oedometer to sigma_v = 690 MPa, unloaded to 1 MPa and\n"
        "reloaded to 690 MPa.\n\n"
        "Outputs in DIR (stem = output.basename): <stem>.csv (driver table, SI units, header\n"
        "'name [unit]'), <stem>_compression.png (e against log stress), <stem>_gradation_state.png\n"
        "(D and Lam against stress), <stem>_gradation.png (gradation curves at output.gradation_at),\n"
        "<stem>_energy.png (work_H, work, stored, released, dissipated_shear, surface [J/m^3]);\n"
        "for the shear paths <stem>_shear.png (q and eps_v against eps_a, the p-q path with\n"
        "q = M p, D against eps_a) and <stem>_energy.png instead; <stem>_summary.json and\n"
        "<stem>_config.toml (the merged config).",
        "config schema (SI units):\n"
        + _schema("Point-run schema (:func:`load_point`)::", "Sieve and measurement CSV"),
    )
    ap.add_argument("config", nargs="?", help="TOML file (keys override the embedded default)")
    ap.add_argument(
        "--out", default="point_out", metavar="DIR", help="output folder (default: %(default)s)"
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "--print-default-config", action="store_true", help="print the embedded TOML and exit"
    )
    return ap


def _point(argv) -> int:
    from ..io import pointconfig as pc

    args = _point_parser().parse_args(argv)
    if args.print_default_config:
        sys.stdout.write(pc.default_point_toml())
        return 0
    out = _outdir(args.out)
    t0 = time.perf_counter()
    cfg = pc.load_point(args.config)
    table = _run_point(cfg, progress=not args.no_progress)
    from ..io.stamp import stamp
    from ..io.toml import to_toml
    from . import plots, point
    from .provenance import provenance_json

    comparison = point.compare(cfg, table)
    levels = point.gradation_levels(cfg, table)
    figs = _point_figures(cfg, table, levels, comparison)
    stem = cfg.basename
    files = {"csv": out / f"{stem}.csv"}
    files.update({k: out / f"{stem}_{k}.png" for k in figs})
    files["summary"] = out / f"{stem}_summary.json"
    files["config"] = out / f"{stem}_config.toml"
    files["provenance"] = out / f"{stem}_provenance.json"
    summary = _point_summary(cfg, table, levels, comparison, files)
    out.mkdir(parents=True, exist_ok=True)
    command_line = ["breakmat", "point", *argv]
    table.to_csv(files["csv"], comments=[stamp(command_line)])
    for k, fig in figs.items():
        plots.save(fig, files[k], dpi=cfg.dpi)
    summary["seconds"] = time.perf_counter() - t0
    atomic_write_text(files["summary"], json.dumps(_json_ready(summary), indent=2) + "\n")
    config_toml = to_toml(cfg.raw)
    atomic_write_text(files["config"], "# merged config of this run\n" + config_toml)
    atomic_write_text(
        files["provenance"], provenance_json("breakmat point", config_toml, command_line)
    )
    print("\n".join(_point_report(cfg, table, summary, comparison, files)))
    return 0


def _run_point(cfg, progress: bool):
    """The stitched driver table of a point config, one path segment at a time under a
    progress bar; RunFailed if the driver gives up or the void ratio reaches 0."""
    import numpy as np
    from tqdm import tqdm

    from ..contract import MaterialError
    from ..driver import DriverError
    from . import point

    def bar(segs):
        return tqdm(
            segs,
            desc=f"{cfg.kind} ({cfg.n_steps} steps per segment)",
            unit="segment",
            file=sys.stderr,
            disable=None if progress else True,
        )

    try:
        table = point.run(cfg, bar)
    except point.SegmentFailed as failed:
        exc, k = failed.cause, failed.index
        if isinstance(exc, (DriverError, MaterialError)):
            raise RunFailed(f"the run failed in path segment {k}: {exc}; nothing written") from exc
        raise ValueError(
            f"the run failed in path segment {k} for [material] {cfg.material} and "
            f"[{cfg.spec.initial_section or 'material'}] {cfg.fields}: {exc}"
        ) from exc
    bad = np.flatnonzero(table["e"] <= 0) if "e" in table else np.zeros(0, int)
    if bad.size:
        k = int(bad[0])
        raise RunFailed(
            f"the void ratio reached e = {table['e'][k]:.4g} <= 0 at row {k} "
            f"({cfg.stress_name} = {table[cfg.stress_name][k]:.4g} Pa): the packing is too "
            "compressible for this path (check material.E, material.c_s, material.e0); "
            "nothing written"
        )
    return table


def shear_title(cfg) -> str:
    """The title of a shear run's figure."""
    return {
        "triaxial": f"drained triaxial compression, sigma_c = {cfg.pressure / 1e6:.4g} MPa",
        "undrained": f"undrained (constant volume) shear from p = {cfg.pressure / 1e6:.4g} MPa",
        "constant_p": f"shear at constant p = {cfg.pressure / 1e6:.4g} MPa",
    }[cfg.kind]


def shear_figures(table, M, title: str, curve) -> dict:
    """The figures of a shear run (``shear``: q, eps_v, the p-q path with the cone q = M p
    when ``M`` is not None, and the gradation field of ``curve``; ``energy`` against eps_a),
    by the file-name suffix they are saved under."""
    from . import plots, point

    start = point.shear_start(table)
    field = plots.shear_field(table, curve)
    return {
        "shear": plots.shear_figure(table, M, title, start, field=field),
        "energy": plots.energy_figure(table, "eps_a"),
    }


def _point_figures(cfg, table, levels, comparison) -> dict:
    """The figures of a point run, by the file-name suffix they are saved under."""
    from . import plots, point

    s = cfg.stress_name
    curve = cfg.spec.gradation
    if cfg.shear:
        M = cfg.spec.shear_strength(cfg.material)
        return shear_figures(table, M, shear_title(cfg), curve)
    figs = {
        "compression": plots.compression_figure(
            table, s, cfg.measured_curve, comparison.get("rms_e")
        ),
    }
    if curve is not None:
        figs["gradation_state"] = plots.gradation_state_figure(table, s, curve)
        figs["gradation"] = plots.gradation_figure(
            table,
            s,
            curve,
            cfg.material,
            levels,
            point.gradation_at(cfg, table, levels),
            measured=cfg.measured_gradations,
            predicted=point.gradation_at(cfg, table, [g.value for g in cfg.measured_gradations]),
            rms=comparison.get("rms_passing_percent"),
        )
    figs["energy"] = plots.energy_figure(table, s)
    return figs


#: The columns of a point run's ``final`` summary (those the table has).
FINAL_COLUMNS = ("sigma_v", "p", "e", "lam_min", "D")


def _point_summary(cfg, table, levels, comparison, files) -> dict:
    """The JSON summary of a point run (without its run time)."""
    from . import point

    s = cfg.stress_name
    names = ()
    if cfg.spec.gradation is not None:
        names = (*cfg.spec.gradation.fields, *(("e",) if "e" in table else ()))
    logs = () if cfg.spec.gradation is None else cfg.spec.gradation.log_fields
    at = point.state_at(table, s, levels, names, logs)
    return {
        "kind": cfg.kind,
        "rows": table.n_rows,
        "final": {k: float(table[k][-1]) for k in FINAL_COLUMNS if k in table},
        "peak": {s: float(table[s].max())},
        "gradation_at": [
            {s: float(v), **{k: float(at[k][i]) for k in names}} for i, v in enumerate(levels)
        ],
        "energy_J_per_m3": {k: float(table[k][-1]) for k in (*table.cumulative, "stored")},
        "comparison": comparison,
        "files": {k: v.name for k, v in files.items()},
    }


def _point_report(cfg, table, summary, comparison, files) -> list[str]:
    """The lines printed after a point run."""
    f = summary["final"]
    final = ", ".join(
        f"{k} = {v / 1e6:.4g} MPa" if k in ("sigma_v", "p") else f"{k} = {_short(k, v)}"
        for k, v in f.items()
    )
    lines = [f"{cfg.kind} path, {table.n_rows} rows, {summary['seconds']:.1f} s", f"final: {final}"]
    if "rms_e" in comparison:
        lines.append(
            f"measured compression curve: RMS error of e = {comparison['rms_e']:.4g} "
            f"({comparison['e_points']} points)"
        )
    for g, r in zip(
        cfg.measured_gradations, comparison.get("rms_passing_percent", ()), strict=True
    ):
        lines.append(
            f"measured gradation at {g.stress} = {g.value / 1e6:.4g} MPa: RMS error of passing "
            f"= {r:.4g} %"
        )
    lines.append("wrote " + ", ".join(str(p) for p in files.values()))
    return lines


def _short(name: str, value: float) -> str:
    """A final value as the point report prints it (e and D to 4 decimals)."""
    return f"{value:.4f}" if name in ("e", "D") else f"{value:.4g}"
