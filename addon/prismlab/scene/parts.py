"""The parts of a scene: the registry of part kinds and the protocol every kind keeps (docs/architecture.md, Parts).

A scene is a camera, an ordered tuple of optics (from the lens outward) and one target.  Each kind of part
is one class, in one module of ``prismlab.optics``, registered here with ``@register``: its frozen dataclass,
its file section (``from_section``: parse and bounds; ``to_section``: the resolved keys), its exact trace
step, its checks.  The scene reader (``prismlab.scene.model.from_dict``) finds a section's kind here and
never names one.  In the Blender layer each kind has one builder (``prismlab.blender.builders``).

File sections: a kind with a ``SECTION`` of its own (the paper's ``[plate]``, ``[collimators]``,
``[prism]``) may be written there, kinds sharing a section (the boards' ``[board]``) with their ``kind``;
every kind may be written as ``[target] kind = "..."`` (the one target) or as one ``[[optics]] kind = "..."``
table per optic, in order from the lens outward.

This module imports nothing of prismlab's above the scene layer.  The built-in kinds live in
``prismlab.optics``: ``prismlab/__init__.py`` (the package root, above every layer) hands ``provide`` a loader
that imports them, called once before the first look-up, so a scene file names a built-in kind whichever
module was imported first.
"""
from __future__ import annotations

from typing import Any, Callable, ClassVar

OPTIC, TARGET = "optic", "target"
ROLES = (OPTIC, TARGET)
OPTICS_SECTION, TARGET_SECTION = "optics", "target"  # the sections that name their part's kind
KIND_KEY = "kind"

_KINDS: dict[str, dict[str, type]] = {OPTIC: {}, TARGET: {}}
_SECTIONS: dict[str, type] = {}
_SHARED: dict[str, set[type]] = {}  # the shared sections and their kinds
_LOADERS: list[Callable[[], Any]] = []


class Part:
    """What every part kind declares; the subclasses below add the trace steps of their role."""

    KIND: ClassVar[str]  # its name in files and in the builders' table: "prism", "plate", "lens"
    ROLE: ClassVar[str]  # OPTIC or TARGET
    SECTION: ClassVar[str | None] = None  # a file section of its own ("prism"), or None
    # True: several kinds share SECTION, each table naming its ``kind`` (``[board] kind = "charuco"``)
    SHARED_SECTION: ClassVar[bool] = False
    # top-level sections the kind reads beside its own (a board's ``[captures]``): ``from_section(t, **{name:
    # SectionReader})``, each required; ``companion_sections()`` writes them back
    COMPANIONS: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def from_section(cls, t) -> "Part":
        """The part of a file section (``t``: the scene reader's ``SectionReader``; ``t.finish()`` refuses
        unknown keys); raises ``SpecError`` naming ``section.key``."""
        raise NotImplementedError

    def to_section(self) -> dict[str, Any]:
        """The resolved section (every default filled in, without ``kind``), TOML/JSON-ready."""
        raise NotImplementedError

    def companion_sections(self) -> dict[str, Any]:
        """The resolved ``COMPANIONS`` sections by name."""
        return {}

    # A kind whose file writes a field otherwise than its annotation says (a table, a choice, one of two
    # keys) defines ``section_schema()``: its section's JSON Schema without ``kind``; by default
    # ``prismlab.scene.schema`` makes one key per dataclass field (``prismlab schema scene``).

    @property
    def regions_exact(self) -> bool:
        """Whether a render of only the windows about the targets' images equals the full frame there and
        is 0 elsewhere (False: e.g. Fresnel ghosts fall outside the windows)."""
        return True


class OpticPart(Part):
    """An optic between the lens and the target, in the camera frame (mm; it tips with the camera).

    Its trace step takes rays (origin (N, 3), unit direction (N, 3), arriving from the lens side) and
    gives, for each of its surfaces in turn, where the rays meet it and their direction after it:
    ``surfaces(origin, d) -> [(hits (N, 3), directions (N, 3)), ...]``; NaN where a ray reflects totally.
    ``surface_normal(k, points)`` is the unit normal of surface k at points on it (either sense).  Its
    clear aperture follows from the frame's rays (``prismlab.optics.derived.clear_aperture_radius_mm``).
    """

    ROLE: ClassVar[str] = OPTIC

    def surfaces(self, origin, d) -> list:
        raise NotImplementedError

    def surface_normal(self, k: int, points):
        raise NotImplementedError

    @property
    def front_mm(self) -> float:
        """Distance from the lens centre to its nearest surface along the axis (the camera's near clip)."""
        raise NotImplementedError

    @property
    def deviation_bound_rad(self) -> float:
        """An upper bound on how far it turns any ray of the frame (widens the target's mesh)."""
        raise NotImplementedError

    def check(self, scene, index: int, aperture_mm: float) -> None:
        """Geometry the section alone cannot tell (``SpecError`` naming its key); ``index`` in ``scene.optics``."""

    def derived(self, scene, index: int) -> dict[str, Any] | None:
        """What ``scene.json``'s ``derived`` records of it beyond the scene's own quantities (``optics``: one
        entry per optic, written when some optic has one), or None."""
        return None


class TargetPart(Part):
    """The one target: its features (``prismlab.scene.model.Target``), their object points and outlines.

    ``features(scene)`` lists every feature, the centre "0" first.  ``object_point(scene, feature)`` is its
    object point as (xy (2,), surface); ``outline(scene, feature, n)`` the feature's outline(s) as
    [(xy (n, 2), surface), ...] (its exact image is the overlap of their images), [] for a feature
    without area.  A surface is where the trace lands rays (``prismlab.optics.trace``: ``PlaneZ``,
    ``AT_INFINITY`` or any object with its ``land``/``start``).
    """

    ROLE: ClassVar[str] = TARGET
    # True: the camera is focused at infinity, v = f, no [camera] reduction: collimators, and boards (whose
    # distance is each pose's)
    AT_INFINITY: ClassVar[bool] = False
    SIZE_KEY: ClassVar[str] = ""  # the key named when a feature's image is too small ("plate.hole_diameter_mm")
    # True: photographed from many poses (``[captures]``: a board), each capture an image of its own, rather
    # than in the before and after exposures; its features are then each capture's (``optics.captures``)
    MOVES: ClassVar[bool] = False
    WINDOW_SAMPLING: ClassVar[str] = "plain"  # how a region render samples its windows by default

    def features(self, scene) -> tuple:
        raise NotImplementedError

    def object_point(self, scene, feature):
        raise NotImplementedError

    def outline(self, scene, feature, n: int) -> list:
        raise NotImplementedError

    def check(self, scene) -> None:
        """Geometry the section alone cannot tell (``SpecError`` naming its key)."""


def register(cls: type) -> type:
    """Class decorator: add a part kind (unique ``KIND`` within its role, unique ``SECTION`` unless shared)."""
    role = getattr(cls, "ROLE", None)
    kind = getattr(cls, "KIND", None)
    if role not in ROLES or not isinstance(kind, str) or not kind:
        raise TypeError(f"{cls.__name__}: a part kind needs KIND (a name) and ROLE ({' or '.join(ROLES)})")
    if kind in _KINDS[role] and _KINDS[role][kind] is not cls:
        raise ValueError(f"{cls.__name__}: a {role} kind {kind!r} is registered already")
    section = cls.SECTION
    owner = _SECTIONS.get(section)
    if section is not None and (section in (OPTICS_SECTION, TARGET_SECTION) or (
            owner not in (None, cls) and not (cls.SHARED_SECTION and section in _SHARED and owner.ROLE == role))):
        raise ValueError(f"{cls.__name__}: the section [{section}] is taken")
    _KINDS[role][kind] = cls
    if section is not None:
        _SECTIONS.setdefault(section, cls)
        if cls.SHARED_SECTION:
            _SHARED.setdefault(section, set()).add(cls)
    return cls


def unregister(cls: type) -> None:
    """Remove a kind added by ``register`` (tests' toy parts)."""
    _KINDS[cls.ROLE].pop(cls.KIND, None)
    if cls.SECTION is not None:
        _SHARED.get(cls.SECTION, set()).discard(cls)
        if _SECTIONS.get(cls.SECTION) is cls:
            _SECTIONS.pop(cls.SECTION)
            if _SHARED.get(cls.SECTION):
                _SECTIONS[cls.SECTION] = next(iter(_SHARED[cls.SECTION]))
        if not _SHARED.get(cls.SECTION):
            _SHARED.pop(cls.SECTION, None)


def provide(loader: Callable[[], Any]) -> None:
    """Have ``loader`` (which imports the built-in kinds) called once, before the first look-up."""
    _LOADERS.append(loader)


def _loaded() -> None:
    while _LOADERS:
        _LOADERS.pop(0)()


def kind(role: str, name: str) -> type | None:
    """The class of kind ``name`` of ``role``, or None."""
    _loaded()
    return _KINDS[role].get(name)


def kinds(role: str, section: str | None = None) -> tuple[str, ...]:
    """The registered kinds of ``role`` (with ``section``: those written in that shared section), sorted
    (messages list them whichever module registered first)."""
    _loaded()
    return tuple(sorted(k for k, cls in _KINDS[role].items() if section is None or cls.SECTION == section))


def section_kind(section: str) -> type | None:
    """The kind whose own section is ``[section]``, or None (None too for a shared section: its table names
    its kind, ``shared_section``)."""
    _loaded()
    return None if section in _SHARED else _SECTIONS.get(section)


def shared_section(section: str) -> bool:
    """Whether several kinds share ``[section]``, each table naming its ``kind`` (``[board]``)."""
    _loaded()
    return section in _SHARED


def own_sections(role: str) -> tuple[str, ...]:
    """The sections of their own of ``role``'s kinds, sorted ("collimators", "plate")."""
    _loaded()
    return tuple(sorted(s for s, cls in _SECTIONS.items() if cls.ROLE == role))
