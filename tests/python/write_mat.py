"""Writes a MATLAB file as the lab's DataLogTest tool saves one, from a station CSV export.

    write_mat.py OUT.mat CSV [CSV ...] --second u|r [--pad N] [--names data|numbered]
    write_mat.py OUT.mat --synthetic lap|line [--name NAME]

One struct per CSV: `data` (or `data_01`, `data_02`, ... with --names numbered), holding
`time` (1xN, s, from 0.01 in steps of 0.01), `signals` (a 2x1 cell: the speeds w1;w2, then the
second pair: the voltages u1;u2 or the references r1;r2), `size` and `sampleIndex`. The buffers
are preallocated to N (100 000 by default) and NaN after the run, as the lab's are. Written
with SciPy's savemat, compressed: an independent writer, not the station's.

--synthetic writes what the lab's line-following files (Lab 4) taught, without a CSV: `lap`,
20 s of a yaw controller's wheel-speed references (a base of 7.5 rad/s each, parted by a
steering term that changes every 20-100 ms, so their sum is 15 on every sample) with the
speeds following them through a first-order lag on the encoder's 0.1636 rad/s lattice; `line`,
the robot held still with the 8-photodiode line byte in the second pair (adjacent lit bits:
12, 24, 28, 56, 96, 112, 224, ..., and a few stray values, as the lab's file has). --name
gives the struct another name, as the lab did (`data_02_FB`).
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


LATTICE = 2 * np.pi / (3840 * 0.01)


def synthetic(kind, pad, seed=7):
    rng = np.random.default_rng(seed)
    n = 2000
    steer = np.zeros(n)
    k = 0
    while k < n:
        # The yaw controller moves the references whenever the line moves under the sensor:
        # on about one sample in six, as on the lab's laps.
        hold = rng.integers(2, 10)
        steer[k : k + hold] = rng.choice([0.0, 0.82, 2.1, 3.3, 4.1, 6.6]) * rng.choice([-1, 1])
        k += hold
    if kind == "lap":
        refs = np.vstack([7.5 + steer, 7.5 - steer])
        speeds = np.zeros((2, n))
        x = np.full(2, 7.5)
        for k in range(n):
            x = x + (refs[:, k] - x) * (0.01 / 0.15)
            speeds[:, k] = np.round(x / LATTICE) * LATTICE
        second = refs
    else:
        lit = np.array([12, 14, 24, 28, 48, 56, 96, 112, 224])
        line = np.zeros(n)
        k = 0
        while k < n:
            hold = rng.integers(20, 200)
            line[k : k + hold] = rng.choice(lit)
            k += hold
        stray = rng.choice(n, 20, replace=False)
        row0 = line.copy()
        row0[stray] = 2.4213036165068514e-41
        second = np.vstack([row0, line])
        speeds = np.zeros((2, n))
    time = np.full((1, pad), np.nan)
    time[0, :n] = 80.5 + np.arange(n) * 0.01
    s = np.full((2, pad), np.nan)
    o = np.full((2, pad), np.nan)
    s[:, :n], o[:, :n] = speeds, second
    signals = np.empty((2, 1), dtype=object)
    signals[0, 0], signals[1, 0] = s, o
    index = np.full((1, pad), np.nan)
    index[0, :n] = np.arange(1, n + 1)
    return {"time": time, "signals": signals, "size": np.array([[2.0, 2.0]]), "sampleIndex": index}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("csv", nargs="*")
    p.add_argument("--second", choices=["u", "r"])
    p.add_argument("--synthetic", choices=["lap", "line"])
    p.add_argument("--name")
    p.add_argument("--pad", type=int, default=100_000)
    p.add_argument("--names", choices=["data", "numbered"], default="data")
    a = p.parse_args()
    if a.synthetic:
        # A struct with another name and a stray variable that is no run, as files carry.
        variables = {a.name or "data": synthetic(a.synthetic, a.pad), "notes": np.array([[1.0, 2.0]])}
    elif a.names == "data":
        assert len(a.csv) == 1, "one CSV per plain `data` file"
        variables = {"data": struct_of(a.csv[0], a.second, a.pad)}
    else:
        variables = {f"data_{i + 1:02d}": struct_of(c, a.second, a.pad) for i, c in enumerate(a.csv)}
    sio.savemat(a.out, variables, do_compression=True)


if __name__ == "__main__":
    main()
