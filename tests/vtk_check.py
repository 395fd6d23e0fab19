#!/usr/bin/env python3
"""Checks crumble's VTK XML PolyData (.vtp) exports, ASCII or raw binary
appended data (header_type UInt64), with the standard library and numpy.

  vtk_check.py FILE.vtp N                   N points, every array whole
  vtk_check.py FILE.vtp N --csv FRAME.csv   ... and every point array equal
                                            to the CSV export's columns
  vtk_check.py FILE.vtp N --contacts C.csv  a contacts .vtp: one line per
                                            row of the contacts CSV export,
                                            between the right centres
  vtk_check.py FILE.vtp N --cells K         K cells (walls, membrane)
"""
import argparse
import csv
import xml.etree.ElementTree as ET

import numpy as np

DTYPES = {"Float64": "<f8", "Float32": "<f4", "Int64": "<i8", "UInt64": "<u8",
          "Int32": "<i4", "UInt32": "<u4", "UInt8": "u1"}


def read_vtp(path):
    """(root element, {section/name: array of shape (tuples, components)})"""
    data = open(path, "rb").read()
    marker = b'<AppendedData encoding="raw">'
    at = data.find(marker)
    if at >= 0:
        # Binary bytes are no XML: parse what comes before, closed by hand.
        xml = data[:at] + b"</VTKFile>"
        blob_start = data.index(b"_", at + len(marker)) + 1
    else:
        xml, blob_start = data, None
    root = ET.fromstring(xml)
    assert root.tag == "VTKFile" and root.get("type") == "PolyData", "not PolyData"
    assert root.get("byte_order") == "LittleEndian"
    header = "<u8" if root.get("header_type") == "UInt64" else "<u4"
    arrays = {}
    piece = root.find("PolyData/Piece")
    for section in piece:
        for array in section.iter("DataArray"):
            dtype = np.dtype(DTYPES[array.get("type")])
            comps = int(array.get("NumberOfComponents", "1"))
            if array.get("format") == "appended":
                assert blob_start is not None, "appended array without AppendedData"
                start = blob_start + int(array.get("offset"))
                nbytes = int(np.frombuffer(data, header, 1, start)[0])
                hsize = np.dtype(header).itemsize
                assert nbytes % dtype.itemsize == 0, f"{array.get('Name')}: {nbytes} bytes"
                values = np.frombuffer(data, dtype, nbytes // dtype.itemsize, start + hsize)
            else:
                assert array.get("format") == "ascii", array.get("format")
                values = np.array((array.text or "").split(), dtype=dtype)
            assert values.size % comps == 0, f"{array.get('Name')}: {values.size} values"
            arrays[f"{section.tag}/{array.get('Name')}"] = values.reshape(-1, comps)
    return root, piece, arrays


def column(rows, name, kind=float):
    return np.array([kind(r[name]) if r[name] != "" else -1 for r in rows])


def check_against_csv(arrays, path):
    rows = list(csv.DictReader(open(path)))
    header = rows[0].keys()
    pd = lambda name: arrays["PointData/" + name]
    points = arrays["Points/Points"]
    for k, axis in enumerate("xyz"):
        assert np.array_equal(points[:, k], column(rows, axis)), f"{axis} differs"
    assert np.array_equal(pd("radius")[:, 0], column(rows, "radius")), "radius differs"
    for name in ("id", "parent", "generation"):
        assert np.array_equal(pd(name)[:, 0], column(rows, name, int)), f"{name} differs"
    groups = {"velocity": ["vx", "vy", "vz"], "spin": ["wx", "wy", "wz"],
              # ParaView's order for a symmetric tensor: XX YY ZZ XY YZ XZ
              "stress": ["sxx", "syy", "szz", "sxy", "syz", "sxz"],
              "q": ["q"], "strength": ["strength"]}
    checked = []
    for name, cols in groups.items():
        if cols[0] not in header:
            assert "PointData/" + name not in arrays, f"{name} written but not recorded"
            continue
        want = np.stack([column(rows, c) for c in cols], axis=1)
        assert np.array_equal(pd(name), want), f"{name} differs from the CSV"
        checked.append(name)
    return f"equal to {path} ({', '.join(['x y z', 'radius', 'id', 'parent', 'generation'] + checked)})"


def check_contacts(piece, arrays, path):
    rows = list(csv.DictReader(open(path)))
    lines = int(piece.get("NumberOfLines"))
    assert lines == len(rows), f"{lines} lines, the CSV has {len(rows)} contacts"
    conn = arrays["Lines/connectivity"][:, 0]
    offsets = arrays["Lines/offsets"][:, 0]
    assert np.array_equal(offsets, 2 * np.arange(1, lines + 1)), "a line is not two points"
    ids = arrays["PointData/id"][:, 0]
    assert np.array_equal(ids[conn[0::2]], column(rows, "a", int)), "line starts differ from a"
    assert np.array_equal(ids[conn[1::2]], column(rows, "b", int)), "line ends differ from b"
    fn = arrays["CellData/normal_force"][:, 0]
    assert np.array_equal(fn, column(rows, "fn")), "normal_force differs from fn"
    ft = arrays["CellData/tangential_force"]
    for k, c in enumerate(["ftx", "fty", "ftz"]):
        assert np.array_equal(ft[:, k], column(rows, c)), f"{c} differs"
    return f"{lines} contact lines equal to {path}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("vtp")
    ap.add_argument("points", type=int)
    ap.add_argument("--csv")
    ap.add_argument("--contacts")
    ap.add_argument("--cells", type=int)
    a = ap.parse_args()
    root, piece, arrays = read_vtp(a.vtp)
    points = int(piece.get("NumberOfPoints"))
    assert points == a.points, f"{points} points, expected {a.points}"
    assert arrays["Points/Points"].shape == (points, 3), "points are not x y z triples"
    for key, values in arrays.items():
        section = key.split("/")[0]
        if section == "PointData":
            assert len(values) == points, f"{key}: {len(values)} tuples for {points} points"
    for section, count in (("Verts", "NumberOfVerts"), ("Lines", "NumberOfLines"),
                           ("Polys", "NumberOfPolys")):
        cells = int(piece.get(count, "0"))
        if cells:
            offsets = arrays[f"{section}/offsets"][:, 0]
            conn = arrays[f"{section}/connectivity"][:, 0]
            assert len(offsets) == cells and offsets[-1] == len(conn), f"{section} malformed"
            assert conn.min() >= 0 and conn.max() < points, f"{section}: a point out of range"
    cells = sum(int(piece.get(c, "0")) for c in ("NumberOfVerts", "NumberOfLines",
                                                 "NumberOfPolys"))
    for key, values in arrays.items():
        if key.startswith("CellData/"):
            assert len(values) == cells, f"{key}: {len(values)} tuples for {cells} cells"
    if int(piece.get("NumberOfVerts", "0")):
        missing = {"radius", "id", "parent", "generation"} - {
            k.split("/")[1] for k in arrays if k.startswith("PointData/")}
        assert not missing, f"missing point arrays {missing}"
    if a.cells is not None:
        assert cells == a.cells, f"{cells} cells, expected {a.cells}"
    said = f"{a.vtp}: {points} points, {cells} cells, arrays {sorted(arrays)}"
    if "PointData/stress" in arrays:
        stress = piece.find("PointData/DataArray[@Name='stress']")
        names = [stress.get(f"ComponentName{k}") for k in range(6)]
        assert names == ["XX", "YY", "ZZ", "XY", "YZ", "XZ"], f"stress components {names}"
    if a.csv:
        said += "; " + check_against_csv(arrays, a.csv)
    if a.contacts:
        said += "; " + check_contacts(piece, arrays, a.contacts)
    print(said)


if __name__ == "__main__":
    main()
