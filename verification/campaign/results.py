"""The campaign table: checkpointed Parquet chunks, de-duplicated by sample.

Layout of a campaign directory ``DIR``::

    DIR/campaign.json          the spec's digest and size (what --resume checks)
    DIR/spec.toml              the spec as given
    DIR/chunks/*.parquet       one file per finished task (written as results arrive)
    DIR/results.parquet        every sample exactly once, sorted by sample
    DIR/report.md, figures/    the report

Dask runs a task at least once, and a resumed campaign may rerun a chunk that was written
just before an interruption, so rows are de-duplicated by ``sample`` (the first row read
wins; rows of one sample are identical in every column but ``wall_time``).
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from cpmodel.errors import InvalidParameterError
from cpmodel.parameters import parameter
from verification.campaign.spec import PUSH_FIELDS, CampaignSpec

__all__ = [
    "OUTCOME_COLUMNS",
    "done_samples",
    "prepare_directory",
    "read_chunks",
    "schema",
    "write_chunk",
    "write_results",
]

#: Outcome columns after ``sample`` and the varied quantities.
OUTCOME_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("fell", pa.bool_()), ("fall_time", pa.float64()), ("max_cp_error", pa.float64()),
    ("final_com_error", pa.float64()), ("min_zmp_margin", pa.float64()),
    ("error", pa.string()), ("wall_time", pa.float64()),
)  # fmt: skip


def _type_of(name: str) -> pa.DataType:
    if name in PUSH_FIELDS:
        return pa.float64()
    p = parameter(name.split(".", 1)[1] if name.startswith("plant.") else name)
    return {"Real": pa.float64(), "Boolean": pa.bool_(), "String": pa.string()}.get(
        p.type, pa.int64())


def schema(spec: CampaignSpec) -> pa.Schema:
    """``sample``, every varied NAME, then :data:`OUTCOME_COLUMNS`."""
    cols = [("sample", pa.int64())] + [(n, _type_of(n)) for n in spec.varied]
    return pa.schema(cols + list(OUTCOME_COLUMNS))


def write_chunk(out: Path, spec: CampaignSpec, rows: list[dict[str, Any]]) -> Path:
    """Write one finished task's rows as ``chunks/<first sample>-<uuid>.parquet`` (atomic)."""
    chunks = out / "chunks"
    chunks.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist(rows, schema=schema(spec))
    first = min(r["sample"] for r in rows)
    path = chunks / f"{first:09d}-{uuid.uuid4().hex[:8]}.parquet"
    tmp = path.with_suffix(".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_chunks(out: Path, spec: CampaignSpec) -> pa.Table:
    """Every chunk, de-duplicated by sample and sorted (an empty table if none)."""
    files = sorted((out / "chunks").glob("*.parquet")) if (out / "chunks").is_dir() else []
    sch = schema(spec)
    if not files:
        return sch.empty_table()
    table = pa.concat_tables([pq.read_table(f, schema=sch) for f in files])
    samples = table.column("sample").to_numpy()
    _, first = np.unique(samples, return_index=True)  # sorted by sample, first occurrence
    return table.take(pa.array(first))


def done_samples(out: Path, spec: CampaignSpec) -> set[int]:
    """Samples that have a row already."""
    return set(read_chunks(out, spec).column("sample").to_pylist())


def prepare_directory(out: Path, spec: CampaignSpec, *, resume: bool) -> None:
    """Create ``out`` for ``spec``, or check it holds the same campaign when resuming.

    Raises
    ------
    InvalidParameterError
        ``out`` holds another campaign, or a campaign without ``--resume``.
    """
    meta = out / "campaign.json"
    if meta.exists():
        old = json.loads(meta.read_text())
        if old.get("digest") != spec.digest:
            raise InvalidParameterError("--out", str(out), "a new directory or one of the same "
                                        "spec", "it holds another campaign")  # fmt: skip
        if not resume:
            raise InvalidParameterError("--out", str(out), "a new directory (or --resume)",
                                        "it holds this campaign already")  # fmt: skip
        return
    out.mkdir(parents=True, exist_ok=True)
    (out / "spec.toml").write_text(spec.source)
    meta.write_text(json.dumps({"digest": spec.digest, "samples": spec.n_samples}, indent=2))


def write_results(out: Path, spec: CampaignSpec) -> pa.Table:
    """``out/results.parquet`` from the chunks (every sample once, sorted); returns it."""
    table = read_chunks(out, spec)
    tmp = out / "results.parquet.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, out / "results.parquet")
    return table
