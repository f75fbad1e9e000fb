# SPDX-License-Identifier: MIT
"""The studies stand apart from the product (studies/README.md): each is a documented command
listed in the README with its make target, no test imports one, libtvid names none as the
source of a constant."""
import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
STUDIES = sorted(p.stem for p in (REPO / "studies").glob("*.py"))


def test_there_are_studies_and_the_makefile_lists_them_all():
    assert len(STUDIES) >= 7
    make = (REPO / "Makefile").read_text(encoding="utf-8")
    listed = re.search(r"^STUDIES\s*:=(.*)$", make, re.M).group(1).split()
    assert sorted(listed) == STUDIES


@pytest.mark.parametrize("name", STUDIES)
def test_each_study_is_a_documented_command(name):
    path = REPO / "studies" / f"{name}.py"
    assert ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))), f"{name}: no docstring"
    readme = (REPO / "studies" / "README.md").read_text(encoding="utf-8")
    assert f"`{name}.py`" in readme and f"make study-{name}" in readme, f"studies/README.md lacks {name}"
    out = subprocess.run([sys.executable, str(path), "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.startswith("usage:"), out.stderr


def test_no_test_imports_a_study():
    for p in sorted((REPO / "tests").rglob("*.py")):
        if p.name == Path(__file__).name:
            continue
        text = p.read_text(encoding="utf-8")
        for name in STUDIES:
            assert not re.search(rf"^\s*(from|import)\s+{name}\b", text, re.M), f"{p} imports {name}"
        assert not re.search(r"spec_from_file_location\([^)]*studies", text), f"{p} loads a study by path"
        assert not re.search(r"sys\.path\.insert\([^)]*studies", text), f"{p} puts studies/ on sys.path"


def test_libtvid_takes_no_constant_from_a_study():
    """libtvid may say which study chose a design or measured a figure, not that it shares a
    constant with one (the tests' oracles state their own)."""
    for p in sorted((REPO / "libtvid").rglob("*.[ch]")):
        for line in p.read_text(encoding="utf-8").splitlines():
            if "studies/" in line or "tools/" in line:
                assert not re.search(r"uses the same|same constants|shares?\b", line), f"{p}: {line.strip()}"
