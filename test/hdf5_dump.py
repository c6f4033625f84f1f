#!/usr/bin/env python3
"""Reads a run exported by `fogrig export --format hdf5` with h5py and prints it as one JSON
document, for test/hdf5_export_e2e_test.cpp to compare with the database: the file's attributes,
the run record, plan and results (parsed JSON), the segment and event tables, and per stream its
attributes, every dataset's values, dtype, storage filters and attributes, and every rate and
temperature channel converted as value = count * lsb (what a user computes). Usage:
hdf5_dump.py FILE.h5 (JSON on stdout); exits non-zero when the file cannot be read.
"""
import json
import sys

import h5py


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def attrs(obj):
    out = {}
    for k, v in obj.attrs.items():
        if isinstance(v, (bytes, str)):
            out[k] = text(v)
        elif hasattr(v, "item"):
            out[k] = v.item()
        else:
            out[k] = v
    return out


def table(ds):
    rows = []
    for rec in ds[()]:
        row = {}
        for name in ds.dtype.names:
            v = rec[name]
            row[name] = text(v) if isinstance(v, (bytes, str)) else v.item()
        rows.append(row)
    return rows


def main(path):
    with h5py.File(path, "r") as f:
        doc = {
            "attrs": attrs(f),
            "record": json.loads(f["run/record"].asstr()[()]),
            "plan": json.loads(f["run/plan"].asstr()[()]),
            "results": json.loads(f["run/results"].asstr()[()]),
            "segments": table(f["segments"]),
            "events": table(f["events"]),
            "streams": {},
        }
        for name, g in f["streams"].items():
            s = {"attrs": attrs(g), "datasets": {}}
            for dname, ds in g.items():
                d = {
                    "dtype": ds.dtype.str,
                    "compression": ds.compression,
                    "shuffle": bool(ds.shuffle),
                    "chunked": ds.chunks is not None,
                    "attrs": attrs(ds),
                    "values": ds[()].tolist(),
                }
                if "lsb" in ds.attrs:
                    d["si"] = (ds[()].astype("float64") * ds.attrs["lsb"]).tolist()
                s["datasets"][dname] = d
            doc["streams"][name] = s
    json.dump(doc, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
