"""The sweep's worker side (``studies.sweep_worker``) stands apart from its client (``studies.sweep``): a worker
process imports the item's code without the client's (Dask's client, the manifest), and the client submits the
worker's own ``render_item``, the function a Dask worker unpickles by its module's name."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import prismlab
from prismlab.scene.errors import InputError
from prismlab.studies import sweep, sweep_worker

WORKER = Path(prismlab.__file__).parent / "studies" / "sweep_worker.py"


def _imported(path: Path) -> set[str]:
    """The modules ``path`` imports (relative imports resolved inside ``prismlab.studies``), at any depth."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = ["prismlab", "studies"][:2 - (node.level - 1)] if node.level else []
            out.add(".".join(base + ([node.module] if node.module else [])))
    return out


def test_the_worker_does_not_import_the_client():
    imported = _imported(WORKER)
    assert "prismlab.studies.items" in imported and "prismlab.imaging.sensor" in imported  # the parse sees them
    assert not {"prismlab.studies.sweep", "prismlab.studies.sweep_file", "prismlab.outputs.commit"} & imported


def test_the_client_submits_the_workers_task():
    assert sweep.render_item is sweep_worker.render_item
    assert sweep_worker.render_item.__module__ == "prismlab.studies.sweep_worker"
    assert sweep.COST_COLUMNS[1:1 + len(sweep_worker.STAGES)] == tuple(f"cpu_s_{s}" for s in sweep_worker.STAGES)


def test_importing_the_worker_loads_neither_the_client_nor_bpy():
    probe = ("import sys, prismlab.studies.sweep_worker; "
             "print(sorted(m for m in ('prismlab.studies.sweep', 'bpy', 'distributed', 'dask') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("threads", [0, 257])
def test_cycles_threads_out_of_range_are_refused_before_anything_is_written(tmp_path, threads):
    sweep_file = Path(__file__).resolve().parents[2] / "sweeps" / "throughput.toml"
    with pytest.raises(InputError, match=r"^--threads: must be in \[1, 256\]"):
        sweep.run_sweep(sweep_file, tmp_path / "out", workers=1, threads=threads)
    assert not (tmp_path / "out").exists()
