"""The sweep store: DIR/sweep.json (the grid and its digest) and the Parquet dataset DIR/runs/,
one row per run (:func:`row`: its id, every parameter, the metrics, the static fit, the
estimate of each generation), one part file per finished task, written whole by the driver."""
from __future__ import annotations

import hashlib
import json
import os
import time
import uuid
from pathlib import Path

from ..core import params

#: the store's format; a folder written by another version is refused
FORMAT = 3
#: summary metrics stored per run (summary.json's keys), then the per-generation estimates
METRICS = ("delta_mu", "delta_sigma", "position_error_max", "position_error_rms",
           "force_error_max", "force_error_rms", "delta_mu_fit", "delta_sigma_fit")
#: the static fit of the plant's friction over the run (summary's static_fit), as fit_*
FIT = ("mu", "sigma", "rms")
HISTORY = ("gen_mu", "gen_sigma", "gen_fitness")  # best-fit individual of each generation

class StoreError(params.InputError):
    """A store that is not this grid's whole and only: one line, naming the file."""


def run_id(values: dict) -> str:
    """The id of a run: a hash of its whole parameter set (equal sets, equal ids)."""
    text = json.dumps(values, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def row(values: dict, s: dict) -> dict:
    out = {"run_id": run_id(values), **values}
    out.update({k: float(s[k]) for k in METRICS})
    out.update({f"fit_{k}": float(s["static_fit"][k]) for k in FIT})
    gens = s["generations"]
    out["gen_mu"] = [float(g["mu"]) for g in gens]
    out["gen_sigma"] = [float(g["sigma"]) for g in gens]
    out["gen_fitness"] = [float(g["fitness"]) for g in gens]
    out["stopped"] = int(s.get("stopped", 0))
    out["stop_reason"] = s.get("stop_reason", "")
    out["wall_s"] = float(s["wall_s"])
    return out


def schema():
    import pyarrow as pa
    kinds = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}
    fields = [pa.field("run_id", pa.string())]
    fields += [pa.field(s.name, kinds[s.kind]) for s in params.rows()]
    fields += [pa.field(k, pa.float64()) for k in METRICS]
    fields += [pa.field(f"fit_{k}", pa.float64()) for k in FIT]
    fields += [pa.field(k, pa.list_(pa.float64())) for k in HISTORY]
    fields += [pa.field("stopped", pa.int64()), pa.field("stop_reason", pa.string()),
               pa.field("wall_s", pa.float64())]
    return pa.schema(fields)


class Store:
    """DIR/sweep.json and the Parquet dataset DIR/runs/part-*.parquet.

    sweep.json holds the grid and its ``digest`` (a hash of the grid's description): one
    edited by hand no longer matches it and is refused. Every part file carries the grid's
    digest in its Parquet metadata (``frictionga.grid``) beside its ``run_id`` column; a part of
    another grid, one holding a run that is not of this grid or already in another part, or
    one that cannot be read is refused with one error naming the file: nothing of it is read
    into the results."""

    def __init__(self, out: Path):
        self.out = Path(out)
        self.dir = self.out / "runs"
        self.grid_digest: str | None = None

    @staticmethod
    def digest(spec: dict) -> str:
        return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:20]

    def open(self, grid) -> None:
        """Create the store for ``grid`` (a grid.Grid), or check that the one in DIR is the
        same grid."""
        spec = json.loads(json.dumps(grid.as_json()))
        meta = self.out / "sweep.json"
        if self.out.exists() and not self.out.is_dir():
            raise params.ParameterError(f"--out {self.out} exists and is not a folder")
        if meta.exists():
            old = self.description()
            if old.get("format") != FORMAT:
                raise params.ParameterError(f"{self.out} holds a sweep of store format "
                                       f"{old.get('format')!r}, this version writes {FORMAT}; "
                                       f"nothing changed there; choose a new --out")
            if old != spec:
                raise params.ParameterError(f"{self.out} holds another sweep (its sweep.json differs "
                                       f"from this command's grid); nothing changed there; "
                                       f"choose a new --out or repeat that sweep's command")
        elif self.out.exists() and any(self.out.iterdir()):
            raise params.ParameterError(f"--out {self.out} is a folder with other files and no "
                                   f"sweep.json; choose a new or empty --out")
        self.dir.mkdir(parents=True, exist_ok=True)
        if not meta.exists():
            tmp = meta.with_name(".sweep.json.tmp")
            tmp.write_text(json.dumps({**spec, "digest": self.digest(spec)}, indent=1) + "\n")
            os.replace(tmp, meta)
        self.grid_digest = self.digest(spec)
        for stale in self.dir.glob(".tmp-*"):  # a write a kill interrupted: never renamed
            stale.unlink()

    def description(self) -> dict:
        """sweep.json without its digest, checked against it."""
        meta = self.out / "sweep.json"
        try:
            old = json.loads(meta.read_text())
            digest = old.pop("digest")
        except (OSError, ValueError, KeyError, AttributeError, TypeError) as exc:
            raise StoreError(f"{meta} is not a sweep's description ({type(exc).__name__}: "
                             f"{exc}); choose a new --out") from None
        if digest != self.digest(old):
            raise StoreError(f"{meta} was edited after the sweep wrote it (its digest does not "
                             f"match its content); nothing changed there; choose a new --out")
        return old

    def parts(self) -> list[Path]:
        return sorted(self.dir.glob("part-*.parquet"))

    def _table(self, part: Path, columns=None):
        """A part file's table, its grid checked; StoreError naming the file."""
        import pyarrow.parquet as pq
        try:
            meta = pq.read_metadata(part).metadata or {}
            table = pq.read_table(part, columns=columns)
        except Exception as exc:  # noqa: BLE001 - pyarrow's errors for a damaged file
            raise StoreError(f"{part} cannot be read as a part of the store ({type(exc).__name__}"
                             f": {str(exc).splitlines()[0] if str(exc) else ''}): truncated or "
                             f"not a Parquet file; move it out of {self.dir} and run the "
                             f"same command again (its runs are run again)") from None
        mine = self.grid_digest or self.digest(self.description())
        theirs = meta.get(b"frictionga.grid", b"").decode(errors="replace")
        if theirs != mine:
            raise StoreError(f"{part} is a part of another grid (frictionga.grid "
                             f"{theirs or 'missing'}, this store's is {mine}); move it out of "
                             f"{self.dir}")
        return table

    def done_ids(self, grid_ids: set[str] | None = None) -> set[str]:
        """The run ids stored: each part of this grid, each run in one part only, and (with
        ``grid_ids``) every run one of the grid's."""
        ids: dict[str, Path] = {}
        for part in self.parts():
            col = self._table(part, ["run_id"]).column("run_id").to_pylist()
            for rid in col:
                if rid in ids:
                    raise StoreError(f"{part} repeats run {rid} already in {ids[rid].name}: a "
                                     f"copied part; move one of them out of {self.dir}")
                if grid_ids is not None and rid not in grid_ids:
                    raise StoreError(f"{part} holds run {rid}, which is not a run of this "
                                     f"grid; move it out of {self.dir}")
                ids[rid] = part
        return set(ids)

    def append(self, rows: list[dict]) -> Path:
        """Write one finished task's rows as a new part file (of the grid ``open`` took),
        whole or not at all."""
        import pyarrow as pa
        import pyarrow.parquet as pq
        table = pa.Table.from_pylist(rows, schema=schema().with_metadata(
            {"frictionga.grid": self.grid_digest}))
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.dir / f".tmp-{name}"
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, self.dir / name)
        return self.dir / name

    def read(self) -> list[dict]:
        """Every stored row, in no particular order, after the checks of ``done_ids``."""
        self.done_ids()
        rows: list[dict] = []
        for part in self.parts():
            rows += self._table(part).to_pylist()
        return rows
