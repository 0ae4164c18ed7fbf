"""numpy reads what `asv scenario` and `asv dataset` write: shapes, dtypes, ranges, masks.

usage: check_dataset.py SCENARIO.npy DATASET_DIR
"""

import json
import sys
from pathlib import Path

import numpy as np


def main():
    field = np.load(sys.argv[1])
    assert field.shape == (100, 100) and field.dtype == np.float32, (field.shape, field.dtype)
    assert field.min() >= 0.0 and abs(field.max() - 1.0) < 1e-6, (field.min(), field.max())

    d = Path(sys.argv[2])
    meta = json.loads((d / "meta.json").read_text())
    fields, masks = np.load(d / "fields.npy"), np.load(d / "masks.npy")
    seeds, water = np.load(d / "seeds.npy"), np.load(d / "water.npy")
    n, k = meta["count"], meta["masks_per_field"]
    assert fields.shape == (n, 100, 100) and fields.dtype == np.float32
    assert masks.shape == (n, k, 100, 100) and masks.dtype == np.uint8
    assert seeds.shape == (n,) and seeds.dtype == np.uint64
    assert water.shape == (100, 100) and water.dtype == np.uint8
    assert list(seeds) == list(range(meta["first_seed"], meta["first_seed"] + n))
    assert set(np.unique(masks)) <= {0, 1}
    coverage = masks.reshape(n, k, -1).sum(-1) / water.sum()
    lo, hi = meta["coverage_min"], meta["coverage_max"]
    assert (coverage >= lo - 1e-3).all() and (coverage <= hi + 1e-3).all(), coverage
    assert ((masks == 0) | (water[None, None] == 1)).all(), "a mask observes land"
    assert (fields.reshape(n, -1).max(-1) > 0.999).all() and fields.min() >= 0.0
    print(f"ok: field {field.shape}, dataset {n} x {k} masks, coverage {coverage.min():.3f}-{coverage.max():.3f}")


if __name__ == "__main__":
    main()
