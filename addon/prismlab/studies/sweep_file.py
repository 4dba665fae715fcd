"""A sweep file (docs/sweeps.md) -> a validated ``Sweep`` with every item resolved, through the one bounded
reader (``scene.reader.SWEEP_FILE``) and the scene's own limits.

Every varied key must reach its item's scene unchanged: a key the scene would drop, normalise or that a
worker overrides, and two keys that contradict each other (``prism.apex_deg`` and
``prism.power_prism_dioptres``; ``samples`` and ``grid.render.samples``), are refused naming both, so no
item is labelled with a value it was not rendered with.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..imaging.sensor import parse_sensor
from ..optics import checks
from ..optics.checks import fit_frame
from ..scene import model, reader
from ..scene.parts import OPTIC, own_sections
from ..scene.errors import InputError, shorten
from ..scene.presets import preset_path

MAX_ITEMS = 10000
MAX_VALUES = 1000           # per grid key
MAX_PIXELS = 64_000_000     # per exposure: bounded before work starts
TOP_KEYS = ("base", "seed", "samples", "resolution_px", "regions", "title", "grid", "random", "sensor")
TABLES = ("camera", "plate", "collimators", "prism", "render", "sensor")
OVERRIDES = {"samples": "render.samples", "resolution_px": "camera.resolution_px", "regions": "render.regions"}
"""The sweep file's top-level keys and the scene key each sets in every item."""
EXCLUSIVE = (("prism.apex_deg", "prism.power_prism_dioptres"),)
"""Pairs of scene keys of which an item keeps one: varying both would label items with a value they lack."""
SET_BY_WORKER = {"render.threads": "each worker sets it to its share of the host's cores"}


@dataclass(frozen=True)
class Item:
    """One image pair of a sweep: its varied values and the resolved scene and sensor."""

    index: int
    id: str
    varied: dict[str, Any]
    scene: dict[str, Any]
    sensor: dict[str, Any] | None
    digest: str

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "id": self.id, "varied": self.varied, "digest": self.digest,
                "render_seed": self.scene["render"]["seed"]}


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file with every item resolved."""

    path: Path
    base: str
    base_path: Path
    seed: int
    overrides: dict[str, Any]
    grid: dict[str, list[Any]]
    random_count: int
    random: dict[str, list[float]]
    sensor: dict[str, Any] | None
    items: tuple[Item, ...]
    title: str = ""
    digest: str = field(default="")

    @property
    def varied_keys(self) -> tuple[str, ...]:
        return (*self.grid, *self.random)

    def to_dict(self) -> dict[str, Any]:
        return {
            "sweep_file": str(self.path),
            "title": self.title,
            "base": self.base,
            "base_file": str(self.base_path),
            "seed": self.seed,
            "overrides": self.overrides,
            "grid": self.grid,
            "random": {"count": self.random_count, **self.random},
            "sensor": self.sensor,
            "varied_keys": list(self.varied_keys),
            "digest": self.digest,
            "items": [item.to_dict() for item in self.items],
        }


def digest(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _whole(value: Any, low: int, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def _base_path(sweep_path: Path, base: Any) -> Path:
    """A preset name (``fig6``) or a scene file path relative to the sweep file."""
    if not isinstance(base, str) or not base:
        raise InputError(f"{sweep_path}: base: must name a preset or a scene file, got {shorten(repr(base), 60)}")
    if "/" not in base and not base.endswith(".toml"):
        path = preset_path(base)
        if not path.is_file():
            raise InputError(f"{sweep_path}: base: no preset named {shorten(repr(base), 60)}")
        return path
    return (sweep_path.parent / base).resolve()


def _check_key(sweep_path: Path, where: str, key: Any) -> None:
    if not isinstance(key, str) or key.count(".") != 1 or key.split(".")[0] not in TABLES:
        raise InputError(f"{sweep_path}: {where}.{key}: a varied key must be 'table.key' with table one of "
                         f"{', '.join(TABLES)}")


def _top(path: Path, data: dict[str, Any]) -> tuple[int, str, dict[str, Any]]:
    """The seed, the title and the overrides of every item, within the scene's own limits."""
    for key in data:
        if key not in TOP_KEYS:
            raise InputError(f"{path}: {key}: unknown key (expected {', '.join(TOP_KEYS)})")
    seed, title = data.get("seed", 0), data.get("title", "")
    if not _whole(seed, 0, model.MAX_SEED):
        raise InputError(f"{path}: seed: must be a whole number in [0, {model.MAX_SEED}], got {shorten(repr(seed), 60)}")
    if not isinstance(title, str):
        raise InputError(f"{path}: title: must be a string, got {shorten(repr(title), 60)}")
    overrides = {k: data[k] for k in OVERRIDES if k in data}
    if "samples" in overrides and not _whole(overrides["samples"], 1, model.MAX_SAMPLES):
        raise InputError(f"{path}: samples: must be a whole number in [1, {model.MAX_SAMPLES}], "
                         f"got {shorten(repr(overrides['samples']), 60)}")
    r = overrides.get("resolution_px", [8, 8])
    if not isinstance(r, list) or len(r) != 2 or not all(_whole(v, 8, model.MAX_RESOLUTION_PX) for v in r):
        raise InputError(f"{path}: resolution_px: must be two whole numbers [W, H], each in "
                         f"[8, {model.MAX_RESOLUTION_PX}], got {shorten(repr(r), 60)}")
    if not isinstance(overrides.get("regions", True), bool):
        raise InputError(f"{path}: regions: must be true or false, got {shorten(repr(overrides['regions']), 60)}")
    return seed, title, overrides


def _varied(path: Path, data: dict[str, Any]) -> tuple[dict[str, list[Any]], int, dict[str, list[float]]]:
    """The grid, the number of draws and the drawn keys' bounds."""
    grid, rand = data.get("grid", {}), data.get("random", {})
    if not isinstance(grid, dict):
        raise InputError(f"{path}: grid: must be a table")
    if not isinstance(rand, dict):
        raise InputError(f"{path}: random: must be a table")
    for key, values in grid.items():
        _check_key(path, "grid", key)
        if not isinstance(values, list) or not values or len(values) > MAX_VALUES:
            raise InputError(f"{path}: grid.{key}: must be a list of 1 to {MAX_VALUES} values")
    rand = dict(rand)
    count = rand.pop("count", 1 if not rand else None)
    if not _whole(count, 1, MAX_ITEMS):
        raise InputError(f"{path}: random.count: must be a whole number in [1, {MAX_ITEMS}], got {shorten(repr(count), 60)}")
    for key, bounds in rand.items():
        _check_key(path, "random", key)
        if key in grid:
            raise InputError(f"{path}: random.{key}: is also in [grid]")
        if (not isinstance(bounds, list) or len(bounds) != 2
                or any(isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b) for b in bounds)
                or bounds[0] > bounds[1]):
            raise InputError(f"{path}: random.{key}: must be [low, high], two finite numbers, low <= high, "
                             f"got {shorten(repr(bounds), 60)}")
    total = math.prod(len(v) for v in grid.values()) * count
    if total > MAX_ITEMS:
        raise InputError(f"{path}: grid: {total} items; at most {MAX_ITEMS}")
    return grid, count, rand


def _check_contradictions(path: Path, overrides: dict[str, Any], grid: dict[str, Any], rand: dict[str, Any]) -> None:
    """Varied keys that contradict a top-level key or each other, or that a worker overrides: refused naming both."""
    where = {**{k: f"grid.{k}" for k in grid}, **{k: f"random.{k}" for k in rand}}
    for top, key in OVERRIDES.items():
        if top in overrides and key in where:
            raise InputError(f"{path}: {top} and {where[key]}: both set {key} of every item; give one of them")
    for a, b in EXCLUSIVE:
        if a in where and b in where:
            raise InputError(f"{path}: {where[a]} and {where[b]}: an item's scene keeps only one of "
                             f"{a} and {b}; vary one of them")
    for key, why in SET_BY_WORKER.items():
        if key in where:
            raise InputError(f"{path}: {where[key]}: not a key a sweep can vary ({why})")


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and resolve and validate every item (scene file checks and the exact trace's
    geometry checks: first each item's file and parts, then each distinct geometry's traced images, so an
    item refused by the cheap checks is refused before any is traced); raises ``InputError`` naming the file,
    the item and the key."""
    path = Path(path)
    data = reader.load_toml(path, reader.SWEEP_FILE)
    seed, title, overrides = _top(path, data)
    base, base_path = data.get("base"), _base_path(path, data.get("base"))
    grid, count, rand = _varied(path, data)
    _check_contradictions(path, overrides, grid, rand)
    sensor_table = data.get("sensor")
    if sensor_table is not None and not isinstance(sensor_table, dict):
        raise InputError(f"{path}: sensor: must be a table")
    if any(k.startswith("sensor.") for k in (*grid, *rand)) and sensor_table is None:
        sensor_table = {}
    base_dict = reader.load(base_path).to_dict()
    base_dict.pop("paper", None)  # an item varies the scene: it is not the paper's figure
    base_frame = tuple(base_dict["camera"]["resolution_px"])  # the base scene's own frame
    for top, value in overrides.items():
        table, name = OVERRIDES[top].split(".")
        base_dict[table][name] = copy.deepcopy(value)
    items = _items(path, seed, base_dict, sensor_table, grid, count, rand, base_frame)
    sweep = Sweep(path, base, base_path, seed, overrides, dict(grid), count, rand,
                  None if sensor_table is None else dict(sensor_table), items, title)
    return Sweep(**{**sweep.__dict__,
                    "digest": digest({"base": base, "seed": seed, "items": [(i.id, i.digest) for i in items]})})


def _items(path: Path, seed: int, base: dict[str, Any], sensor_table: dict[str, Any] | None,
           grid: dict[str, list[Any]], count: int, rand: dict[str, list[float]],
           base_frame: tuple[int, int] | None = None) -> tuple[Item, ...]:
    """Every item, checked in two passes before any is built: the checks that trace no target, once per
    distinct combination of each part's varied values (``_Items.check``), then every distinct geometry's
    traced checks (``_Items.trace``); only then the items themselves (their scene, sensor and digest)."""
    total = math.prod(len(v) for v in grid.values()) * count
    width = max(4, len(str(total - 1)))
    draws = np.random.default_rng([seed, 0x5EED])
    points: list[dict[str, Any]] = []
    for point in itertools.product(*grid.values()):
        for _ in range(count):
            varied = dict(zip(grid, point))
            for key, (lo, hi) in rand.items():
                varied[key] = float(lo + (hi - lo) * draws.random())
            points.append(varied)
    ids = [f"{index:0{width}d}" for index in range(len(points))]
    resolver = _Items(path, base, sensor_table, base_frame)
    for item_id, varied in zip(ids, points):
        resolver.check(item_id, varied)
    resolver.check_parts()
    resolver.trace()  # the targets' images traced only once every item passed the cheap checks
    return tuple(resolver.item(index, item_id, seed, varied) for index, (item_id, varied) in enumerate(zip(ids, points)))


def _part(table: str) -> str:
    """The part of a scene (``reader.KNOWN_PARTS``) a varied key's table is read into."""
    if table not in _PARTS:
        _PARTS[table] = table if table in ("camera", "render") else "optics" if table in own_sections(OPTIC) else "target"
    return _PARTS[table]


_PARTS: dict[str, str] = {}


class _Items:
    """A sweep's items resolved from the base scene's dict ``base``.  ``check`` (each item in turn): the checks
    that trace no target, each part of a scene read once per distinct combination of its varied values and
    each geometry's parts checked once, so a grid costs per distinct value, not per item; ``trace``: every
    distinct geometry's traced checks; ``item``: an item as it is rendered."""

    def __init__(self, path: Path, base: dict[str, Any], sensor_table: dict[str, Any] | None,
                 base_frame: tuple[int, int] | None):
        self.path, self.base, self.sensor_table, self.base_frame = path, base, sensor_table, base_frame
        self.parts: dict[tuple[str, tuple], Any] = {}  # (part, its varied values) -> the part as read
        self.sensors: dict[tuple, dict[str, Any]] = {}  # the sensor's varied values -> the sensor's dict
        self.geometries: dict[tuple, model.Scene] = {}  # the geometry's varied values -> its first item's scene
        self.varied_of: list[dict[str, Any]] = []  # each geometry's first item's varied values
        self.parts_of: list[tuple] = []  # each geometry's key but for what ``check_parts`` never reads
        self.of_item: list[tuple[tuple, tuple, tuple]] = []  # each item's geometry, render and sensor keys
        self.cameras: dict[tuple, model.Camera] = {}  # each geometry's camera, its frame fitted (``trace``)
        self.keys: dict[str, tuple[str, str, str]] = {}

    def check(self, item_id: str, varied: dict[str, Any]) -> None:
        """One item's checks that trace no target (its file's keys, its parts, its sensor, its labels); each
        part read and checked only where its varied values are new, so a refusal names the first item with
        the value refused, as one item after another would."""
        where = f"{self.path}: item {item_id}"
        by_part: dict[str, tuple] = dict.fromkeys(reader.KNOWN_PARTS, ())
        sensor_key: tuple = ()
        for key, value in varied.items():
            table, name, part = self._key(key)
            if part == "sensor":
                sensor_key += ((name, repr(value)),)
                continue
            if table not in self.base:
                raise InputError(f"{where}: {key}: the base scene has no [{table}] table")
            by_part[part] += ((key, repr(value)),)
        known = {part: self.parts[(part, key)] for part, key in by_part.items() if (part, key) in self.parts}
        new = [part for part in reader.KNOWN_PARTS if part not in known]
        scene = reader.from_dict(self._data(varied, bool(known)) if new else self.base, where, known)
        for part in new:
            self.parts[(part, by_part[part])] = getattr(scene, part)
        geometry = (by_part["camera"], by_part["target"], by_part["optics"])  # all but [render] (and the sensor)
        if geometry not in self.geometries:
            w, h = scene.camera.resolution_px
            if w * h > MAX_PIXELS:
                raise InputError(f"{where}: camera.resolution_px: {w}x{h} px; at most {MAX_PIXELS} pixels per exposure")
            ignored = checks.parts_ignore(scene)  # items that differ only in what the parts' check never reads
            self.parts_of.append((tuple(kv for kv in by_part["camera"] if self._key(kv[0])[1] not in ignored),
                                  *geometry[1:]))
            self.geometries[geometry] = scene
            self.varied_of.append(varied)
        new_sensor = self.sensor_table is not None and sensor_key not in self.sensors
        if new_sensor:
            values = {**self.sensor_table, **{self._key(k)[1]: v for k, v in varied.items() if self._key(k)[2] == "sensor"}}
            self.sensors[sensor_key] = parse_sensor(values, f"{where}: ").to_dict()
        if new or new_sensor:
            sections = {**(scene.part_sections() if "target" in new or "optics" in new else {}),
                        "camera": scene.camera.to_section() if "camera" in new else {},
                        "render": scene.render.to_section() if "render" in new else {}}
            part_new = {*new, "sensor"} if new_sensor else set(new)
            _check_kept(where, {k: v for k, v in varied.items() if self._key(k)[2] in part_new}, sections,
                        self.sensors.get(sensor_key))
        self.of_item.append((geometry, by_part["render"], sensor_key))

    def _key(self, key: str) -> tuple[str, str, str]:
        """A varied key's table, name and part (``reader.KNOWN_PARTS``, or "sensor")."""
        if key not in self.keys:
            table, name = key.split(".")
            self.keys[key] = (table, name, "sensor" if table == "sensor" else _part(table))
        return self.keys[key]

    def _data(self, varied: dict[str, Any], shared: bool) -> dict[str, Any]:
        """The item's scene file: the base with its varied values (the base's tables copied where they change;
        the whole base unless parts of it were read before, ``shared``: the readers never change a table)."""
        data = dict(self.base) if shared else _copy(self.base)
        for key, value in varied.items():
            table, name, part = self._key(key)
            if part == "sensor":
                continue
            if data[table] is self.base[table]:
                data[table] = dict(self.base[table])
            data[table][name] = _copy(value)
            for pair in EXCLUSIVE:  # the base scene's other key of the pair yields to the varied one
                if key in pair:
                    data[table].pop(pair[1 - pair.index(key)].split(".")[1], None)
        return data

    def check_parts(self) -> None:
        """Each geometry's parts checked (``checks.check_parts``: they trace the frame's rays through the optics, no
        target), once for geometries that differ only in what it never reads, those nearest a corner of the
        varied values first (``corners_first``): a part's check that grows with several keys refuses there."""
        scenes, checked = list(self.geometries.values()), set()
        first = {}  # each parts key's first geometry: a refusal names its first item
        for k, parts in enumerate(self.parts_of):
            first.setdefault(parts, k)
        for k in corners_first(self.varied_of):
            if self.parts_of[k] not in checked:
                checks.check_parts(scenes[first[self.parts_of[k]]])
                checked.add(self.parts_of[k])

    def trace(self) -> None:
        """Every geometry's traced checks (``check_scene``; in a frame other than the base scene's own,
        ``base_frame``, first ``fit_frame``: the targets whose images fall outside it are not photographed, as
        ``render --resolution``), in ``trace_order``: a bad geometry is traced first."""
        keys, scenes = list(self.geometries), list(self.geometries.values())
        for k in trace_order(scenes, self.varied_of):
            scene = scenes[k]
            if self.base_frame is not None and tuple(scene.camera.resolution_px) != tuple(self.base_frame):
                scene = fit_frame(scene, "resolution_px")
            checks.check_scene(scene)
            self.cameras[keys[k]] = scene.camera

    def item(self, index: int, item_id: str, seed: int, varied: dict[str, Any]) -> Item:
        """An item as it is rendered: its geometry's scene (its frame fitted) with its own render settings and
        Cycles seed, its sensor."""
        geometry, render_key, sensor_key = self.of_item[index]
        render = self.parts[("render", render_key)]  # a varied render.seed is kept; otherwise drawn
        render = render if "render.seed" in varied else dataclasses.replace(render, seed=render_seed(seed, index))
        scene = dataclasses.replace(self.geometries[geometry], camera=self.cameras[geometry], render=render)
        resolved = scene.to_dict()
        sensor = None if self.sensor_table is None else _copy(self.sensors[sensor_key])
        _check_kept(f"{self.path}: item {item_id}", varied, resolved, sensor)
        return Item(index, item_id, varied, resolved, sensor, digest({"scene": resolved, "sensor": sensor}))


def _check_kept(where: str, varied: dict[str, Any], sections: dict[str, Any], sensor: dict[str, Any] | None) -> None:
    """What an item is labelled with is what it is rendered with: every varied value as its scene's resolved
    ``sections`` (or its ``sensor``) keep it."""
    for key, value in varied.items():
        table, name = key.split(".")
        kept = (sensor or {}) if table == "sensor" else sections.get(table, {})
        if kept.get(name) != value:
            raise InputError(f"{where}: {key}: the item's scene keeps {shorten(repr(kept.get(name)), 40)}, not the "
                             f"varied {shorten(repr(value), 40)}; its label would be wrong (docs/sweeps.md)")


def trace_order(scenes: list[model.Scene], varied_of: list[dict[str, Any]]) -> list[int]:
    """The order in which the geometries are traced (every one is: only the order changes, so a sweep is
    refused exactly when one of its items would be): first the one the frame screen finds nearest the frame's
    edge or beyond (``optics.checks.screen_order``: one forward trace of the frame's edge an exposure, no
    Newton solve), then those holding a varied key's extreme value (``extremes_first``: checks that grow with a
    key), then the rest, nearest the edge first.  A bad item anywhere is then refused after a few traces, not
    after every geometry before it (~0.03 CPU s each)."""
    screened = checks.screen_order(scenes)
    return list(dict.fromkeys([*screened[:1], *extremes_first(varied_of)[:2 * len(varied_of[0]) if varied_of else 0],
                               *screened]))


CORNER_KEYS = 6
"""``corners_first`` takes the corners of at most this many numeric varied keys (2**6 geometries)."""


def corners_first(varied_of: list[dict[str, Any]]) -> list[int]:
    """The order in which the geometries (their varied values ``varied_of``) are checked: first the one nearest
    each corner of the box of the numeric varied keys' values (every key at its least or its greatest value:
    where a check that grows with several keys at once is worst; of the first ``CORNER_KEYS`` keys that vary),
    then ``extremes_first``'s order.  Every geometry is checked: only the order changes."""
    keys = [k for k in dict.fromkeys(k for varied in varied_of for k in varied)
            if all(isinstance(v.get(k), (int, float)) and not isinstance(v.get(k), bool) for v in varied_of)]
    first: list[int] = []
    if keys and varied_of:
        with np.errstate(all="ignore"):
            x = np.array([[float(v[k]) for k in keys] for v in varied_of])
            lo, hi = x.min(axis=0), x.max(axis=0)
            varies = np.isfinite(hi - lo) & (hi > lo)
            x = ((x - lo) / np.where(varies, hi - lo, 1.0))[:, varies][:, :CORNER_KEYS]
        for corner in itertools.product((0.0, 1.0), repeat=x.shape[1]):
            first.append(int(np.argmin(np.abs(x - np.array(corner)).max(axis=1))) if x.shape[1] else 0)
    ahead = dict.fromkeys(first)
    return [*ahead, *(k for k in extremes_first(varied_of) if k not in ahead)]


def extremes_first(varied_of: list[dict[str, Any]]) -> list[int]:
    """The order in which the geometries (their varied values ``varied_of``) are traced: first those holding
    the least or the greatest value of a numeric varied key, where an item beyond a bound lies when the checks
    grow with that key (tip, power, distance, thickness: a sweep refused at its last item after one trace, not
    after all of them), then the rest in item order.  Every geometry is traced: only the order changes."""
    first: list[int] = []
    for key in dict.fromkeys(k for varied in varied_of for k in varied):
        values = [(v[key], k) for k, v in enumerate(varied_of)
                  if isinstance(v.get(key), (int, float)) and not isinstance(v.get(key), bool)]
        if values:
            first += [min(values)[1], max(values, key=lambda vk: (vk[0], -vk[1]))[1]]
    ahead = dict.fromkeys(first)
    return [*ahead, *(k for k in range(len(varied_of)) if k not in ahead)]


def _copy(value: Any) -> Any:
    """``copy.deepcopy`` of a scene's dict (tables, lists and tuples of plain values), without its memo."""
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    if isinstance(value, tuple):
        return tuple(_copy(v) for v in value)
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return copy.deepcopy(value)


def render_seed(seed: int, index: int) -> int:
    """Each item's Cycles seed, drawn from the sweep's seed and the item's index."""
    return int(np.random.default_rng([seed, index, 0xC7C1E5]).integers(0, 2**31 - 1))
