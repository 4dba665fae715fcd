"""The CPU clock whose readings prismlab writes beside its wall-clock times (scene.json, bench and soak tables)."""
from __future__ import annotations

import resource


def process_cpu_seconds() -> float:
    """User + system CPU seconds of this process, all threads (Cycles renders on threads inside it)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


class Stages:
    """Wall and CPU seconds of consecutive stages of one piece of work, as laps of one pair of clocks: each
    ``lap(name)`` ends the stage that began where the previous lap (or the start) ended, so the stages
    always cover the whole; ``split`` moves a measured part of a stage into another.  ``as_dict()``:
    ``{name: {"wall_s", "cpu_s"}}`` in order."""

    def __init__(self) -> None:
        import time

        self._now = time.perf_counter
        self._wall, self._cpu = self._now(), process_cpu_seconds()
        self.start_wall, self.start_cpu = self._wall, self._cpu
        self.wall_s: dict[str, float] = {}
        self.cpu_s: dict[str, float] = {}

    def lap(self, name: str) -> None:
        """End the current stage, naming it (laps of one name add up)."""
        wall, cpu = self._now(), process_cpu_seconds()
        self.wall_s[name] = self.wall_s.get(name, 0.0) + wall - self._wall
        self.cpu_s[name] = self.cpu_s.get(name, 0.0) + cpu - self._cpu
        self._wall, self._cpu = wall, cpu

    def split(self, whole: str, part: str, wall_s: float, cpu_s: float) -> None:
        """Move ``wall_s``, ``cpu_s`` of the finished stage ``whole`` into the stage ``part`` (clipped to what
        ``whole`` holds, so that no stage is negative and the sum is kept)."""
        wall_s, cpu_s = min(max(wall_s, 0.0), self.wall_s[whole]), min(max(cpu_s, 0.0), self.cpu_s[whole])
        self.wall_s[whole] -= wall_s
        self.cpu_s[whole] -= cpu_s
        self.wall_s[part] = self.wall_s.get(part, 0.0) + wall_s
        self.cpu_s[part] = self.cpu_s.get(part, 0.0) + cpu_s

    def elapsed(self) -> tuple[float, float]:
        """(wall, CPU) seconds since the start."""
        return self._now() - self.start_wall, process_cpu_seconds() - self.start_cpu

    def as_dict(self, digits: int = 4) -> dict[str, dict[str, float]]:
        return {name: {"wall_s": round(self.wall_s[name], digits), "cpu_s": round(self.cpu_s[name], digits)}
                for name in self.wall_s}
