"""Regions of their own materials (``[[region]]``, :mod:`fem.regions`).

- one region over the whole mesh, or two of the same material, is the plain material bit for
  bit (the update of a region's points is its material's own arithmetic);
- a crushable layer on a linear-elastic base in a smooth ring: each layer is a homogeneous
  oedometric point, so the settlement is the sum of the layers' strains times their heights:
  the slag's from breakmat's point driver at the same platen stresses, the base's
  (sigma - sigma_0)/M with M the constrained modulus;
- regions by the physical surfaces of a gmsh mesh select what regions by height do on the
  same nodes; two processes and a resumed run give the serial, uninterrupted run bit for bit;
- every bad region is refused by name.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fem_helpers import fe_config, interrupt_after

from breakmat import driver, registry
from breakmat.contract import MaterialError
from fem import config, footing
from fem.oedometer import build
from fem.regions import RegionMaterial
from fem.run import run
from fem.update_pool import UpdatePool

MESHES = Path(__file__).resolve().parents[2] / "examples" / "meshes"
H = 0.02
NU_BASE = 0.4 / 1.4  # K0 = nu/(1-nu) = 0.4, the slag's k0: both seat at the same stresses
BASE = {"model": "linear_elastic", "E": 2e9, "nu": NU_BASE, "p0": 1e3}
LOAD = {"targets": [120e6, 10e6], "steps": [6, 2]}


def _table(cfg, out=None, **kw):
    return run(cfg, out, progress=False, **kw).table


def _equal_tables(a, b):
    assert list(a) == list(b)
    for k in a:
        np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)


def test_one_region_or_two_of_one_material_is_the_plain_material_bit_for_bit():
    plain = fe_config(mesh=(4, 3), loading=LOAD)
    one = {**plain, "region": [{"z_top": H}]}
    two = {**plain, "region": [{"z_top": H / 2, "name": "lower"}, {"z_top": H, "name": "upper"}]}
    ref = _table(plain)
    assert ref["mean_D"][-1] > 1.3  # into breakage
    _equal_tables(ref, _table(one))
    _equal_tables(ref, _table(two))


def test_a_crushable_layer_on_a_linear_base_is_two_material_points():
    cfg = fe_config(
        mesh=(2, 4),
        loading={"control": "pressure", **LOAD},
        region=[{"z_top": H / 2, "name": "base", "material": BASE}, {"z_top": H, "name": "slag"}],
    )
    t = _table(cfg)
    sv = np.asarray(t["sigma_v_platen"])
    # the slag: the point driver at the same platen stresses, from the same seated state
    spec = registry.get("shen_liu_2019")
    top = config.load(cfg).regions[1]
    mat = spec.build(top.material, layout="axisymmetric")
    point = spec.initial_state(mat, top.material, (), top.fields, seating="k0")
    tab, _ = driver.oedometer(mat, point, sigma_v=list(sv[1:]), n_steps=1, spacing="linear")
    eps_slag = np.asarray(tab["eps_v"])  # no lateral strain: the axial strain
    # the base: linear, from its seating stress sigma_0 = 3 p0 / (1 + 2 K0)
    E, nu = BASE["E"], BASE["nu"]
    M = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    eps_base = (sv - sv[0]) / M
    want = 0.5 * H * (eps_slag + eps_base)
    np.testing.assert_allclose(t["settlement"], want, rtol=1e-9, atol=1e-16)
    assert sv[0] == pytest.approx(3e3 / 1.8, rel=1e-12)
    # D is the slag's, NaN in the base, and its mean is over the slag alone
    assert t["mean_D"][-1] == pytest.approx(float(tab["D"][-1]), rel=1e-9)
    assert t["mean_D"][-1] > 1.3


def test_regions_by_group_are_regions_by_height_on_the_same_nodes():
    regions = [{"name": "lower", "material": BASE}, {"name": "upper"}]
    by_group = fe_config(
        mesh={"file": str(MESHES / "ring_layered.msh")},
        loading=LOAD,
        region=[{**r, "group": r["name"]} for r in regions],
    )
    by_height = fe_config(
        mesh=(8, 6),
        loading=LOAD,
        region=[{**r, "z_top": z} for r, z in zip(regions, (H / 2, H), strict=True)],
    )
    a, b = _table(by_group), _table(by_height)
    for k in ("settlement", "sigma_v_platen", "mean_D", "mean_e"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-9, err_msg=k)


def _two_layer_config(**tables):
    return fe_config(
        mesh=(4, 4),
        loading=tables.pop("loading", LOAD),
        region=[{"z_top": H / 2, "name": "base", "material": BASE}, {"z_top": H, "name": "slag"}],
        **tables,
    )


def test_regions_on_two_processes_are_the_serial_run_bit_for_bit():
    runs = []
    for processes in (1, 2):
        oed = build(config.load(_two_layer_config(solver={"processes": processes})))
        oed.solver.points = UpdatePool(oed.solver.material, processes, min_points=1)
        c = oed.initial()
        for t in (20e6, 60e6, 120e6):
            c, _ = oed.advance(c, t)
        runs.append(c)
        oed.solver.close()
    a, b = runs
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.state.packed, b.state.packed)


def test_a_resumed_run_with_regions_is_the_uninterrupted_run(tmp_path):
    cfg = _two_layer_config()
    ref = _table(cfg, tmp_path / "ref")
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(cfg, out, progress=False, checkpoint=True, on_step=interrupt_after(3))
    _equal_tables(ref, run(cfg, out, progress=False, resume=True).table)


def test_a_footing_on_a_crushable_layer_over_a_stiff_base_balances():
    base = {"model": "linear_elastic", "E": 20e9, "nu": NU_BASE, "p0": 1e6}
    cfg = footing.load(
        fe_config(
            "footing",
            mesh={"nr_footing": 4, "nr": 6, "nz": 8},
            loading={"targets": [0.004], "steps": [4]},
            material={"p0": 1e6},
            region=[{"z_top": 0.5, "name": "base", "material": base}, {"z_top": 1.0}],
        )
    )
    t = run(cfg, None, progress=False).table
    F = np.asarray(t["F_footing"]) + np.asarray(t["F_surcharge"])
    np.testing.assert_allclose(F, t["F_base"], rtol=1e-8)
    assert t["mean_D"][-1] > t["mean_D"][0]


class _Failing:
    """A linear material failing wherever the axial strain passes 1e-3."""

    def __init__(self):
        self.lin = registry.get("linear_elastic").build({"E": 1e9, "nu": 0.2})
        self.layout, self.k0 = self.lin.layout, self.lin.k0
        self.output_units, self.energy_terms = {"p": "Pa"}, ()

    def update(self, strain, state):
        bad = np.flatnonzero(-strain[..., 1] > 1e-3)
        if bad.size:
            raise MaterialError("too far", bad[:, None])
        return self.lin.update(strain, state)


def test_a_region_s_failed_points_are_named_in_the_whole_array():
    lin = registry.get("linear_elastic").build({"E": 1e9, "nu": 0.2})
    mat = RegionMaterial([lin, _Failing()], ["a", "b"])
    region = np.array([[0, 1], [1, 0], [1, 1]])
    state = mat.compose(region, [lin.initial_state((2,)), lin.initial_state((4,))])
    strain = np.zeros((3, 2, 4))
    strain[1, 0, 1] = strain[2, 1, 1] = -2e-3  # region b's 2nd and 4th points
    strain[0, 0, 1] = -5e-3  # region a's: fine
    with pytest.raises(MaterialError, match=r"too far \(region 'b'\)") as exc:
        mat.update(strain, state)
    np.testing.assert_array_equal(exc.value.indices, [[1, 0], [2, 1]])


def test_fields_of_two_units_are_refused():
    class Other(_Failing):
        def __init__(self):
            super().__init__()
            self.output_units = {"p": "kPa"}

    lin = registry.get("linear_elastic").build({"E": 1e9, "nu": 0.2})
    with pytest.raises(ValueError, match=r"output field 'p' is in 'Pa' in region 'a' and in 'kPa'"):
        RegionMaterial([lin, Other()], ["a", "b"])


@pytest.mark.parametrize(
    "region, match",
    [
        ([{"z_top": H, "group": "soil"}], r"region\[0\] needs group .* or z_top, one"),
        ([{}], r"region\[0\] needs group"),
        ([{"group": "soil"}], r"region\[0\]\.group = 'soil' names a physical surface .* z_top"),
        ([{"z_top": 0.01}], r"region\[0\]\.z_top must reach the mesh's height 0\.02"),
        ([{"z_top": 0.01}, {"z_top": 0.005}], r"region\[1\]\.z_top must exceed"),
        ([{"z_top": 0.01, "name": "a"}, {"z_top": H, "name": "a"}], r"names \['a'\] more than"),
        ([{"z_top": H, "colour": 1}], r"unknown config key region\[0\]\.colour"),
        ([{"z_top": H, "material": {"model": "linear_elastic"}}], r"region\[0\]\.material\.E"),
        ([{"z_top": H, "gradation": {"D": 9.0}}], r"region\[0\]\.gradation\.D"),
        ([{"z_top": H, "name": "a b"}], r"region\[0\]\.name must be a word"),
        ({"z_top": H}, r"\[\[region\]\] must be a list of tables"),
    ],
)
def test_bad_regions_are_refused_by_name(region, match):
    with pytest.raises(ValueError, match=match):
        config.load({"region": region})


def test_regions_and_layers_are_refused_together():
    layers = [{"z_top": H, "lam_min": 0.2, "D": 1.0}]
    with pytest.raises(ValueError, match="either by layers or by \\[\\[region\\]\\]"):
        config.load({"gradation": {"layers": layers}, "region": [{"z_top": H}]})


def test_a_region_of_no_element_or_an_unknown_group_is_refused():
    cfg = config.load(fe_config(mesh=(2, 2), region=[{"z_top": 0.001}, {"z_top": H}]))
    with pytest.raises(ValueError, match=r"region 'region_0' \(z_top 0\.001 m\) has no element"):
        build(cfg)
    msh = {"file": str(MESHES / "ring_layered.msh")}
    cfg = config.load(fe_config(mesh=msh, region=[{"group": "lower"}, {"group": "sand"}]))
    with pytest.raises(ValueError, match=r"'sand'"):
        build(cfg)
    cfg = config.load(fe_config(mesh=msh, region=[{"group": "lower"}]))
    with pytest.raises(ValueError, match=r"24 of 48 elements lie in none of the regions"):
        build(cfg)


def test_a_seated_state_out_of_equilibrium_is_refused():
    """A linear base of K0 = 0.25 under the slag (K0 = 0.4), both at p0 = 1 kPa: the seated
    vertical stresses differ (2000 Pa and 1667 Pa) across the horizontal interface."""
    base = {**BASE, "nu": 0.2}
    cfg = config.load(
        fe_config(mesh=(2, 2), region=[{"z_top": H / 2, "material": base}, {"z_top": H}])
    )
    with pytest.raises(ValueError, match=r"not in equilibrium.*-sigma_zz from 1666\.67 to 2000 Pa"):
        build(cfg).initial()


def test_the_record_of_a_run_with_regions_reads_back(tmp_path):
    cfg = _two_layer_config(loading={"targets": [1e6], "steps": [1]})
    run(cfg, tmp_path, progress=False)
    again = config.load(tmp_path / "oedometer.toml")
    assert again.regions == config.load(cfg).regions
