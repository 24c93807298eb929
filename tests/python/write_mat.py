"""Writes a MATLAB file as the lab's DataLogTest tool saves one, from a station CSV export.

    write_mat.py OUT.mat CSV [CSV ...] --second u|r [--pad N] [--names data|numbered]

One struct per CSV: `data` (or `data_01`, `data_02`, ... with --names numbered), holding
`time` (1xN, s, from 0.01 in steps of 0.01), `signals` (a 2x1 cell: the speeds w1;w2, then the
second pair: the voltages u1;u2 or the references r1;r2), `size` and `sampleIndex`. The buffers
are preallocated to N (100 000 by default) and NaN after the run, as the lab's are. Written
with SciPy's savemat, compressed: an independent writer, not the station's.
"""
import argparse
import csv

import numpy as np
import scipy.io as sio


def struct_of(path, second, pad):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    n = len(rows)
    assert n <= pad, f"{n} samples do not fit a {pad}-sample buffer"
    col = lambda name: np.array([float(r[name]) for r in rows])
    time = np.full((1, pad), np.nan)
    time[0, :n] = np.arange(1, n + 1) * 0.01
    speeds = np.full((2, pad), np.nan)
    speeds[0, :n], speeds[1, :n] = col("speed1_rad_s"), col("speed2_rad_s")
    other = np.full((2, pad), np.nan)
    names = ("voltage1_v", "voltage2_v") if second == "u" else ("reference1_rad_s", "reference2_rad_s")
    other[0, :n], other[1, :n] = col(names[0]), col(names[1])
    signals = np.empty((2, 1), dtype=object)
    signals[0, 0], signals[1, 0] = speeds, other
    index = np.full((1, pad), np.nan)
    index[0, :n] = np.arange(1, n + 1)
    return {"time": time, "signals": signals, "size": np.array([[2.0, 2.0]]), "sampleIndex": index}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("csv", nargs="+")
    p.add_argument("--second", choices=["u", "r"], required=True)
    p.add_argument("--pad", type=int, default=100_000)
    p.add_argument("--names", choices=["data", "numbered"], default="data")
    a = p.parse_args()
    if a.names == "data":
        assert len(a.csv) == 1, "one CSV per plain `data` file"
        variables = {"data": struct_of(a.csv[0], a.second, a.pad)}
    else:
        variables = {f"data_{i + 1:02d}": struct_of(c, a.second, a.pad) for i, c in enumerate(a.csv)}
    sio.savemat(a.out, variables, do_compression=True)


if __name__ == "__main__":
    main()
