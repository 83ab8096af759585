"""Published guidance for standing work-surface height, relative to standing elbow height.

For checks beside the optimiser, not as targets (``reference/validation.md``):

- Pheasant S, Haslegrave CM. *Bodyspace: anthropometry, ergonomics and the design of
  work*, 3rd ed. Boca Raton: CRC Press / Taylor & Francis, 2006: precision work 5-10 cm
  above elbow height, light work 5-10 cm below, heavy work 10-25 cm below.
- Grandjean E. *Fitting the task to the man* (1979): light work 10-15 cm below elbow
  height, heavy work 15-40 cm below.

Offsets in m, positive above the elbow.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

CITATIONS = {
    "Bodyspace": ("Pheasant S, Haslegrave CM. Bodyspace: anthropometry, ergonomics and the "
                  "design of work, 3rd ed. CRC Press / Taylor & Francis, 2006."),
    "Grandjean": "Grandjean E. Fitting the task to the man. Taylor & Francis, 1979.",
}


@dataclass(frozen=True)
class Band:
    """Recommended work-surface height band: ``low_m`` .. ``high_m`` relative to the
    standing elbow height, m (positive above)."""

    source: str
    work: str
    low_m: float
    high_m: float

    def absolute(self, elbow_height_m: float) -> tuple[float, float]:
        """The band in m above the floor for a person of this elbow height."""
        return elbow_height_m + self.low_m, elbow_height_m + self.high_m

    def describe(self) -> str:
        def cm(x):
            return f"{abs(x) * 100:.0f}"
        where = "above" if self.low_m > 0 else "below"
        lo, hi = sorted((abs(self.low_m), abs(self.high_m)))
        return f"{self.source}, {self.work} work: {cm(lo)}-{cm(hi)} cm {where} elbow height"


BANDS: tuple[Band, ...] = (
    Band("Bodyspace", "precision", 0.05, 0.10),
    Band("Bodyspace", "light", -0.10, -0.05),
    Band("Bodyspace", "heavy", -0.25, -0.10),
    Band("Grandjean", "light", -0.15, -0.10),
    Band("Grandjean", "heavy", -0.40, -0.15),
)


def bands(work: Sequence[str] = ()) -> tuple[Band, ...]:
    """The bands for the given kinds of work (all of them if none is given)."""
    return tuple(b for b in BANDS if not work or b.work in work)


def check(height_m: float, elbow_height_m: float, work: Sequence[str] = ()) -> list[dict]:
    """Where a work-surface height stands against each band for one person.

    Each entry: ``source, work, low_m, high_m`` (absolute, m), ``inside`` (bool) and
    ``offset_m`` (height minus elbow height).
    """
    out = []
    for b in bands(work):
        lo, hi = b.absolute(elbow_height_m)
        out.append({"source": b.source, "work": b.work, "low_m": lo, "high_m": hi,
                    "inside": lo - 1e-9 <= height_m <= hi + 1e-9,
                    "offset_m": height_m - elbow_height_m})
    return out
