"""A run's results: named columns (``sim.columns.COLUMNS``) and metadata, and their files.

``NAME.csv`` has the columns, units and meanings of the authors' reference file in the paper's
frame (z = 0 at mean sea level); ``NAME.json`` the scenario, parameters, seed, package version
and how the run ended, and (written by ``save``) the CSV's rows, last time and SHA-256, so that
``load`` detects a CSV that is not the one its JSON describes. ``to_npz`` writes both into one
NumPy archive.

Every file is written atomically (``io.atomic``): into a temporary file beside it, then renamed
over it, with SIGINT, SIGTERM and SIGHUP held back meanwhile (they act once the files are in
place; SIGKILL cannot be held, and a kill between the two renames leaves a new CSV that its old
JSON does not describe, which ``load`` reports). A full disk, an interruption or a kill
therefore leaves either the previous complete result or the new one, never a cut file under the
real name; ``save`` checks both places first, renames the CSV first and the JSON last.
"""
from __future__ import annotations

import csv
import hashlib
import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from ..errors import OutputError, ResultsFileError
from ..sim.columns import COLUMNS
from .atomic import check_file, check_files, check_folder, commit, held_signals, temporary, write_text

__all__ = ["NAME", "RunResult", "check_file", "check_files", "check_folder", "check_name", "read_table",
           "result_paths", "write_text"]

NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
"""A name that becomes a file name: letters, digits, _ and -, starting with a letter or digit."""


def check_name(name: object, where: str = "name") -> str:
    """name if it is an identifier (``NAME``), else OutputError naming ``where``."""
    if not (isinstance(name, str) and NAME.fullmatch(name)):
        raise OutputError(f"{where}: expected an identifier (letters, digits, _ and -, starting with a letter or "
                          f"digit, at most 64 characters: it names the results files), got {name!r}")
    return name


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


FILE_KEYS = ("rows", "t_end", "csv_sha256", "npz_sha256")
"""What ``save`` adds to NAME.json about its CSV and NPZ (``load`` checks and drops them)."""


@dataclass
class RunResult:
    """One run: ``columns`` by name (``result["u_b"]``), ``meta`` as written to NAME.json, and ``arrays``
    beyond the table (a lumped tether's ``line``: its polyline per row, shape (rows, 3, N + 1)), written to
    NAME_tether.npz."""
    columns: dict[str, np.ndarray]
    meta: dict
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.meta["scenario"]

    @property
    def status(self) -> str:
        return self.meta["status"]

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    def __getitem__(self, key: str) -> np.ndarray:
        return self.columns[key]

    def _write_csv(self, fh: IO) -> None:
        """The header and one line per row, every number as %.6g, lines ended by CRLF (``csv``'s dialect, which
        reads it back): one format of the whole table (C1: 5000 rows in 30 ms; 34 ms a row at a time, 0.17 s value
        by value)."""
        keys = list(self.columns)
        table = np.column_stack([self.columns[k] for k in keys])
        fh.write(",".join(keys) + "\r\n")
        fh.write((",".join(["%.6g"] * len(keys)) + "\r\n") * len(table) % tuple(table.ravel().tolist()))

    def _meta_text(self, meta: dict) -> str:
        return json.dumps(meta, indent=1) + "\n"

    def to_csv(self, path: str | Path) -> Path:
        path = check_file(path)
        with held_signals():
            commit([(temporary(path, self._write_csv), path)])
        return path

    def to_json(self, path: str | Path) -> Path:
        path = check_file(path)
        with held_signals():
            commit([(temporary(path, lambda fh: fh.write(self._meta_text(self.meta))), path)])
        return path

    def to_npz(self, path: str | Path) -> Path:
        path = check_file(path)
        write = lambda fh: np.savez_compressed(fh, meta=json.dumps(self.meta), **self.columns)   # noqa: E731
        with held_signals():
            commit([(temporary(path, write, binary=True), path)])
        return path

    def save(self, folder: str | Path) -> Path:
        """NAME.csv, then NAME.json (with the CSV's ``rows``, ``t_end`` and ``csv_sha256``), into
        ``folder``; returns the CSV path."""
        folder = check_folder(folder)
        csv_path, json_path = result_paths(folder, check_name(self.name, "scenario name"))
        npz_path = arrays_path(folder, self.name)
        check_files((csv_path, json_path, *((npz_path,) if self.arrays else ())))    # every place, first
        t = self.columns.get("t", ())
        with held_signals():
            tmps = []
            try:
                if self.arrays:
                    tmps.append((temporary(npz_path, lambda fh: np.savez_compressed(fh, **self.arrays), binary=True),
                                 npz_path))
                tmps.append((temporary(csv_path, self._write_csv), csv_path))
                meta = {**self.meta, "rows": len(t), "t_end": float(f"{t[-1]:.6g}") if len(t) else None,
                        "csv_sha256": _sha256(tmps[-1][0]),
                        **({"npz_sha256": _sha256(tmps[0][0])} if self.arrays else {})}
                tmps.append((temporary(json_path, lambda fh: fh.write(self._meta_text(meta))), json_path))
            except BaseException:
                for tmp, _ in tmps:
                    tmp.unlink()
                raise
            commit(tmps)
        return csv_path

    @classmethod
    def load(cls, folder: str | Path, name: str, required: Sequence[str] = COLUMNS) -> "RunResult":
        """A run written by ``save``, checked: the columns ``required``, every row's shape and
        numbers, and the rows, last time and hash its JSON records."""
        folder = Path(folder)
        csv_path, json_path = folder / f"{name}.csv", folder / f"{name}.json"
        columns = read_table(csv_path, required)
        try:
            meta = json.loads(json_path.read_text(encoding="utf-8"))
        except OSError as err:
            raise ResultsFileError(f"{json_path}: cannot read: {err.strerror or err}") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise ResultsFileError(f"{json_path}: malformed JSON ({err})") from None
        if not isinstance(meta, dict) or "status" not in meta or "scenario" not in meta:
            raise ResultsFileError(f"{json_path}: not a run's metadata (no 'scenario' and 'status')")
        check_meta(meta, json_path)
        if meta["scenario"] != name:
            raise ResultsFileError(f"{json_path}: records the run of scenario {meta['scenario']!r}, not {name!r} "
                                   "(renamed or copied from another run)")
        rows, t = len(columns["t"]), columns["t"]
        if "rows" in meta and meta["rows"] != rows:
            raise ResultsFileError(f"{csv_path}: {rows} rows, but {json_path.name} records {meta['rows']}: "
                                   "the CSV is not the one its JSON describes (cut or replaced)")
        if meta.get("t_end") is not None and not np.isclose(t[-1], meta["t_end"], rtol=1e-6, atol=0):
            raise ResultsFileError(f"{csv_path}: ends at t = {t[-1]:g} s, but {json_path.name} records "
                                   f"t_end = {meta['t_end']:g} s")
        if "csv_sha256" in meta and meta["csv_sha256"] != _sha256(csv_path):
            raise ResultsFileError(f"{csv_path}: its content differs from the one {json_path.name} records "
                                   "(csv_sha256): edited, cut or replaced")
        arrays = {}
        if "npz_sha256" in meta:
            npz = arrays_path(folder, name)
            if not npz.is_file() or meta["npz_sha256"] != _sha256(npz):
                raise ResultsFileError(f"{npz}: missing, or not the one {json_path.name} records (npz_sha256)")
            with np.load(npz) as data:
                arrays = {k: data[k] for k in data.files}
        return cls(columns, {k: v for k, v in meta.items() if k not in FILE_KEYS}, arrays)


def _real(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


#: what the readers take from a results JSON: each key's test and, in words, what it must be
META: dict[str, tuple[Callable[[object], bool], str]] = {
    "scenario": (lambda v: isinstance(v, str), "a string"), "status": (lambda v: isinstance(v, str), "a string"),
    "rows": (lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0, "a count of rows"),
    "t_end": (lambda v: v is None or _real(v), "a number of seconds (or null)"),
    "csv_sha256": (lambda v: isinstance(v, str) and re.fullmatch(r"[0-9a-f]{64}", v) is not None, "a SHA-256"),
    "npz_sha256": (lambda v: isinstance(v, str) and re.fullmatch(r"[0-9a-f]{64}", v) is not None, "a SHA-256"),
    "parameters": (lambda v: isinstance(v, dict) and all(_real(x) for x in v.values()), "a table of numbers"),
    "excursions": (lambda v: isinstance(v, dict), "a table"), "settings": (lambda v: isinstance(v, dict), "a table"),
    "scenario_file": (lambda v: isinstance(v, dict), "a table"), "switches": (lambda v: isinstance(v, list), "a list"),
    "warnings": (lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v), "a list of strings"),
    "coupling": (lambda v: isinstance(v, str), "a string"), "path": (lambda v: isinstance(v, dict), "a table"),
    "tether": (lambda v: isinstance(v, dict), "a table"),
}


def check_meta(meta: dict, where: Path) -> None:
    """One ResultsFileError naming the file and the key whose value a reader could not use."""
    for key, (ok, what) in META.items():
        if key in meta and not ok(meta[key]):
            raise ResultsFileError(f"{where}: {key} = {json.dumps(meta[key])[:60]} is not {what}")


def result_paths(folder: str | Path, name: str) -> tuple[Path, Path]:
    """NAME.csv and NAME.json in folder."""
    return Path(folder) / f"{name}.csv", Path(folder) / f"{name}.json"


def arrays_path(folder: str | Path, name: str) -> Path:
    """NAME_tether.npz in folder: a run's ``arrays`` (a lumped tether's line)."""
    return Path(folder) / f"{name}_tether.npz"


def read_table(path: str | Path, required: Sequence[str] = ("t",)) -> dict[str, np.ndarray]:
    """The numeric columns of a CSV file with a header, checked: the ``required`` columns are
    there, every row has as many fields as the header, and each is a number. One
    ResultsFileError line names the file, the line and the column otherwise."""
    path = Path(path)
    try:
        with path.open(encoding="utf-8-sig", newline="") as fh:
            rows = [r for r in csv.reader(fh) if r]
    except OSError as err:
        raise ResultsFileError(f"{path}: cannot read: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise ResultsFileError(f"{path}: not UTF-8 text (byte {err.object[err.start]:#04x} at offset {err.start})"
                               ) from None
    except csv.Error as err:
        raise ResultsFileError(f"{path}: malformed CSV ({err})") from None
    if not rows:
        raise ResultsFileError(f"{path}: empty (no header)")
    header = [h.strip() for h in rows[0]]
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise ResultsFileError(f"{path}: column(s) {', '.join(twice)} appear twice in the header")
    missing = [c for c in required if c not in header]
    if missing:
        raise ResultsFileError(f"{path}: missing column(s) {', '.join(missing[:5])}"
                               + (f" and {len(missing) - 5} more" if len(missing) > 5 else ""))
    if len(rows) < 2:
        raise ResultsFileError(f"{path}: no data rows")
    try:
        data = np.array(rows[1:], dtype=float)          # every row whole and numeric: one conversion
        if data.ndim == 2 and data.shape[1] == len(header):
            return {k: data[:, j] for j, k in enumerate(header)}
    except ValueError:
        pass
    data = np.empty((len(rows) - 1, len(header)))      # else the row and column at fault, named
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise ResultsFileError(f"{path}: data row {i + 1} has {len(row)} fields, the header {len(header)} "
                                   "(the file is cut or malformed)")
        try:
            data[i] = [float(v) for v in row]
        except ValueError:
            j = next(j for j, v in enumerate(row) if not _is_number(v))
            raise ResultsFileError(f"{path}: data row {i + 1}, column {header[j]}: {row[j]!r} is not a number"
                                   ) from None
    return {k: data[:, j] for j, k in enumerate(header)}


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
