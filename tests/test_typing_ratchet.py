"""The typing ratchet: the packages checked by mypy's strict options stay checked, and the
``Any`` in the packages that are only ever allowed fewer does not grow.

pyproject.toml's ``[[tool.mypy.overrides]]`` holds the strict options for the packages in
:data:`STRICT` (``mypy`` in the lint step checks them); :data:`MAX_ANY` is the count of
``Any`` (names and ``typing.Any`` attributes in the code and its annotations) per package,
lowered as the contracts are typed. Raising a number needs a reason in review.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "vbipem"

#: packages under mypy's strict options
STRICT = ("vbipem.solvers.*", "vbipem.coupling.*")
#: at most this many ``Any`` per package
#: solvers: 209 in the stepping and the drivers, 38 in the Dask column runner (cluster.py),
#: whose client, futures and shipped system come from the untyped distributed package and
#: whose blocks mirror accumulate_split's
MAX_ANY = {"solvers": 247, "coupling": 2}
#: the strict options of mypy's ``--strict`` that an override can set
STRICT_OPTIONS = (
    "disallow_untyped_defs",
    "disallow_incomplete_defs",
    "disallow_untyped_calls",
    "disallow_untyped_decorators",
    "disallow_any_generics",
    "disallow_subclassing_any",
    "warn_return_any",
    "no_implicit_reexport",
    "strict_equality",
    "extra_checks",
)


def _any_count(package: str) -> int:
    n = 0
    for path in sorted((PACKAGE / package).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Name) and node.id == "Any") or (
                isinstance(node, ast.Attribute) and node.attr == "Any"
            ):
                n += 1
    return n


def test_the_strict_packages_keep_every_strict_option() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    overrides = config["tool"]["mypy"].get("overrides", [])
    for module in STRICT:
        found = [o for o in overrides if module in o.get("module", [])]
        assert found, f"no strict mypy override for {module}"
        missing = [k for k in STRICT_OPTIONS if not all(o.get(k) is True for o in found)]
        assert not missing, f"{module}: strict options off: {missing}"


@pytest.mark.parametrize("package", sorted(MAX_ANY))
def test_any_does_not_grow(package: str) -> None:
    n = _any_count(package)
    assert n <= MAX_ANY[package], (
        f"vbipem.{package} uses Any {n} times, more than the ratchet's {MAX_ANY[package]}: "
        "type the new code (or, with a reason, raise MAX_ANY)"
    )
