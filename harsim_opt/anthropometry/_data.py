"""Lazy readers of the reference tables shipped in ``anthropometry/data/``.

The CSVs are copies, unchanged, of ``shared/reference/data`` and
``shared/reference/harsim`` (each row keeps its ``source`` and ``verification``
columns); ``limb_rom_supplement.csv`` was added here in the same format. Nothing is
read at import time; each table is parsed once, on first use.
"""

from __future__ import annotations

import functools
import io
from importlib import resources

import pandas as pd

#: The files this package reads, without the ``.csv`` suffix.
TABLES: tuple[str, ...] = (
    "stature_mass_percentiles",
    "trunk_slices",
    "segment_inertia_deleva",
    "segment_lengths",
    "ansur_summary",
    "spine_geometry",
    "spine_rom",
    "limb_rom",
    "limb_rom_supplement",
    "table1_vertebra_geometry",
)


@functools.cache
def _parsed(name: str) -> pd.DataFrame:
    text = resources.files(__package__).joinpath("data", f"{name}.csv").read_text("utf-8")
    # Table 1 carries its provenance in leading '#' lines; the others have none.
    return pd.read_csv(io.StringIO(text), comment="#" if name.startswith("table1") else None)


def table(name: str) -> pd.DataFrame:
    """One reference table as a fresh DataFrame (a copy: callers may modify it).

    Parameters
    ----------
    name : str
        File name without ``.csv``, one of :data:`TABLES`.
    """
    if name not in TABLES:
        raise KeyError(f"unknown reference table {name!r}; known: {', '.join(TABLES)}")
    return _parsed(name).copy()
