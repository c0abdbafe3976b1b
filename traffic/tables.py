"""Study tables people can load: CSV files, and pandas DataFrames when pandas is installed."""

from __future__ import annotations

import csv
import dataclasses
import pathlib
from typing import Sequence

from sampledata.errors import InvalidValueError

__all__ = ["write_csv", "to_frame"]


def _records(rows: Sequence) -> list[dict]:
    if not rows:
        raise InvalidValueError("rows must be a non-empty sequence of study rows")
    if not all(dataclasses.is_dataclass(r) for r in rows):
        raise InvalidValueError("rows must be study rows (dataclasses)")
    return [{k: (" ".join(map(repr, v)) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(r).items()}
            for r in rows]


def write_csv(rows: Sequence, path) -> pathlib.Path:
    """Write study rows as CSV, one column per field (tuples as space-separated numbers).

    Parameters
    ----------
    rows : sequence of study rows
    path : path

    Returns
    -------
    pathlib.Path
    """
    records = _records(rows)
    path = pathlib.Path(path)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(records[0]))
        writer.writeheader()
        writer.writerows(records)
    return path


def to_frame(rows: Sequence):
    """Study rows as a pandas DataFrame (pandas is optional).

    Parameters
    ----------
    rows : sequence of study rows

    Returns
    -------
    pandas.DataFrame
    """
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("to_frame needs pandas (pip install pandas); write_csv works without it") from None
    return pd.DataFrame([dataclasses.asdict(r) for r in rows])
