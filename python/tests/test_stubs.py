"""The type stubs (`phrit/_phrit.pyi`) match the extension module (mypy's stubtest)."""

import subprocess
import sys

import pytest

pytest.importorskip("mypy.stubtest", reason="needs mypy (pip install mypy)")


def test_stubs_match_the_module():
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "phrit._phrit", "--ignore-missing-stub"],
        capture_output=True, text=True,
    )
    # `disjoint_base` (PEP 800) is newer than the typing this package supports (Python 3.9).
    errors = [l for l in r.stdout.splitlines() if l.startswith("error:") and "disjoint base" not in l]
    assert not errors, r.stdout
