"""Reads an astroconv dataset with h5py alone and recomputes its outcome checksum from the
documented byte layout (docs/DATASET.md). Usage: read_dataset_h5py.py FILE EXPECTED_CHECKSUM"""
import sys

import h5py
import numpy as np

FNV_OFFSET = 0xCBF29CE484222325
FNV_PRIME = 0x100000001B3
MASK = (1 << 64) - 1


def fnv1a64(data: bytes, h: int = FNV_OFFSET) -> int:
    for byte in data:
        h = ((h ^ byte) * FNV_PRIME) & MASK
    return h


def main() -> int:
    path, expected = sys.argv[1], sys.argv[2]
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == b"astroconv-dataset", f.attrs["format"]
        assert int(f.attrs["format_version"]) == 1
        runs, robots = int(f.attrs["runs"]), int(f.attrs["robots"])
        targets = f["runs/targets_mm"][...]
        parity = f["runs/parity"][...]
        converged = f["runs/converged"][...]
        done = f["runs/done"][...]
        assert targets.shape == (runs, robots, 2) and parity.shape == (runs, robots)
        assert done.all()
        assert f["layout/base_mm"].shape == (robots, 2)
        total = FNV_OFFSET
        for r in range(runs):
            h = fnv1a64(targets[r].astype("<f8").tobytes())
            h = fnv1a64(parity[r].astype(np.uint8).tobytes(), h)
            h = fnv1a64(converged[r].astype(np.uint8).tobytes(), h)
            total = fnv1a64(h.to_bytes(8, "little"), total)
        got = f"{total:016x}"
    if got != expected:
        print(f"outcome checksum {got}, expected {expected}")
        return 1
    print(f"h5py: {runs} runs x {robots} robots, outcome checksum {got}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
