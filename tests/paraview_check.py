"""Run by pvpython (tests/paraview_test.sh): ParaView's own readers on
crumble's exports.

  pvpython paraview_check.py FRAME.vtp FRAME.csv SERIES.pvd FRAMES CONTACTS [ASCII.vtp]

Each .vtp given (the binary one, and the same frame as ASCII) is checked.
"""
import csv
import sys

from paraview import servermanager
from paraview.simple import PVDReader, XMLPolyDataReader

vtp, frame_csv, pvd, frames, contacts = sys.argv[1:6]
frames, contacts = int(frames), int(contacts)
rows = list(csv.DictReader(open(frame_csv)))


def check_frame(vtp):
    reader = XMLPolyDataReader(FileName=[vtp])
    reader.UpdatePipeline()
    data = servermanager.Fetch(reader)
    assert data.GetNumberOfPoints() == len(rows), data.GetNumberOfPoints()
    pd = data.GetPointData()
    names = {pd.GetArrayName(k) for k in range(pd.GetNumberOfArrays())}
    want = {"radius", "id", "parent", "generation", "velocity", "spin", "stress", "q", "strength"}
    assert names == want, names
    assert pd.GetScalars().GetName() == "radius"
    stress = pd.GetArray("stress")
    # A symmetric tensor to ParaView: six components, named in its order.
    assert pd.GetTensors() is not None and pd.GetTensors().GetName() == "stress"
    assert [stress.GetComponentName(k) for k in range(6)] == ["XX", "YY", "ZZ", "XY", "YZ", "XZ"]
    for i in (0, len(rows) // 2, len(rows) - 1):
        r = rows[i]
        p = data.GetPoint(i)
        assert p == (float(r["x"]), float(r["y"]), float(r["z"])), (p, r)
        assert pd.GetArray("id").GetValue(i) == int(r["id"])
        assert pd.GetArray("parent").GetValue(i) == -1
        assert pd.GetArray("radius").GetValue(i) == float(r["radius"])
        got = stress.GetTuple6(i)
        assert got == tuple(float(r[c]) for c in ("sxx", "syy", "szz", "sxy", "syz", "sxz")), got
        assert pd.GetArray("velocity").GetTuple3(i) == tuple(float(r[c]) for c in ("vx", "vy", "vz"))


for vtp in [vtp] + sys.argv[6:]:
    check_frame(vtp)

series = PVDReader(FileName=pvd)
series.UpdatePipelineInformation()
times = list(series.TimestepValues)
assert len(times) == frames, times
series.UpdatePipeline(times[-1])
blocks = servermanager.Fetch(series)
assert blocks.GetNumberOfBlocks() == 3, blocks.GetNumberOfBlocks()
# One block per part, named by the .pvd, each holding the part's piece.
names = [blocks.GetMetaData(k).Get(blocks.NAME()) for k in range(3)]
assert names == ["particles", "contacts", "walls"], names
particles, lines, walls = (blocks.GetBlock(k).GetBlock(0) for k in range(3))
assert particles.GetNumberOfPoints() == len(rows)
assert lines.GetNumberOfLines() == contacts, lines.GetNumberOfLines()
assert lines.GetCellData().GetScalars().GetName() == "normal_force"
assert walls.GetNumberOfPolys() == 74, walls.GetNumberOfPolys()
# The platen, the last wall's quad, has moved down onto the grains.
platen = [walls.GetPoint(k)[2] for k in range(148, 152)]
assert len(set(platen)) == 1 and platen[0] < 0.016, platen
print(f"ParaView read {', '.join(sys.argv[6:] + [sys.argv[1]])} and {pvd}: {len(rows)} points, {contacts} contact lines, "
      f"{frames} time steps")
