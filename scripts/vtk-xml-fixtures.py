"""Writes tests/fixtures/vtk-xml: XML VTK point files written by VTK's own writers (the
`vtk` wheel, 9.x), each holding the same 300 seeded points, and points.csv with those points
as written (shortest round-trip text). The reader's tests read every file back and compare.

    pip install vtk numpy
    python3 scripts/vtk-xml-fixtures.py tests/fixtures/vtk-xml
"""

import sys
from pathlib import Path

import numpy as np
import vtk
from vtk.util.numpy_support import numpy_to_vtk

folder = Path(sys.argv[1])
folder.mkdir(parents=True, exist_ok=True)
points = np.random.default_rng(2026).random((300, 3)) * [2.0, 1.0, 0.5] - [1.0, 0.0, 0.25]
with open(folder / "points.csv", "w") as out:
    out.write("x,y,z\n")
    for p in points:
        out.write(",".join(repr(float(v)) for v in p) + "\n")


def dataset(kind, dtype):
    vtk_points = vtk.vtkPoints()
    vtk_points.SetData(numpy_to_vtk(points.astype(dtype), deep=True))
    data = vtk.vtkUnstructuredGrid() if kind == "vtu" else vtk.vtkPolyData()
    data.SetPoints(vtk_points)
    # A point-data array beside the points, as simulation output has.
    velocity = numpy_to_vtk(np.ones((300, 3)), deep=True)
    velocity.SetName("velocity")
    data.GetPointData().AddArray(velocity)
    return data


def write(name, kind, dtype, mode, encode=False, header64=False, big_endian=False,
          pieces=1, compress=None, block_size=None):
    writer = (vtk.vtkXMLUnstructuredGridWriter() if kind == "vtu"
              else vtk.vtkXMLPolyDataWriter())
    writer.SetFileName(str(folder / name))
    writer.SetInputData(dataset(kind, dtype))
    writer.SetDataMode({"ascii": 0, "binary": 1, "appended": 2}[mode])
    writer.SetEncodeAppendedData(encode)
    if compress is None:
        writer.SetCompressorTypeToNone()
    elif compress == "lz4":
        writer.SetCompressorTypeToLZ4()
    else:
        writer.SetCompressorTypeToZLib()
    if block_size is not None:
        # Uncompressed bytes a zlib block holds (VTK's default is 32768, more than 300 points).
        writer.SetBlockSize(block_size)
    if header64:
        writer.SetHeaderTypeToUInt64()
    if big_endian:
        writer.SetByteOrderToBigEndian()
    writer.SetNumberOfPieces(pieces)
    writer.Write()


write("ascii-f64.vtu", "vtu", np.float64, "ascii")
write("binary-f32.vtu", "vtu", np.float32, "binary")
write("binary-f64-header64-big-endian.vtu", "vtu", np.float64, "binary", header64=True,
      big_endian=True)
write("appended-raw-f64.vtu", "vtu", np.float64, "appended")
write("appended-base64-f32.vtu", "vtu", np.float32, "appended", encode=True)
write("appended-raw-f32.vtp", "vtp", np.float32, "appended")
write("ascii-f64-three-pieces.vtp", "vtp", np.float64, "ascii", pieces=3)
write("zlib.vtu", "vtu", np.float64, "binary", compress="zlib")
write("zlib-appended-raw-f32-blocks.vtu", "vtu", np.float32, "appended", compress="zlib",
      block_size=1000)
write("zlib-appended-base64-f64-header64-big-endian-blocks.vtp", "vtp", np.float64, "appended",
      encode=True, header64=True, big_endian=True, compress="zlib", block_size=2400)
write("zlib-binary-f64-three-pieces-blocks.vtu", "vtu", np.float64, "binary", pieces=3,
      compress="zlib", block_size=512)
write("lz4.vtu", "vtu", np.float64, "binary", compress="lz4")
