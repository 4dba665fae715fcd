"""Build the installable Blender extension: ``python scripts/build_extension.py [--out DIR]``.

Writes ``DIR/prismlab-<version>.zip`` (default DIR: ``dist/``) holding the
``prismlab`` package with ``blender_manifest.toml`` at the root of the zip, as
Blender 4.2+ expects (Edit > Preferences > Get Extensions > Install from Disk).
"""
from __future__ import annotations

import argparse
import fnmatch
import sys
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "addon" / "prismlab"
sys.path.insert(0, str(ROOT / "addon"))

from prismlab import __version__  # noqa: E402
from prismlab.outputs.atomic import atomic_path  # noqa: E402


def _excluded(rel: Path, patterns: list[str]) -> bool:
    for pattern in patterns:
        if pattern.startswith("/"):
            if fnmatch.fnmatch(rel.parts[0], pattern[1:]):
                return True
        elif pattern.endswith("/"):
            if pattern[:-1] in rel.parts[:-1]:
                return True
        elif fnmatch.fnmatch(rel.name, pattern):
            return True
    return False


def build(out_dir: Path) -> Path:
    """Zip the package; refuses a manifest whose version differs from ``prismlab.__version__``."""
    manifest = tomllib.loads((PACKAGE / "blender_manifest.toml").read_text(encoding="utf-8"))
    if manifest["version"] != __version__:
        raise SystemExit(f"blender_manifest.toml: version {manifest['version']} differs from "
                         f"prismlab {__version__}")
    patterns = manifest.get("build", {}).get("paths_exclude_pattern", [])
    target = out_dir / f"{manifest['id']}-{manifest['version']}.zip"
    with atomic_path(target) as tmp:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(PACKAGE.rglob("*")):
                rel = path.relative_to(PACKAGE)
                if path.is_file() and not _excluded(rel, patterns):
                    zf.write(path, rel.as_posix())
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "dist"), help="output folder (default: dist/)")
    print(build(Path(parser.parse_args().out)))


if __name__ == "__main__":
    main()
