"""Attributes of a result file: CF ``Conventions``, UDUNITS-2 unit strings, and long names
that say "standard deviation"."""

from __future__ import annotations

import re
import shutil
import subprocess
from collections import Counter

import pytest
import xarray as xr

from vbipem.io import read_dataset, write_dataset
from vbipem.response.outputs import OUTPUTS, SD_VARIABLES
from vbipem.solvers.results import moment_units, unit_power, unit_product, variance_units

#: by hand: unit → (variance, λ1, λ2) units
EXPECTED = {
    "m s-2": ("m2 s-4", "m2 s-4 rad s-1", "m2 s-4 rad2 s-2"),
    "m": ("m2", "m2 rad s-1", "m2 rad2 s-2"),
    "N": ("N2", "N2 rad s-1", "N2 rad2 s-2"),
    "1": ("1", "rad s-1", "rad2 s-2"),
}

#: docs/result-files.md, "Layout"
SD_UNITS = {
    "bridge_lateral_acceleration": "m s-2",
    "bridge_vertical_acceleration": "m s-2",
    "bridge_lateral_displacement": "m",
    "bridge_vertical_displacement": "m",
    "car_lateral_acceleration": "m s-2",
    "car_vertical_acceleration": "m s-2",
    "wheel_lateral_force": "N",
    "wheel_vertical_force": "N",
    "offload_factor": "1",
}

#: dimensions (exponents of M, L, T, angle) of the symbols in use, for the checks below
DIMS = {"m": (0, 1, 0, 0), "s": (0, 0, 1, 0), "N": (1, 1, -2, 0), "rad": (0, 0, 0, 1)}

#: a UDUNITS-2 product of symbols with integer exponents ("1" alone: dimensionless)
UDUNITS_PRODUCT = re.compile(r"1|[A-Za-z]+(-?[1-9][0-9]*)?( [A-Za-z]+(-?[1-9][0-9]*)?)*")


def dims(unit: str) -> tuple[int, ...]:
    assert UDUNITS_PRODUCT.fullmatch(unit), unit
    total = [0, 0, 0, 0]
    for tok in unit.split():
        if tok == "1":
            continue
        m = re.fullmatch(r"([A-Za-z]+)(-?\d+)?", tok)
        assert m is not None
        for i, d in enumerate(DIMS[m.group(1)]):
            total[i] += d * int(m.group(2) or 1)
    return tuple(total)


def test_every_output_unit_has_expected_strings():
    """A new output unit must get its row in EXPECTED (by hand)."""
    assert {u for _, u, _ in OUTPUTS.values()} | {"1"} <= set(EXPECTED)


@pytest.mark.parametrize("unit", sorted(EXPECTED))
def test_variance_and_moment_units_by_hand(unit):
    var, lam1, lam2 = EXPECTED[unit]
    assert variance_units(unit) == unit_power(unit, 2) == var
    assert moment_units(unit, 1) == lam1
    assert moment_units(unit, 2) == lam2
    # and they mean what they say: squared, times (rad/s)^k
    d = dims(unit)
    assert dims(var) == tuple(2 * x for x in d)
    for k, lam in ((1, lam1), (2, lam2)):
        assert dims(lam) == (2 * d[0], 2 * d[1], 2 * d[2] - k, 2 * d[3] + k)


def test_unit_power_merges_and_rejects():
    assert unit_power("m s-2", 3) == "m3 s-6"
    assert unit_power("m s-1 s-1", 1) == "m s-2"
    assert unit_power("m^2 s**-1", 2) == "m4 s-2"
    assert unit_power("m s-2", 0) == "1"
    assert unit_power("s-1", -1) == "s"
    assert unit_product("1", "m2 s-4", "1") == "m2 s-4"
    assert unit_product("1") == "1"
    for bad in ("(m s-2)2", "kg1/2 m", "m/s", "2 m"):
        with pytest.raises(ValueError, match="not a symbol"):
            unit_power(bad, 2)


@pytest.fixture(scope="module")
def result(paper_case, tmp_path_factory):
    from vbipem.solvers.pem import run_pem

    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": ["motor"],
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.dt_s": 0.01,
        }
    )
    ds = run_pem(case)
    path = write_dataset(ds, tmp_path_factory.mktemp("schema") / "r.nc")
    return ds, read_dataset(path)


def test_conventions_attribute(result):
    for ds in result:
        assert ds.attrs["Conventions"] == "CF-1.8"
        assert "conventions" not in ds.attrs
        assert ds.attrs["coordinate_system"] == "SI units; x along track, y lateral (left), z up"


def test_sd_variables_say_standard_deviation(result):
    for ds in result:
        for v in SD_VARIABLES:
            a = ds[v].attrs
            assert a["units"] == SD_UNITS[v]
            assert a["statistic"] == "standard deviation"
            assert a["long_name"].startswith("standard deviation of ")
            # xarray's automatic axis label says it once
            label = " ".join(xr.plot.utils.label_from_attrs(ds[v]).split())
            assert label.count("standard deviation") == 1 and f"[{SD_UNITS[v]}]" in label
        assert ds["bridge_lateral_acceleration"].attrs["long_name"] == (
            "standard deviation of bridge lateral acceleration at span midpoint"
        )


def test_variance_and_moment_variables_units(result):
    for ds in result:
        for name, (_, unit, _) in OUTPUTS.items():
            var, lam1, lam2 = EXPECTED[unit]
            assert ds[f"{name}_variance"].attrs["units"] == var
            assert ds[f"{name}_lambda1"].attrs["units"] == lam1
            assert ds[f"{name}_lambda2"].attrs["units"] == lam2


def _units(ds: xr.Dataset) -> set[str]:
    return {
        str(ds[n].attrs["units"]) for n in [*ds.data_vars, *ds.coords] if "units" in ds[n].attrs
    }


def test_every_unit_is_a_product_of_symbols(result):
    ds, _ = result
    for u in _units(ds):
        assert UDUNITS_PRODUCT.fullmatch(u), u


@pytest.mark.skipif(shutil.which("udunits2") is None, reason="the udunits2 program is absent")
def test_every_unit_parses_with_udunits2(result):
    """Checked by the UDUNITS-2 library itself (Debian: udunits-bin), and the variance and
    moment units are exactly (unit)2 and (unit)2 (rad/s)k."""

    def udunits(have: str, want: str = "") -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            ["udunits2", "-H", have, "-W", want], capture_output=True, text=True, input=""
        )

    ds, _ = result
    for u in _units(ds):
        r = udunits(u)
        assert r.returncode == 0 and "recognize" not in r.stderr, (u, r.stderr)
    for unit, (var, lam1, lam2) in EXPECTED.items():
        for new, old in (
            (var, f"({unit})2"),
            (lam1, f"({unit})2 (rad/s)"),
            (lam2, f"({unit})2 (rad/s)2"),
        ):
            r = udunits(new, old)
            assert re.search(r"\b1 .* = 1 \(", r.stdout), (new, old, r.stdout, r.stderr)


def test_long_names_are_distinct(result):
    ds, _ = result
    names = Counter(ds[v].attrs["long_name"] for v in SD_VARIABLES)
    assert max(names.values()) == 1
