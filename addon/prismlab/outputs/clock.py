"""The CPU clock whose readings prismlab writes beside its wall-clock times (scene.json, bench and soak tables)."""
from __future__ import annotations

import resource


def process_cpu_seconds() -> float:
    """User + system CPU seconds of this process, all threads (Cycles renders on threads inside it)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime
