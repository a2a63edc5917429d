"""The runs of a sweep as one Parquet file (pyarrow): one row per run, one column per input and
figure; the sweep's settings in the file's metadata (key ``coopgen.sweep``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..errors import InputError


def write_parquet(rows: list[dict[str, Any]], path: Path, settings: dict[str, Any], system: str) -> Path:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise InputError(
            "coopgen sweep writes Parquet through pyarrow: pip install 'coopgen[sweep]'"
        ) from None
    columns: dict[str, list[Any]] = {}
    for row in rows:  # every row has the same keys but a failed run's gains; missing cells are null
        for key in row:
            columns.setdefault(key, [])
    table = pa.table({key: [row.get(key) for row in rows] for key in columns})
    meta = {"coopgen.sweep": json.dumps(settings | {"system": system})}
    table = table.replace_schema_metadata(meta)
    pq.write_table(table, path)
    return path


def read_parquet(path: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(rows, settings) of a sweep's file."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = table.schema.metadata or {}
    settings = json.loads(meta.get(b"coopgen.sweep", b"{}"))
    return table.to_pylist(), settings
