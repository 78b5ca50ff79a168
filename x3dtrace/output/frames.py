"""One rendered frame of a sequence, as the local pool and the cluster return it."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class RenderedFrame:
    k: int
    time: float
    image: np.ndarray | None          # (h, w, 3|4) uint8, or None once written to a file
    timings: dict
    warnings: list                    # (category, message) raised while rendering it
