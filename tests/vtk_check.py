#!/usr/bin/env python3
"""Checks that a .vtp file is well-formed VTK XML PolyData with N points,
and that every point array holds N tuples: python3 vtk_check.py FILE.vtp N"""
import sys
import xml.etree.ElementTree as ET

path, want = sys.argv[1], int(sys.argv[2])
root = ET.parse(path).getroot()
assert root.tag == "VTKFile" and root.get("type") == "PolyData", "not PolyData"
piece = root.find("PolyData/Piece")
points = int(piece.get("NumberOfPoints"))
assert points == want, f"{points} points, expected {want}"
xyz = piece.find("Points/DataArray").text.split()
assert len(xyz) == 3 * want, f"{len(xyz)} coordinates for {want} points"
names = set()
for array in piece.find("PointData"):
    comps = int(array.get("NumberOfComponents", "1"))
    values = array.text.split()
    assert len(values) == comps * want, f"{array.get('Name')}: {len(values)} values"
    names.add(array.get("Name"))
missing = {"radius", "id", "generation"} - names
assert not missing, f"missing point arrays {missing}"
print(f"{path}: {points} points, arrays {sorted(names)}")
