"""The pure suite's files reach the xdist workers costliest first (tests/conftest.py, tests/file_costs.txt)."""
from __future__ import annotations

from types import SimpleNamespace

from conftest import costliest_files_first, file_costs


def test_files_go_costliest_first_keeping_their_tests_order(tmp_path):
    items = [SimpleNamespace(nodeid=n) for n in ("a.py::t1", "b.py::t1", "a.py::t2", "new.py::t", "c.py::t", "b.py::t2")]
    costs = tmp_path / "costs.txt"
    costs.write_text("# comment\n5.0 b.py\n3.5 a.py\n0.25 c.py\n", encoding="utf-8")
    assert file_costs(costs) == {"b.py": 5.0, "a.py": 3.5, "c.py": 0.25}
    ordered = [i.nodeid for i in costliest_files_first(items, file_costs(costs))]
    assert ordered == ["b.py::t1", "b.py::t2", "a.py::t1", "a.py::t2", "c.py::t", "new.py::t"]  # unlisted: last
    assert file_costs(tmp_path / "missing.txt") == {}
    assert all(name.startswith("tests/") and name.endswith(".py") for name in file_costs())
