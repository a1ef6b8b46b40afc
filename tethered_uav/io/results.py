"""A run's results: named columns (``sim.columns.COLUMNS``) and metadata, and their files.

``NAME.csv`` has the columns, units and meanings of the authors' reference file in the paper's
frame (z = 0 at mean sea level); ``NAME.json`` the scenario, parameters, seed, package version
and how the run ended; ``to_npz`` writes both into one NumPy archive.
"""
from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class RunResult:
    """One run: ``columns`` by name (``result["u_b"]``), ``meta`` as written to NAME.json."""
    columns: dict[str, np.ndarray]
    meta: dict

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

    def to_csv(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        keys = list(self.columns)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(keys)
            w.writerows(zip(*([f"{v:.6g}" for v in self.columns[k]] for k in keys)))
        return path

    def to_json(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.meta, indent=1) + "\n")
        return path

    def to_npz(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, meta=json.dumps(self.meta), **self.columns)
        return path

    def save(self, folder: str | Path) -> Path:
        """NAME.csv and NAME.json into ``folder``; returns the CSV path."""
        folder = Path(folder)
        self.to_json(folder / f"{self.name}.json")
        return self.to_csv(folder / f"{self.name}.csv")

    @classmethod
    def load(cls, folder: str | Path, name: str) -> "RunResult":
        """A run written by ``save``."""
        folder = Path(folder)
        with (folder / f"{name}.csv").open() as fh:
            rows = list(csv.reader(fh))
        if len(rows) < 2:
            raise ValueError(f"{folder / name}.csv: no data rows")
        data = np.array(rows[1:], float)
        meta = json.loads((folder / f"{name}.json").read_text())
        return cls({k: data[:, i] for i, k in enumerate(rows[0])}, meta)
