#!/usr/bin/python3
"""An independent hybrid-grid series made by GMSH, in the input format hv-preprocess reads.

hv's other test data comes from hv itself (hv-synth). This one does not: GMSH meshes three
near-body blocks around curved bodies (a hub and two twisted blades), each with a boundary
layer extruded along the surface normals from recombined surface quads (hexahedra from quads,
prisms from the triangles the recombination leaves), pyramids where GMSH joins the layer's
quads to the tetrahedral fill, and tetrahedra out to the block's box. The blocks overlap (the
blade roots lie inside the hub block) and rotate rigidly about +z, one step per --dtheta
degrees. Under them lies a 4-level AMR off-body grid (refinement ratio 2) whose finer patches
follow the blade tips. Everything is written through VTK's own XML writers (python3-vtk9):

    DIR/series.pvd                      the collection: per step three .vtu parts and one .vthb
    DIR/<block>_NNNN.vtu                hub, blade_a, blade_b
    DIR/amr_NNNN.vthb, DIR/amr_NNNN/    the AMR hierarchy and its .vti patches

Point data on the blocks and cell data on the patches carry two scalars, `pressure` and
`vorticity_magnitude`, sampled from one closed form (so both grids agree where they overlap).
The cells are left as GMSH makes them: warped boundary-layer hexahedra over surface quads
with obtuse corners, flat pyramids with warped bases, are what hv must cope with. The only
change is the node order VTK wants for wedges (GMSH's prism runs its bottom triangle the other
way round).

    /usr/bin/python3 scripts/gmsh_turbine.py --size test|small --steps 3 -o DIR [--force]

`test` is about 5K near-body cells (seconds), `small` about 100K (benchmarks). GMSH runs on one
thread, so the same GMSH version gives the same mesh. Needs Debian's gmsh, python3-gmsh and
python3-vtk9 (scripts/deps); run it with the system python.
"""

import argparse
import io
import math
import os
import shutil
import subprocess
import sys
import tempfile

import gmsh
import numpy as np
import vtk
from vtk.util import numpy_support

# --- what each size means -------------------------------------------------------------------
# lc_body: surface mesh size on the bodies; lc_far: at the block's box; layers: cumulative
# boundary-layer heights; amr_cells: level-0 cells per unit length.
SIZES = {
    "test": dict(lc_hub=0.16, lc_blade=0.11, lc_far=0.45, layers=[0.012, 0.03], amr_cells=4),
    "small": dict(lc_hub=0.043, lc_blade=0.029, lc_far=0.12, layers=[0.006, 0.014, 0.025, 0.04],
                  amr_cells=8),
}

HUB_AXES = (0.3, 0.3, 0.6)  # ellipsoid semi-axes
ROOT_R, TIP_R = 0.2, 1.2  # blade span (the root lies inside the hub)
OMEGA_DEG = 10.0  # default rotation per step

GMSH_TO_VTK = {4: 10, 5: 12, 6: 13, 7: 14}  # tetra, hexahedron, prism -> wedge, pyramid
# GMSH's prism has its bottom triangle counter-clockwise seen from the top; VTK's wedge the
# other way, so two pairs swap. The other linear types share VTK's node order.
WEDGE_ORDER = [0, 2, 1, 3, 5, 4]


# --- bodies ---------------------------------------------------------------------------------
# A body is a map from the surface of the cube [-1, 1]^3 to space; GMSH gets the cube's 12
# edges as splines through mapped points and its 6 faces as Coons patches (surface filling),
# so the surfaces are curved and have no degenerate poles.

def hub_map(p):
    p = np.asarray(p, float)
    return p / np.linalg.norm(p) * np.array(HUB_AXES)


def blade_map(p):
    s, t, w = p  # s along the span, (t, w) around the section
    u = (s + 1) / 2
    r = ROOT_R + u * (TIP_R - ROOT_R)
    angle = math.atan2(w, t)
    chord = 0.30 - 0.13 * u
    thickness = 0.075 - 0.035 * u
    # Cambered, pointed-ish section: a thicker leading edge, a thinner trailing edge.
    y = 0.5 * chord * math.cos(angle)
    z = 0.5 * thickness * math.sin(angle) * (1.0 - 0.35 * math.cos(angle)) + 0.012 * math.cos(
        angle) ** 2
    twist = math.radians(38.0 - 28.0 * u)
    y, z = y * math.cos(twist) - z * math.sin(twist), y * math.sin(twist) + z * math.cos(twist)
    return np.array([r, y, z])


CUBE_FACES = [
    ((-1, -1, -1), (-1, 1, -1), (1, 1, -1), (1, -1, -1)),
    ((-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)),
    ((-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1)),
    ((1, -1, -1), (1, 1, -1), (1, 1, 1), (1, -1, 1)),
    ((1, 1, -1), (-1, 1, -1), (-1, 1, 1), (1, 1, 1)),
    ((-1, 1, -1), (-1, -1, -1), (-1, -1, 1), (-1, 1, 1)),
]


def add_body(body_map, lc, samples=10):
    g = gmsh.model.geo
    corners = {}
    for c in {v for face in CUBE_FACES for v in face}:
        corners[c] = g.addPoint(*body_map(c), lc)
    edges = {}

    def edge(a, b):
        if (a, b) in edges:
            return edges[a, b]
        if (b, a) in edges:
            return -edges[b, a]
        pa, pb = np.array(a, float), np.array(b, float)
        ids = [corners[a]]
        for q in range(1, samples):
            ids.append(g.addPoint(*body_map(pa + (pb - pa) * q / samples), lc))
        ids.append(corners[b])
        edges[a, b] = g.addSpline(ids)
        return edges[a, b]

    surfaces = []
    for face in CUBE_FACES:
        loop = g.addCurveLoop([edge(face[i], face[(i + 1) % 4]) for i in range(4)])
        surfaces.append(g.addSurfaceFilling([loop]))
    return surfaces


def add_box(lo, hi, lc):
    g = gmsh.model.geo
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    corners = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
               (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    points = [g.addPoint(*c, lc) for c in corners]
    lines = {}

    def line(a, b):
        if (a, b) in lines:
            return lines[a, b]
        if (b, a) in lines:
            return -lines[b, a]
        lines[a, b] = g.addLine(points[a], points[b])
        return lines[a, b]

    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    return [g.addPlaneSurface([g.addCurveLoop([line(f[i], f[(i + 1) % 4]) for i in range(4)])])
            for f in faces]


def mesh_block(name, body_map, lc_body, lc_far, layers, box_lo, box_hi, quad_algorithm):
    """One near-body block: body, boundary layer, tetrahedral fill to the box. Returns
    (points [n, 3], cells as a list of (vtk_type, node ids))."""
    gmsh.clear()
    gmsh.model.add(name)
    g = gmsh.model.geo
    body = add_body(body_map, lc_body)
    for s in body:  # through the geo kernel, so that synchronize() keeps it
        g.mesh.setRecombine(2, s)
    # Extrude the recombined surface mesh along its normals: quads give hexahedra, triangles
    # prisms. ExtrudeReturnLateralEntities 0: the result is (top surface, volume) per face.
    gmsh.option.setNumber("Geometry.ExtrudeReturnLateralEntities", 0)
    extruded = g.extrudeBoundaryLayer([(2, s) for s in body], [1] * len(layers), layers, True)
    tops = sorted({tag for dim, tag in extruded if dim == 2})
    box = add_box(box_lo, box_hi, lc_far)
    g.addVolume([g.addSurfaceLoop(box), g.addSurfaceLoop(tops)])
    g.synchronize()
    gmsh.option.setNumber("Mesh.RecombinationAlgorithm", quad_algorithm)
    gmsh.model.mesh.generate(3)

    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = coords.reshape(-1, 3)
    cells = []
    types, _, element_nodes = gmsh.model.mesh.getElements(3)
    for gmsh_type, nodes in zip(types, element_nodes):
        if gmsh_type not in GMSH_TO_VTK:
            raise SystemExit(f"{name}: GMSH made elements of type {gmsh_type}, not linear")
        count = gmsh.model.mesh.getElementProperties(gmsh_type)[3]
        nodes = nodes.reshape(-1, count)
        if gmsh_type == 6:
            nodes = nodes[:, WEDGE_ORDER]
        cells.append((GMSH_TO_VTK[gmsh_type], nodes))
    # Keep the nodes the volume cells use (GMSH also has nodes on spline control points).
    used = np.unique(np.concatenate([n.ravel() for _, n in cells]))
    index_of = np.full(int(node_tags.max()) + 1, -1, dtype=np.int64)
    index_of[node_tags.astype(np.int64)] = np.arange(len(node_tags))
    points = coords[index_of[used]]
    renumber = np.full(int(node_tags.max()) + 1, -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    cells = [(vtk_type, renumber[n]) for vtk_type, n in cells]
    gmsh.clear()
    return points, cells


def rotate_z(points, degrees):
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    out = points.copy()
    out[:, 0] = c * points[:, 0] - s * points[:, 1]
    out[:, 1] = s * points[:, 0] + c * points[:, 1]
    return out


# --- the flow -------------------------------------------------------------------------------

def flow(x, y, z, theta_deg):
    """pressure and vorticity_magnitude at world points for rotor angle theta: a tip vortex
    ring (stronger behind each blade), a root vortex along the axis and a smooth pressure."""
    theta = math.radians(theta_deg)
    r = np.hypot(x, y)
    phi = np.arctan2(y, x) - theta
    d_tip = np.hypot(r - 0.95 * TIP_R, z + 0.1)
    behind = 0.6 + 0.4 * np.cos(2.0 * phi - 0.5)  # two blades
    vorticity = 4.0 * np.exp(-(d_tip / 0.12) ** 2) * behind + 2.0 * np.exp(-(r / 0.15) ** 2) * (
        1.0 / (1.0 + np.exp(-8.0 * z)))
    pressure = 1.0 - 0.4 * np.exp(-(x * x + y * y + 2 * z * z) / 0.8) * (
        1.0 + 0.25 * np.cos(2.0 * phi)) + 0.1 * z
    return pressure.astype(np.float32), vorticity.astype(np.float32)


# --- VTK output -----------------------------------------------------------------------------

def configure(writer):
    # What hv-synth writes: raw appended binary, LZ4, 64-bit headers.
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()
    writer.SetCompressorTypeToLZ4()
    writer.SetHeaderTypeToUInt64()


def scalar_array(name, values):
    array = numpy_support.numpy_to_vtk(np.ascontiguousarray(values, dtype=np.float32), deep=1)
    array.SetName(name)
    return array


def unstructured_grid(points, cells):
    grid = vtk.vtkUnstructuredGrid()
    vtk_points = vtk.vtkPoints()
    vtk_points.SetData(numpy_support.numpy_to_vtk(np.ascontiguousarray(points), deep=1))
    grid.SetPoints(vtk_points)
    types = np.concatenate([np.full(len(n), t, dtype=np.uint8) for t, n in cells])
    sizes = np.concatenate([np.full(len(n), n.shape[1], dtype=np.int64) for _, n in cells])
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    connectivity = np.concatenate([n.ravel() for _, n in cells]).astype(np.int64)
    cell_array = vtk.vtkCellArray()
    cell_array.SetData(numpy_support.numpy_to_vtkIdTypeArray(offsets, deep=1),
                       numpy_support.numpy_to_vtkIdTypeArray(connectivity, deep=1))
    grid.SetCells(numpy_support.numpy_to_vtk(types, deep=1,
                                             array_type=vtk.VTK_UNSIGNED_CHAR), cell_array)
    return grid


def write_block(path, points, cells, theta):
    grid = unstructured_grid(points, cells)
    pressure, vorticity = flow(points[:, 0], points[:, 1], points[:, 2], theta)
    grid.GetPointData().AddArray(scalar_array("pressure", pressure))
    grid.GetPointData().AddArray(scalar_array("vorticity_magnitude", vorticity))
    writer = vtk.vtkXMLUnstructuredGridWriter()
    configure(writer)
    writer.SetFileName(path)
    writer.SetInputData(grid)
    if writer.Write() != 1:
        raise SystemExit(f"{path}: VTK could not write the block")


def amr_boxes(theta, cells_per_unit):
    """Index boxes per level: level 0 the domain, level 1 the rotor disc, levels 2 and 3
    around each blade tip. Each fine box is its parent-level box refined, so it is aligned to
    the ratio and nested."""
    h0 = 1.0 / cells_per_unit
    origin = np.array([-2.0, -2.0, -1.5])
    dims0 = np.round((np.array([2.0, 2.0, 1.5]) - origin) / h0).astype(int)
    levels = [[(np.zeros(3, int), dims0 - 1)]]

    def box_in(level, lo_world, hi_world, parent):
        h = h0 / 2 ** (level - 1)  # in the parent level's index space
        lo = np.floor((np.asarray(lo_world) - origin) / h).astype(int)
        hi = np.ceil((np.asarray(hi_world) - origin) / h).astype(int) - 1
        lo, hi = np.maximum(lo, parent[0]), np.minimum(hi, parent[1])
        return lo * 2, hi * 2 + 1

    levels.append([box_in(1, (-1.5, -1.5, -0.6), (1.5, 1.5, 0.6), levels[0][0])])
    tips = [rotate_z(np.array([[TIP_R, 0.0, 0.0]]), theta + 180.0 * b)[0] for b in range(2)]
    for level, half in ((2, (0.45, 0.45, 0.3)), (3, (0.22, 0.22, 0.15))):
        boxes = []
        for b, tip in enumerate(tips):
            parent = levels[level - 1][min(b, len(levels[level - 1]) - 1)]
            boxes.append(box_in(level, tip - half, tip + half, parent))
        levels.append(boxes)
    return origin, h0, levels


def write_amr(path, theta, cells_per_unit):
    origin, h0, levels = amr_boxes(theta, cells_per_unit)
    amr = vtk.vtkOverlappingAMR()
    amr.Initialize(len(levels), [len(boxes) for boxes in levels])
    amr.SetOrigin(list(origin))
    amr.SetGridDescription(vtk.VTK_XYZ_GRID)
    for level, boxes in enumerate(levels):
        h = h0 / 2 ** level
        amr.SetSpacing(level, [h, h, h])
        if level + 1 < len(levels):
            amr.SetRefinementRatio(level, 2)
        for index, (lo, hi) in enumerate(boxes):
            amr.SetAMRBox(level, index, vtk.vtkAMRBox([int(v) for v in lo], [int(v) for v in hi]))
            dims = hi - lo + 1
            grid = vtk.vtkUniformGrid()
            corner = origin + lo * h
            grid.SetOrigin(*corner)
            grid.SetSpacing(h, h, h)
            grid.SetDimensions(*(dims + 1))
            axes = [corner[a] + (np.arange(dims[a]) + 0.5) * h for a in range(3)]
            zz, yy, xx = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")  # x fastest
            pressure, vorticity = flow(xx.ravel(), yy.ravel(), zz.ravel(), theta)
            grid.GetCellData().AddArray(scalar_array("pressure", pressure))
            grid.GetCellData().AddArray(scalar_array("vorticity_magnitude", vorticity))
            amr.SetDataSet(level, index, grid)
    writer = vtk.vtkXMLUniformGridAMRWriter()
    configure(writer)
    writer.SetFileName(path)
    writer.SetInputData(amr)
    if writer.Write() != 1:
        raise SystemExit(f"{path}: VTK could not write the AMR hierarchy")
    return sum(int(np.prod(hi - lo + 1)) for boxes in levels for lo, hi in boxes)


def write_pvd(path, entries):
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for time, part, file, name in entries:
        lines.append(f'    <DataSet timestep="{time:.17g}" group="" part="{part}" '
                     f'file="{file}" name="{name}"/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    with open(path + ".tmp", "w") as out:
        out.write("\n".join(lines))
    os.replace(path + ".tmp", path)


# --- cell volumes, as VTK interpolates the cells ------------------------------------------
# vtkCellQuality in VTK 9.1 measures only tetrahedra and hexahedra, so the volume is taken
# by the divergence theorem: each face against the cell's centroid, a bilinear quad as the mean
# of its two triangulations (exact for VTK's trilinear hexahedron, wedge and pyramid).

VTK_FACES = {
    10: [(0, 1, 3), (1, 2, 3), (2, 0, 3), (0, 2, 1)],
    12: [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)],
    13: [(0, 1, 2), (3, 5, 4), (0, 3, 4, 1), (1, 4, 5, 2), (2, 5, 3, 0)],
    14: [(0, 3, 2, 1), (0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)],
}


def cell_volumes(points, vtk_type, nodes):
    p = points[nodes]  # [cells, nodes, 3]
    centre = p.mean(axis=1)

    def tet(a, b, c):  # signed volume of (a, b, c, centre) per cell
        return np.einsum("ij,ij->i", np.cross(b - a, c - a), centre - a) / 6.0

    volume = np.zeros(len(nodes))
    for face in VTK_FACES[vtk_type]:
        q = [p[:, i] for i in face]
        if len(face) == 3:
            volume -= tet(q[0], q[1], q[2])
        else:
            volume -= 0.5 * (tet(q[0], q[1], q[2]) + tet(q[0], q[2], q[3]) +
                             tet(q[0], q[1], q[3]) + tet(q[1], q[2], q[3]))
    return volume


# --- meshing in a process of its own -------------------------------------------------------
# GMSH 4.8 gives a slightly different mesh when the process around it allocated differently
# before (some of its containers order by address): the same script run from another
# directory or with another output name moved a few hundred cells. A child process with a fixed
# command line, environment and directory, and no address randomisation where setarch can turn
# it off, allocates the same way every time, so the mesh depends only on this script and the
# installed GMSH.

def mesh_bodies(size_name, verbose):
    size = SIZES[size_name]
    gmsh.initialize(readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay surfaces
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)  # Delaunay volumes
    hub = mesh_block("hub", hub_map, size["lc_hub"], size["lc_far"], size["layers"],
                     (-0.55, -0.55, -0.9), (0.55, 0.55, 0.9), 1)
    blade = mesh_block("blade", blade_map, size["lc_blade"], size["lc_far"] * 0.6,
                       size["layers"], (0.08, -0.32, -0.22), (1.38, 0.32, 0.22), 0)
    gmsh.finalize()
    return hub, blade


def mesh_to_stdout(size_name, verbose):
    arrays = {}
    for name, (points, cells) in zip(("hub", "blade"), mesh_bodies(size_name, verbose)):
        arrays[f"{name}_points"] = points
        for vtk_type, nodes in cells:
            arrays[f"{name}_{vtk_type}"] = nodes
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    sys.stdout.buffer.write(buffer.getvalue())


def mesh_in_clean_process(size_name, verbose):
    command = [sys.executable, "-I", os.path.abspath(__file__), "--mesh-only", size_name]
    if verbose:
        command.append("-v")
    setarch = shutil.which("setarch")
    if setarch is not None:  # without address randomisation, if the system allows it
        probe = subprocess.run([setarch, os.uname().machine, "-R", "true"], check=False,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if probe.returncode == 0:
            command = [setarch, os.uname().machine, "-R"] + command
    child = subprocess.run(
        command,
        cwd="/", env={"PATH": "/usr/bin:/bin", "LC_ALL": "C"}, stdout=subprocess.PIPE,
        stderr=None if verbose else subprocess.PIPE, check=False)
    if child.returncode != 0:
        sys.stderr.write(child.stderr.decode(errors="replace") if child.stderr else "")
        sys.exit(f"gmsh_turbine: meshing failed (exit {child.returncode})")
    arrays = np.load(io.BytesIO(child.stdout))
    out = []
    for name in ("hub", "blade"):
        cells = [(t, arrays[f"{name}_{t}"]) for t in (10, 14, 13, 12) if f"{name}_{t}" in arrays]
        out.append((arrays[f"{name}_points"], cells))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", choices=sorted(SIZES), default="test")
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--dtheta", type=float, default=OMEGA_DEG,
                        help="rotation per step in degrees")
    parser.add_argument("-o", "--output")
    parser.add_argument("--mesh-only", choices=sorted(SIZES), help=argparse.SUPPRESS)
    parser.add_argument("--force", action="store_true", help="replace an existing DIR")
    parser.add_argument("-v", "--verbose", action="store_true", help="GMSH's log on stdout")
    args = parser.parse_args()
    if args.mesh_only:
        mesh_to_stdout(args.mesh_only, args.verbose)
        return
    if not args.output:
        parser.error("-o/--output is required")
    if args.steps < 1:
        parser.error("--steps must be at least 1")
    size = SIZES[args.size]
    if os.path.exists(args.output):
        if not args.force:
            sys.exit(f"{args.output} exists (--force replaces it)")
        shutil.rmtree(args.output)

    hub, blade = mesh_in_clean_process(args.size, args.verbose)
    blocks = [("hub", hub)]
    for name, azimuth in (("blade_a", 0.0), ("blade_b", 180.0)):
        blocks.append((name, (rotate_z(blade[0], azimuth), blade[1])))

    total = 0
    for name, (points, cells) in blocks:
        counts = {t: len(n) for t, n in cells}
        volumes = [cell_volumes(points, t, n) for t, n in cells]
        inverted = sum(int((v <= 0).sum()) for v in volumes)
        total += sum(counts.values())
        print(f"{name}: {len(points)} points, {sum(counts.values())} cells (tetra "
              f"{counts.get(10, 0)}, pyramid {counts.get(14, 0)}, wedge {counts.get(13, 0)}, "
              f"hexahedron {counts.get(12, 0)}), volume {sum(v.sum() for v in volumes):.6g}, "
              f"{inverted} cells of volume <= 0 in VTK's node order")

    staging = tempfile.mkdtemp(prefix=".gmsh_turbine.", dir=os.path.dirname(
        os.path.abspath(args.output)))
    entries = []
    amr_cells = 0
    for step in range(args.steps):
        theta = step * args.dtheta
        time = float(step)
        for part, (name, (points, cells)) in enumerate(blocks):
            file = f"{name}_{step:04d}.vtu"
            write_block(os.path.join(staging, file), rotate_z(points, theta), cells, theta)
            entries.append((time, part, file, name))
        file = f"amr_{step:04d}.vthb"
        amr_cells = write_amr(os.path.join(staging, file), theta, size["amr_cells"])
        entries.append((time, len(blocks), file, "amr"))
    write_pvd(os.path.join(staging, "series.pvd"), entries)
    os.replace(staging, args.output)
    print(f"{args.output}/series.pvd: {args.steps} steps, {total} near-body cells in "
          f"{len(blocks)} blocks, {amr_cells} AMR cells in 4 levels")


if __name__ == "__main__":
    main()
