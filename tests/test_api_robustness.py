"""Bad input at the public Python API and at ``breakmat oedometer``: property tests (hypothesis).

Every malformed input must end in a ``ValueError`` (or the model's ``BreakageError`` /
``DriverError``) whose message names the field, never in a NaN result or an exception from deep
inside numpy; the FE command must exit with status 2, print one ``error:`` line naming the key and
leave no output folder behind. The CLI of the material point is covered by
``test_cli_robustness.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import breakmat as bm
from breakmat import driver
from breakmat.io.toml import toml_value
from breakmat.models.shen_liu_2019.errors import BreakageError

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,  # the same examples on every run: CI reproduces what a session saw
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

GOOD = dict(E=94.79e9, nu=0.09, G_f=77.91, c_s=3.0, r_max=0.85e-3, e0=0.8)
NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])
NONPOSITIVE = st.floats(max_value=0.0, allow_nan=False, allow_infinity=False)


@pytest.fixture(scope="module")
def material():
    return bm.ShenLiu2019(bm.Parameters(**GOOD))


@SETTINGS
@given(field=st.sampled_from(sorted(set(GOOD) - {"nu"})), value=NONFINITE | NONPOSITIVE)
def test_parameters_reject_nonfinite_and_nonpositive(field, value):
    with pytest.raises(ValueError, match=field):
        bm.Parameters(**{**GOOD, field: value})


@SETTINGS
@given(value=NONFINITE | st.floats(max_value=-1.0) | st.floats(min_value=0.5))
def test_parameters_reject_bad_poisson_ratio(value):
    with pytest.raises(ValueError, match="nu"):
        bm.Parameters(**{**GOOD, "nu": value})


@SETTINGS
@given(
    lam=st.one_of(NONFINITE, st.floats(max_value=0.0), st.floats(min_value=1.0)),
    D=st.floats(0.0, 3.0),
)
def test_gradation_functions_reject_bad_lam_min(lam, D):
    for fn in (bm.eta, lambda a, b: bm.specific_surface(a, b, 1e-3), bm.breakage_q):
        with pytest.raises(ValueError, match="lam_min"):
            fn(lam, D)


@SETTINGS
@given(
    D=st.one_of(NONFINITE, st.floats(max_value=-1e-12), st.floats(min_value=3.0 + 1e-12)),
    lam=st.floats(1e-6, 0.99),
)
def test_gradation_functions_reject_bad_D(lam, D):
    for fn in (bm.eta, bm.breakage_q):
        with pytest.raises(ValueError, match="D"):
            fn(lam, D)


@SETTINGS
@given(
    value=NONFINITE,
    where=st.tuples(st.integers(0, 2), st.integers(0, 3)),
)
def test_update_rejects_nonfinite_strain_and_names_the_point(material, value, where):
    state = material.initial_state((3,), 0.25, 1.0)
    strain = np.zeros((3, 4))
    strain[:, 1] = -1e-3
    strain[where] = value
    with pytest.raises(
        ValueError, match=rf"strain must be finite.*index \({where[0]}, {where[1]}\)"
    ):
        material.update(strain, state)


@SETTINGS
@given(
    ev=st.floats(0.8 / 1.8, 1e300),  # e0 = 0.8: eps_v >= e0/(1+e0) leaves no pore space
    n=st.integers(1, 4),
)
def test_update_beyond_zero_volume_is_a_breakage_error(material, ev, n):
    state = material.initial_state((n,), 0.25, 1.0)
    strain = np.zeros((n, 4))
    strain[-1, 1] = -ev  # the last point's volume would vanish or turn negative
    with pytest.raises(BreakageError, match="void ratio <= 0") as info:
        material.update(strain, state)
    assert np.asarray(info.value.indices).ravel().tolist() == [n - 1]  # only the bad point


@SETTINGS
@given(eps=st.lists(st.floats(0.0, 0.5), min_size=3, max_size=3))
def test_tension_gives_zero_stress_and_a_finite_tangent(material, eps):
    state = material.initial_state((), 0.25, 1.0)
    strain = np.array([eps[0], eps[1], eps[2], 0.0])
    stress, tangent, new = material.update(strain, state)
    # never tension: the cone q <= M p with M <= 1.5 (phi <= 36.87 deg, the default) keeps the
    # smallest normal stress >= p - (2/3) q >= 0, up to rounding
    assert np.all(stress[:3] <= 1e-12 * max(1.0, float(np.max(np.abs(stress)))))
    if sum(eps) > 1e-4:  # extension far beyond the seating strain (~1e-6): the packing separates
        np.testing.assert_array_equal(stress, 0.0)
    assert np.all(np.isfinite(stress)) and np.all(np.isfinite(tangent))
    assert new.lam_min == state.lam_min and new.D == state.D


def test_no_normal_stress_in_tension_at_a_small_extension(material):
    """Found by the property test above (a random CI example of 2026-12-16): with the secant Z
    law, which had no shear strength, sigma_tt = +4.5 Pa; the cone (THEORY 6) bounds it."""
    state = material.initial_state((), 0.25, 1.0)
    stress, _, _ = material.update(np.array([0.0, 0.0, 1e-5, 0.0]), state)
    assert np.all(stress[:3] <= 0.0)


@SETTINGS
@given(target=NONFINITE | NONPOSITIVE)
def test_driver_rejects_bad_targets(material, target):
    state = material.initial_state((), 0.25, 1.0)
    with pytest.raises(ValueError, match="sigma_v"):
        driver.oedometer(material, state, sigma_v=[target], n_steps=3)
    with pytest.raises(ValueError, match="p_max|p"):
        driver.isotropic(material, state, p_max=target, n_steps=3)


# --------------------------------------------------------------------- breakmat oedometer (FE)

FE_BAD = {
    ("geometry", "radius"): [0.0, -0.025, "wide", math.nan],
    ("geometry", "height"): [0.0, math.inf],
    ("mesh", "nr"): [0, -3, 2.5, "eight"],
    ("mesh", "distortion"): [-0.1, 0.9, math.nan],
    ("mesh", "intorder"): [0, "four"],
    ("boundary", "wall"): ["sticky", 1],
    ("material", "E"): [-1.0, 0.0, math.nan, math.inf],
    ("material", "nu"): [0.5, -1.5, math.nan],
    ("material", "G_f"): [0.0, -77.0],
    ("material", "yield_rule"): ["energetic", 2],
    ("gradation", "lam_min"): [0.0, 1.0, 1.5, math.nan],
    ("gradation", "D"): [-0.5, 3.5, math.inf],
    ("loading", "control"): ["stress"],
    ("loading", "targets"): [[-1e6], [math.nan], [], "690e6"],
    ("loading", "steps"): [[0, 20], [40], [-1, 2]],
    ("loading", "spacing"): ["logarithmic"],
    ("solver", "rtol"): [0.0, -1e-10, math.nan],
    ("solver", "max_iter"): [0, 2.5],
    ("output", "vtu"): ["yes"],
}


def fe_rejects(tmp_path_factory, capsys, text: str, key: str) -> str:
    """``breakmat oedometer`` on the config ``text``: exit 2, one error naming ``key``, no output."""
    from breakmat.app.cli import main

    tmp = tmp_path_factory.mktemp("fe")
    cfg = tmp / "c.toml"
    cfg.write_text(text)
    out = tmp / "out"
    assert main(["oedometer", str(cfg), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and key in err, err
    assert "Traceback" not in err
    assert not out.exists()
    return err


@SETTINGS
@given(data=st.data())
def test_fe_command_rejects_bad_config_values(tmp_path_factory, capsys, data):
    section, key = data.draw(st.sampled_from(sorted(FE_BAD)))
    value = data.draw(st.sampled_from(FE_BAD[(section, key)]))
    fe_rejects(tmp_path_factory, capsys, f"[{section}]\n{key} = {toml_value(value)}\n", key)


@SETTINGS
@given(
    section=st.sampled_from(["geometry", "mesh", "material", "loading", "solver"]),
    key=st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12),
)
def test_fe_command_rejects_unknown_keys(tmp_path_factory, capsys, section, key):
    from fem import config

    known = config.default_toml()
    assume(f"\n{key} =" not in known and f"\n{key} " not in known)
    fe_rejects(tmp_path_factory, capsys, f"[{section}]\n{key} = 1\n", key)
