"""Attributes of a result file: CF ``Conventions``, UDUNITS-2 unit strings, and long names
that say "standard deviation"; the CF rules a result file and a sweep index keep, by hand
and by the CF checker (``cfchecker``, with the UDUNITS-2 C library)."""

from __future__ import annotations

import re
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import h5netcdf
import numpy as np
import pytest
import xarray as xr

from vbipem.io import read_dataset, write_dataset
from vbipem.response.outputs import OUTPUTS, SD_VARIABLES
from vbipem.response.results import moment_units, unit_power, unit_product, variance_units
from vbipem.studies.sweep import sweep_points, write_index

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
    "bridge_lateral_relative_displacement": "m",
    "bridge_vertical_relative_displacement": "m",
    "pier_lateral_drift": "m",
    "pier_longitudinal_drift": "m",
    "pier_top_lateral_displacement": "m",
    "bridge_point_lateral_acceleration": "m s-2",
    "bridge_point_vertical_acceleration": "m s-2",
    "bridge_point_lateral_displacement": "m",
    "bridge_point_vertical_displacement": "m",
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
    from vbipem.solvers.drivers.pem import pem_driver

    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": ["motor"],
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.dt_s": 0.01,
            # start at rest: what is tested here does not depend on the run-in, whose
            # auto length (16 s) would be 13 times the window; tests/test_run_in.py tests it
            "analysis.run_in_s": 0.0,
            "analysis.workers": 1,  # one process: the suite runs one per core
        }
    )
    ds = pem_driver(case)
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
            if v not in ds:  # the deck points' outputs: only where the case has points
                assert OUTPUTS[v][0] == "point" and "point" not in ds.dims, v
                continue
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
        for name, (dim, unit, _) in OUTPUTS.items():
            if dim == "point" and "point" not in ds.dims:  # only with deck output points
                continue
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
    names = Counter(ds[v].attrs["long_name"] for v in SD_VARIABLES if v in ds)
    assert max(names.values()) == 1


# ---- CF rules (CF-1.8) for a result file and a sweep index ---------------------------------

#: CF §2.3: names start with a letter and hold letters, digits and underscores
CF_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


@pytest.fixture(scope="module")
def sweep_index(result, tmp_path_factory):
    """A sweep index over a numeric and a text key, from point files (each the result above:
    the index's layout does not depend on the values)."""
    ds, _ = result
    out = tmp_path_factory.mktemp("sweep")
    from vbipem.config import load_case

    points = sweep_points(
        load_case("paper"), ["train.speed_kmh=200,250", 'seismic.intensity="VI","VII"']
    )
    for p in points:
        write_dataset(ds.assign_attrs(sweep_overrides=str(p.overrides)), out / f"{p.stem}.nc")
    write_index(points, out)
    return out / "sweep.nc"


@pytest.fixture(scope="module")
def result_file(result, tmp_path_factory):
    ds, _ = result
    return write_dataset(ds, tmp_path_factory.mktemp("cf") / "r.nc")


def _raw(path: Path) -> dict[str, tuple[tuple[str, ...], np.dtype, dict[str, object]]]:
    """Every variable of a netCDF-4 file as stored: dimension names, type (object: a
    variable-length string), attributes."""
    with h5netcdf.File(path, "r") as f:
        return {
            name: (tuple(v.dimensions), np.dtype(v.dtype), dict(v.attrs))
            for name, v in f.variables.items()
        }


def _text(v: object) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def check_cf_rules(path: Path, names_are_cf: bool = True) -> None:
    """The CF rules, by hand: a ``Conventions`` attribute; no variable-length strings (CF
    §2.2), text as char arrays with a string-length dimension, read back by xarray as the
    same strings; every coordinate with ``long_name`` and, when numeric, ``units`` (§3.1,
    "1" for counts); every data variable with ``long_name`` and, when numeric, ``units``;
    a text coordinate named in the ``coordinates`` attribute of every data variable along
    its dimension (a char array has two dimensions: §5, an auxiliary coordinate);
    variable names of letters, digits and underscores (§2.3) where ``names_are_cf``."""
    ds = read_dataset(path)
    assert ds.attrs["Conventions"] == "CF-1.8"
    raw = _raw(path)
    text_coords = [str(c) for c in ds.coords if ds[c].dtype == object]
    for name in [*ds.coords, *ds.data_vars]:
        var = ds[name]
        dims, dtype, attrs = raw[str(name)]
        assert dtype.kind != "O", f"{name}: variable-length strings"
        assert var.attrs.get("long_name"), f"{name}: no long_name"
        if var.dtype == object:  # text: a char array, one byte per element
            assert dtype == np.dtype("S1") and len(dims) == var.ndim + 1, (name, dtype, dims)
            assert all(isinstance(x, str) for x in var.values.ravel()), name
            assert "units" not in var.attrs, name
        else:
            assert var.dtype.kind in "fiu", (name, var.dtype)
            assert "units" in var.attrs, f"{name}: no units"
        if name in ds.data_vars:
            named = _text(attrs.get("coordinates", "")).split()
            for c in text_coords:
                if c in var.dims:
                    assert c in named, f"{name}: coordinates attribute {named} lacks {c}"
        if names_are_cf:
            assert CF_NAME.fullmatch(str(name)), name
    for d in ds.dims:  # every dimension has its coordinate
        assert d in ds.coords, d


def test_result_file_keeps_the_cf_rules(result, result_file):
    check_cf_rules(result_file)
    ds, _ = result
    stored = read_dataset(result_file)
    assert (
        list(stored["source"].values)
        == list(ds["source"].values)
        == [
            "track_alignment",
            "track_vertical",
            "track_cross_level",
            "seismic",
        ]
    )
    assert stored["span"].attrs == {"units": "1", "long_name": "span number"}
    # label selection works on the stored labels, and a file read back writes again
    np.testing.assert_array_equal(
        stored["wheel_lateral_force_variance"].sel(source="seismic").values,
        ds["wheel_lateral_force_variance"].sel(source="seismic").values,
    )
    again = write_dataset(stored, result_file.with_name("again.nc"))
    check_cf_rules(again)
    # the caller's Dataset is not changed by writing it
    assert "coordinates" not in ds["wheel_lateral_force_variance"].attrs


def test_sweep_index_keeps_the_cf_rules(sweep_index):
    # the index names its variables by the case keys varied (``train.speed_kmh``): CF §2.3
    # recommends letters, digits and underscores, a warning, not an error, of the checker
    check_cf_rules(sweep_index, names_are_cf=False)
    idx = read_dataset(sweep_index)
    assert idx["train.speed_kmh"].attrs["units"] == "km/h"
    assert sorted(set(idx["seismic.intensity"].values)) == ["VI", "VII"]
    assert idx["point"].attrs["units"] == "1"


def test_cf_rules_catch_what_the_checker_reports(tmp_path):
    """The rules above fail on the layout the checker rejects: a variable-length string
    coordinate, index coordinates without units, no long_name."""
    bad = xr.Dataset(
        {"x": (("source", "span"), np.ones((2, 2)), {"units": "m", "long_name": "x"})},
        coords={"source": ["a", "b"], "span": ("span", [1, 2], {"long_name": "span"})},
        attrs={"Conventions": "CF-1.8"},
    )
    path = tmp_path / "bad.nc"
    bad.to_netcdf(path, engine="h5netcdf")  # xarray's default: variable-length strings
    with pytest.raises(AssertionError, match=r"variable-length|no long_name|no units"):
        check_cf_rules(path)
    bad["source"].attrs["long_name"] = "source"
    with pytest.raises(AssertionError, match="no units"):
        check_cf_rules(write_dataset(bad, tmp_path / "bad2.nc"))


def _cf_checker():
    try:
        from cfchecker import cfchecks
    except ImportError as exc:
        pytest.skip(f"cfchecker is not installed: {exc}")
    except OSError as exc:  # FileNotFoundError: cfunits finds no UDUNITS-2 C library
        pytest.skip(f"cfchecker needs the UDUNITS-2 library (Debian: libudunits2-0): {exc}")
    return cfchecks


def _cf_messages(path: Path, tmp_path: Path) -> dict[str, list[str]]:
    """The checker's ERROR/WARN/FATAL messages, by category, for ``path``. The standard-name,
    area-type and region tables are given as empty local tables (the checker would fetch
    them from cfconventions.org): the files use no standard names, area types or regions,
    which the checks assert."""
    cfchecks = _cf_checker()
    table = tmp_path / "empty_table.xml"
    table.write_text(
        '<?xml version="1.0"?>\n<table><version_number>0</version_number>'
        "<last_modified>none</last_modified><date>none</date></table>\n"
    )
    for _, _, attrs in _raw(path).values():
        assert not {"standard_name", "cell_methods", "region"} & set(attrs)
    checker = cfchecks.CFChecker(
        cfStandardNamesXML=str(table),
        cfAreaTypesXML=str(table),
        cfRegionNamesXML=str(table),
        version=cfchecks.CFVersion("CF-1.8"),
        silent=True,
    )
    checker.checker(str(path))
    found: dict[str, list[str]] = {"FATAL": [], "ERROR": [], "WARN": []}
    for results in checker.all_results.values():
        parts = [("global", results["global"])]
        parts += list(results["variables"].items())
        for where, msgs in parts:
            for cat in found:
                found[cat] += [f"{where}: {m}" for m in msgs.get(cat, [])]
    return found


def test_result_file_passes_the_cf_checker(result_file, tmp_path):
    found = _cf_messages(result_file, tmp_path)
    assert found == {"FATAL": [], "ERROR": [], "WARN": []}


def test_sweep_index_passes_the_cf_checker(sweep_index, tmp_path):
    found = _cf_messages(sweep_index, tmp_path)
    assert found["FATAL"] == found["ERROR"] == []
    # only the names of the varied keys (see test_sweep_index_keeps_the_cf_rules)
    assert sorted(found["WARN"]) == [
        f"{key}: (2.3): Variable names should begin with a letter and be composed of "
        "letters, digits and underscores"
        for key in ("seismic.intensity", "train.speed_kmh")
    ]
