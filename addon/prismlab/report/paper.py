"""``prismlab report``: the paper re-created in one folder, in the paper's order, with a summary table first.

The photographs are a plan (``plan.SHOTS``, rendered and measured one step at a
time); the aerial tables are computed from them (``aerial``); each section of
the paper is built from both (``sections.SECTIONS``) and brings its own rows of
the summary table, its tables and its figures.  ``report.md`` and the
self-contained ``report.html`` are written last (``report.html`` first).  A
``Step`` is reported after every step (``progress``); only ``cli`` prints.  The
output folder is refused when it is not empty unless ``force``.  The report is
committed as one set (``outputs.commit.writing``): built in a staging folder
beside the output folder, with the working directory inside it, so that every
path the photographs record (``scene_file``, ``folder``, ``reused_from``) is
relative to the report's folder and stays true after the commit; a failure or a
kill before the commit leaves the previous report whole, and the user's own
files in it are kept.  Pixel coordinates follow OpenCV (``docs/report.md``).
"""
from __future__ import annotations

import contextlib
import datetime
import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from .. import __version__
from ..outputs.atomic import write_bytes, write_text
from ..outputs import commit
from ..outputs.commit import check_out_dir
from ..outputs.tables import Table
from ..scene.frames import PIXEL_CONVENTION
from . import aerial, conclusions
from .document import Row, Section, summary_csv, summary_markdown
from .html import markdown_to_html
from .plan import SHOTS, Progress, Run, Step, photograph_all
from .sections import SECTIONS, Context

DEFAULT_OUT = Path("renders/report")
TITLE = "Prism Effect, Camera Tipping, and Tangential Distortion — re-created by prismlab"
PAPER = ("F. E. Washer, “Prism Effect, Camera Tipping, and Tangential Distortion”, *Photogrammetric Engineering* "
         "23 (1957), National Bureau of Standards")
table5 = conclusions.table5


@dataclass(frozen=True)
class AerialTables:
    """The aerial half's tables computed from the photographs (``aerial``'s definitions) and their CSV texts."""

    tables: dict[str, Table]
    csvs: dict[str, str]


def aerial_tables(run: Run) -> AerialTables:
    """Table 4, Figs. 1-4, tipping and Table 3 from the collimator photographs; their CSVs (machine names)."""
    curves = tuple(run.results[n] for n in ("aerial_150mm", "curve2", "curve3", "curve4", "curve5"))
    tables = aerial.tables(curves, run.results["tipping"], run.results["bench"])
    return AerialTables(tables, {file: tables[name].to_csv() for name, file in aerial.CSV_FILES.items()})


def _machine() -> str:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.system()} {platform.machine()}, {model or platform.processor() or 'CPU'}, {os.cpu_count()} cores"


def _blender_version(run: Run) -> str:
    for name in run.results:
        try:
            record = json.loads((run.out / name / "scene.json").read_text(encoding="utf-8"))
            return str(record["versions"]["blender"])
        except (OSError, KeyError, ValueError):
            continue
    return "unknown"


def front_matter(run: Run, rows: list[Row], wall: float, cpu: float, load: tuple[float, float, float]) -> list[str]:
    """The title block, the quick warning, and the summary table with how to read it."""
    ok = sum(r.ok is True for r in rows)
    bad = [r for r in rows if r.ok is False]
    lines = [f"# {TITLE}", ""]
    if run.quick:
        lines += ["> **Quick run (`--quick`)**: every photograph is rendered small and with few samples, so the "
                  "measured values are rough and most accuracy goals are not met; every figure says so in its title. "
                  "Run `prismlab report` without `--quick` for the real thing.", ""]
    lines += [
        f"- **The paper:** {PAPER}.",
        "- **prismlab** re-creates its experiments as synthetic photographs rendered by Blender Cycles and measures "
        "them from the pixels alone, with the exact truth (a vector-Snell ray trace of the same scene) beside every "
        "number.",
        f"- **Made:** {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC by prismlab {__version__}, "
        f"Blender {_blender_version(run)}, on {_machine()}.",
        f"- **Run time:** {wall:.0f} s wall, {cpu:.0f} CPU s (load average {load[0]:.1f} {load[1]:.1f} "
        f"{load[2]:.1f} at the end).",
        "- **Photographs:** " + "; ".join(run.describe(n) for n in run.results) + ".",
        f"- **Pixels:** {PIXEL_CONVENTION}. Distances are in mm on the image plane unless a heading says otherwise.",
        "",
        "## Summary of the re-creation",
        "",
        "Every experiment, table, figure and claim of the paper, in its order. *Paper*: the value printed (or its "
        "words); *measured*: from the photographs; *exact*: the same quantity by the exact trace; *error*: "
        "measured − exact, the measurement's own error, held to the *goal*; ✓ the goal is met (for a claim: the "
        "photographs bear it out), ✗ not, – not re-created. *Paper against exact* says how far the paper is from "
        "the truth and why (its rounding, its slips, its set-up).",
        "",
        f"{ok} of {len(rows)} items meet their goal" + ("; not met: " + "; ".join(r.item for r in bad) if bad else "")
        + f"; {sum(r.ok is None for r in rows)} not re-created.",
        "",
        "**Every item of the paper**",
        "",
        summary_markdown(rows),
    ]
    return lines


def _steps_total() -> int:
    return len(SHOTS) + 1 + len(SECTIONS) + 1


def build_report(out_dir: Path | None = None, force: bool = False, samples: int | None = None,
                 resolution: tuple[int, int] | None = None, quick: bool = False,
                 progress: Progress | None = None) -> Path:
    """Write ``report.md``, ``report.html``, the figures and CSVs into ``out_dir`` (default ``renders/report/``);
    returns report.md's path.  ``quick``: small renders everywhere (the same code paths); ``progress`` receives a
    ``plan.Step`` after each step."""
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    check_out_dir(out, force)
    report = progress or (lambda step: None)
    total = _steps_total()
    start, cpu = time.perf_counter(), time.process_time()
    with commit.writing(out, commit.render_drop(out), "report") as stage, _inside(stage):
        run = photograph_all(Path("."), force, quick, samples, resolution, report, total)
        path = write_report(run, report, total, start, cpu)
    return out / path


@contextlib.contextmanager
def _inside(folder: Path) -> Iterator[None]:
    """The working directory in ``folder`` while the body runs, then back where it was (by descriptor: the
    same folder even if it was renamed)."""
    back = os.open(".", os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.chdir(folder)
        yield
    finally:
        os.fchdir(back)
        os.close(back)


def write_report(run: Run, report: Progress, total: int, start: float, cpu: float) -> Path:
    """Everything after the photographs: the tables, the sections, the figures, CSVs, report.html, report.md."""
    out = run.out
    k = len(run.results)
    t = time.perf_counter()
    part = aerial_tables(run)
    k += 1
    report(Step(k, total, "Tables", "Table 4, Figs. 1-4, tipping, Table 3 from the collimator photographs",
                time.perf_counter() - t))
    ctx = Context(run, part)
    sections: list[Section] = []
    for name, build in SECTIONS:
        t = time.perf_counter()
        section = build(ctx)
        sections.append(section)
        k += 1
        report(Step(k, total, name, f"{section.title}: {len(section.rows)} summary rows, "
                    f"{len(section.figures)} figures", time.perf_counter() - t))

    t = time.perf_counter()
    for name, text in part.csvs.items():
        write_text(out / name, text)
    for section in sections:
        for name, png in section.figures.items():
            write_bytes(out / name, png)
    rows = [r for s in sections for r in s.rows]
    write_text(out / "summary.csv", summary_csv(rows))
    wall, cpu_s = time.perf_counter() - start, time.process_time() - cpu
    body = front_matter(run, rows, wall, cpu_s, os.getloadavg())
    for section in sections:
        body += [section.markdown(), ""]
    text = "\n".join(body)
    write_text(out / "report.html", markdown_to_html(text, out, TITLE))
    path = out / "report.md"
    write_text(path, text)
    k += 1
    report(Step(k, total, "Report", f"{path.name}, report.html, summary.csv", time.perf_counter() - t))
    return path


def summary_rows(out: Path) -> list[dict[str, Any]]:
    """summary.csv read back (for tests and scripts)."""
    import csv

    with open(out / "summary.csv", newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))
