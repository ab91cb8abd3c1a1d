"""The README's Python examples run as written."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_python_examples():
    assert len(BLOCKS) >= 2


#: ``print(EXPR)  # NUMBER: ...`` — a value the README states; checked against EXPR
STATED = re.compile(r"^print\((?P<expr>.+)\)\s+#\s*(?P<value>[-+]?\d[\d.eE+-]*)\b", re.M)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, capsys):
    ns: dict = {}
    exec(compile(BLOCKS[index], f"README.md block {index}", "exec"), ns)
    assert capsys.readouterr().out.strip()
    for m in STATED.finditer(BLOCKS[index]):
        got = float(eval(m.group("expr"), ns))
        assert got == pytest.approx(float(m.group("value")), rel=1e-6, abs=1e-9), m.group(0)


def test_the_readme_states_checkable_values():
    assert any(STATED.search(b) for b in BLOCKS)   # e.g. the embedded controller's avoidance weight 1.0
