#!/usr/bin/python3
"""Side-by-side: hv-render against VTK's software ray casters.

`--case hybrid` (issue 17): GMSH near-body blocks (scripts/gmsh_turbine.py) over a 4-level AMR
written with VTK's AMR writer, both made here, rendered by hv (multi- and single-pass, CPU,
pre-integration off, each grid alone) and by VTK (vtkUnstructuredGridVolumeRayCastMapper on the
blocks, vtkFixedPointVolumeRayCastMapper on the AMR resampled to 256^3, both together), lighting
off and on, at each --size; ms per steady frame, PSNR against hv's reference and hv against
VTK. docs/results.md ("Against VTK") describes it; `--smoke` is the CTest's quick run:

    xvfb-run -a /usr/bin/python3 bench/vtk_compare.py --case hybrid --size 512 1024 --out OUT

`--case annulus` (the default) is issue 5's last benchmark: the same near-body mesh, camera, transfer function and image size
rendered by hv (multi-pass and single-pass, CPU backend) and by
vtkUnstructuredGridVolumeRayCastMapper (Debian's python3-vtk9) with its partial
pre-integration (Moreland & Angel 2004), which, like hv's, is exact for a piecewise-linear
transfer function over linear tetrahedra. Reports ms per frame for each, the time ratio, and
the image difference (RMSE and PSNR over linear RGB on black).

VTK needs an X display for its render window even when the ray casting is done in software:

    xvfb-run -a /usr/bin/python3 bench/vtk_compare.py --bin build/bin --out bench-out/vtk [--size 512]

The mesh is a hexahedral annulus (a non-convex near-body block, like a rotor shroud) written
as a one-step VTK series with no AMR part; hv-preprocess makes the store from it; VTK reads
the same .vtu and tetrahedralizes it with vtkDataSetTriangleFilter (VTK's ray caster accepts
tetrahedra only). Colours are matched exactly: hv converts the scene's display colours to
linear before integrating, so VTK is handed that linear table (256 points) and its frame
buffer is read as linear values.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import vtk
from vtk.util import numpy_support


def srgb_to_linear(v):
    v = np.clip(v, 0.0, 1.0)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def write_annulus(path, radial, around, axial):
    """Hexahedra between radii 1 and 2, z in [-0.5, 0.5]; point scalar 'f'."""
    points = vtk.vtkPoints()
    values = []
    r_count, t_count, z_count = radial + 1, around, axial + 1
    for k in range(z_count):
        z = -0.5 + k / axial
        for j in range(t_count):
            theta = 2.0 * math.pi * j / around
            for i in range(r_count):
                r = 1.0 + i / radial
                x, y = r * math.cos(theta), r * math.sin(theta)
                points.InsertNextPoint(x, y, z)
                values.append(0.5 + 0.4 * math.sin(3.0 * theta) * (r - 1.0) + 0.3 * z)

    def pid(i, j, k):
        return i + r_count * ((j % t_count) + t_count * k)

    grid = vtk.vtkUnstructuredGrid()
    grid.SetPoints(points)
    for k in range(axial):
        for j in range(around):
            for i in range(radial):
                ids = [pid(i, j, k), pid(i + 1, j, k), pid(i + 1, j + 1, k), pid(i, j + 1, k),
                       pid(i, j, k + 1), pid(i + 1, j, k + 1), pid(i + 1, j + 1, k + 1),
                       pid(i, j + 1, k + 1)]
                grid.InsertNextCell(vtk.VTK_HEXAHEDRON, 8, ids)
    array = numpy_support.numpy_to_vtk(np.array(values, dtype=np.float32), deep=True)
    array.SetName("f")
    grid.GetPointData().AddArray(array)
    grid.GetPointData().SetActiveScalars("f")
    writer = vtk.vtkXMLUnstructuredGridWriter()
    writer.SetFileName(path)
    writer.SetInputData(grid)
    writer.SetDataModeToBinary()
    writer.Write()
    return grid.GetNumberOfCells(), float(min(values)), float(max(values))


def write_pvd(path, vtu_name):
    with open(path, "w") as out:
        out.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                  '  <Collection>\n'
                  f'    <DataSet timestep="0" part="0" file="{vtu_name}"/>\n'
                  '  </Collection>\n</VTKFile>\n')


# The shared look: display colours blue -> white -> red, opacity ramp, fixed range.
DISPLAY_POINTS = [(0.0, (0.23, 0.30, 0.75)), (0.5, (0.87, 0.87, 0.87)), (1.0, (0.71, 0.02, 0.15))]
OPACITY_POINTS = [(0.0, 0.0), (0.3, 0.1), (1.0, 0.9)]


def display_color(u):
    for (x0, c0), (x1, c1) in zip(DISPLAY_POINTS, DISPLAY_POINTS[1:]):
        if u <= x1:
            t = 0.0 if x1 == x0 else (u - x0) / (x1 - x0)
            return tuple(a + t * (b - a) for a, b in zip(c0, c1))
    return DISPLAY_POINTS[-1][1]


def write_scene(path, size, camera, lo, hi, unit_distance):
    colors = ", ".join(f"[{x}, {c[0]}, {c[1]}, {c[2]}]" for x, c in DISPLAY_POINTS)
    opacity = ", ".join(f"[{x}, {a}]" for x, a in OPACITY_POINTS)
    with open(path, "w") as out:
        out.write(f"""# written by bench/vtk_compare.py
field = "f"
[image]
size = [{size}, {size}]
background = [0, 0, 0, 1]
[camera]
position = {list(camera['position'])}
focal_point = {list(camera['focal_point'])}
up = {list(camera['up'])}
view_angle = {camera['view_angle']}
[transfer_function]
colors = [{colors}]
color_space = "RGB"
opacity = [{opacity}]
range = [{lo}, {hi}]
unit_distance = {unit_distance}
table_entries = 256
[lighting]
enabled = false
[animation]
frames = {camera['frames']}
""")


def render_vtk(vtu, size, camera, lo, hi, unit_distance, repeat, out_png):
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(vtu)
    tets = vtk.vtkDataSetTriangleFilter()
    tets.SetInputConnection(reader.GetOutputPort())
    tets.Update()

    color = vtk.vtkColorTransferFunction()
    color.SetColorSpaceToRGB()
    for i in range(256):
        u = i / 255.0
        linear = srgb_to_linear(np.array(display_color(u)))
        color.AddRGBPoint(lo + u * (hi - lo), *linear)
    opacity = vtk.vtkPiecewiseFunction()
    for x, a in OPACITY_POINTS:
        opacity.AddPoint(lo + x * (hi - lo), a)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(color)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(unit_distance)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOff()

    mapper = vtk.vtkUnstructuredGridVolumeRayCastMapper()
    mapper.SetInputConnection(tets.GetOutputPort())
    mapper.SetRayIntegrator(vtk.vtkUnstructuredGridPartialPreIntegration())
    mapper.SetNumberOfThreads(os.cpu_count() or 1)
    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    renderer = vtk.vtkRenderer()
    renderer.SetBackground(0, 0, 0)
    renderer.AddVolume(volume)
    set_camera(renderer, camera)
    window = vtk.vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(size, size)
    window.AddRenderer(renderer)

    window.Render()  # first render: builds the mapper's cell structures
    times = []
    for _ in range(repeat):
        volume.Modified()  # force a new ray cast each time
        start = time.perf_counter()
        window.Render()
        times.append((time.perf_counter() - start) * 1e3)

    return grab_window(window, out_png), times, tets.GetOutput().GetNumberOfCells()


def grab_window(window, out_png):
    """The window's frame buffer into out_png and as RGB in [0, 1], rows top to bottom."""
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOff()
    grab.Update()
    writer = vtk.vtkPNGWriter()
    writer.SetFileName(out_png)
    writer.SetInputConnection(grab.GetOutputPort())
    writer.Write()
    image = grab.GetOutput()
    w, h, _ = image.GetDimensions()
    pixels = numpy_support.vtk_to_numpy(image.GetPointData().GetScalars()).reshape(h, w, -1)
    # VTK's image rows run bottom to top.
    return np.flipud(pixels[:, :, :3]).astype(np.float64) / 255.0


def set_camera(renderer, camera):
    cam = renderer.GetActiveCamera()
    cam.SetPosition(*camera["position"])
    cam.SetFocalPoint(*camera["focal_point"])
    cam.SetViewUp(*camera["up"])
    cam.SetViewAngle(camera["view_angle"])
    renderer.ResetCameraClippingRange()


def read_png_rgb(path):
    reader = vtk.vtkPNGReader()
    reader.SetFileName(path)
    reader.Update()
    image = reader.GetOutput()
    w, h, _ = image.GetDimensions()
    pixels = numpy_support.vtk_to_numpy(image.GetPointData().GetScalars()).reshape(h, w, -1)
    return np.flipud(pixels[:, :, :3]).astype(np.float64) / 255.0


def run_hv(bin_dir, store, scene, out_dir, method):
    pattern = os.path.join(out_dir, f"hv_{method}.%04d.png")
    stats = os.path.join(out_dir, f"hv_{method}.json")
    cmd = [os.path.join(bin_dir, "hv-render"), store, "--scene", scene, "-o", pattern,
           "--method", method, "--stats", stats, "--force", "--progress", "never", "-q"]
    subprocess.run(cmd, check=True)
    with open(stats) as f:
        frames = json.load(f)["frames"]
    # Frame 0 also builds the per-step structures; the others render the same step again.
    times = [f["render_ms"] for f in frames[1:]] or [frames[0]["render_ms"]]
    return pattern % 0, times




# --- the hybrid step: GMSH near-body blocks over a tiled AMR (issue 17) ---------------------
# The near-body blocks are scripts/gmsh_turbine.py's (a hub and two blades meshed by GMSH);
# the off-body AMR is this script's own: level 0 covers [-2, 2]^2 x [-1.5, 1.5] in patches of
# T^3 cells, and each finer level (ratio 2) refines the parent tiles whose vorticity exceeds
# the level's threshold, in patches of T^3 cells again (a parent tile of T^3 holds eight), so
# the levels nest and there are hundreds of patches, as an AMR code's blocking factor makes.
# Both carry gmsh_turbine's closed-form flow at rotor angle 0, so they agree where they overlap.

HYBRID_VARIANTS = {
    # gmsh size, level-0 cells per unit, patch side T, vorticity thresholds of levels 1..3
    "tiny": dict(gmsh="test", n0=4, tile=4, thresholds=(0.3, 1.0, 2.5)),
    "small": dict(gmsh="small", n0=16, tile=16, thresholds=(0.3, 1.0, 2.5)),
}
AMR_ORIGIN = np.array([-2.0, -2.0, -1.5])
AMR_EXTENT = np.array([4.0, 4.0, 3.0])
HYBRID_FIELD = "vorticity_magnitude"
HYBRID_CAMERA = {"position": (2.8, -3.8, 2.4), "focal_point": (0.1, 0.0, -0.1), "up": (0, 0, 1),
                 "view_angle": 35.0}
HYBRID_UNIT_DISTANCE = 0.05
HYBRID_COLOR_POINTS = 241  # 240 intervals, so 10 % of the range falls on a point
HYBRID_OPACITY = [(0.0, 0.0), (0.1, 0.0), (1.0, 0.6)]
# hv's lighting defaults (docs/scene.md), given to VTK's shading too.
LIGHT = dict(ambient=0.3, diffuse=0.7, specular=0.2, shininess=32.0)


def gmsh_turbine():
    scripts = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts")
    sys.path.insert(0, os.path.normpath(scripts))
    import gmsh_turbine as module  # noqa: E402 (needs gmsh and python3-gmsh)
    return module


def amr_tiles(gt, n0, tile, thresholds):
    """Per level, the lower index corners of its T^3 patches (in that level's index space)."""
    dims0 = np.round(AMR_EXTENT * n0).astype(int)
    if any(d % tile for d in dims0) or tile % 2:
        raise SystemExit(f"level-0 dimensions {dims0} are not a multiple of the even tile {tile}")
    levels = [[np.array(ijk) * tile for ijk in np.ndindex(*(dims0 // tile))]]
    half = tile // 2
    for level, threshold in enumerate(thresholds, start=1):
        h = 1.0 / (n0 * 2 ** (level - 1))  # the parent's spacing
        refined = []
        for lo in levels[-1]:
            for sub in np.ndindex(2, 2, 2):
                parent_lo = lo + np.array(sub) * half
                axes = [AMR_ORIGIN[a] + (parent_lo[a] + np.arange(half) + 0.5) * h for a in range(3)]
                zz, yy, xx = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
                _, vorticity = gt.flow(xx.ravel(), yy.ravel(), zz.ravel(), 0.0)
                if vorticity.max() > threshold:
                    refined.append(parent_lo * 2)
        levels.append(refined)
    return levels


def write_tiled_amr(gt, path, n0, tile, thresholds):
    """The AMR part as hv's importer reads it (docs/import-and-synth.md): a .vthb written by
    vtkXMLUniformGridAMRWriter, cell data on vtkUniformGrid patches. Returns (cells, patches,
    levels, value range)."""
    levels = amr_tiles(gt, n0, tile, thresholds)
    amr = vtk.vtkOverlappingAMR()
    amr.Initialize(len(levels), [len(tiles) for tiles in levels])
    amr.SetOrigin(list(AMR_ORIGIN))
    amr.SetGridDescription(vtk.VTK_XYZ_GRID)
    lo_value, hi_value = math.inf, -math.inf
    for level, tiles in enumerate(levels):
        h = 1.0 / (n0 * 2 ** level)
        amr.SetSpacing(level, [h, h, h])
        if level + 1 < len(levels):
            amr.SetRefinementRatio(level, 2)
        for index, lo in enumerate(tiles):
            hi = lo + tile - 1
            amr.SetAMRBox(level, index, vtk.vtkAMRBox([int(v) for v in lo], [int(v) for v in hi]))
            grid = vtk.vtkUniformGrid()
            corner = AMR_ORIGIN + lo * h
            grid.SetOrigin(*corner)
            grid.SetSpacing(h, h, h)
            grid.SetDimensions(tile + 1, tile + 1, tile + 1)
            axes = [corner[a] + (np.arange(tile) + 0.5) * h for a in range(3)]
            zz, yy, xx = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")  # x fastest
            pressure, vorticity = gt.flow(xx.ravel(), yy.ravel(), zz.ravel(), 0.0)
            grid.GetCellData().AddArray(gt.scalar_array("pressure", pressure))
            grid.GetCellData().AddArray(gt.scalar_array(HYBRID_FIELD, vorticity))
            lo_value, hi_value = min(lo_value, vorticity.min()), max(hi_value, vorticity.max())
            amr.SetDataSet(level, index, grid)
    writer = vtk.vtkXMLUniformGridAMRWriter()
    gt.configure(writer)
    writer.SetFileName(path)
    writer.SetInputData(amr)
    if writer.Write() != 1:
        raise SystemExit(f"{path}: VTK could not write the AMR hierarchy")
    patches = sum(len(t) for t in levels)
    return patches * tile ** 3, patches, len(levels), float(lo_value), float(hi_value)


def write_hybrid_series(out, variant):
    """OUT/series: the blocks, the AMR and three collections (both parts, near-body only, AMR
    only). Returns a summary dict (also kept in OUT/series/summary.json)."""
    gt = gmsh_turbine()
    spec = HYBRID_VARIANTS[variant]
    series = os.path.join(out, "series")
    staging = series + ".tmp"
    shutil.rmtree(staging, ignore_errors=True)
    os.makedirs(staging)
    start = time.perf_counter()
    hub, blade = gt.mesh_in_clean_process(spec["gmsh"], False)
    blocks = [("hub", hub)] + [(name, (gt.rotate_z(blade[0], azimuth), blade[1]))
                               for name, azimuth in (("blade_a", 0.0), ("blade_b", 180.0))]
    entries, near_cells = [], 0
    lo_value, hi_value = math.inf, -math.inf
    for part, (name, (points, cells)) in enumerate(blocks):
        gt.write_block(os.path.join(staging, f"{name}.vtu"), points, cells, 0.0)
        near_cells += sum(len(n) for _, n in cells)
        _, vorticity = gt.flow(points[:, 0], points[:, 1], points[:, 2], 0.0)
        lo_value, hi_value = min(lo_value, vorticity.min()), max(hi_value, vorticity.max())
        entries.append((0.0, part, f"{name}.vtu", name))
    amr_cells, patches, level_count, amr_lo, amr_hi = write_tiled_amr(
        gt, os.path.join(staging, "amr.vthb"), spec["n0"], spec["tile"], spec["thresholds"])
    amr_entry = (0.0, len(blocks), "amr.vthb", "amr")
    gt.write_pvd(os.path.join(staging, "both.pvd"), entries + [amr_entry])
    gt.write_pvd(os.path.join(staging, "near_body.pvd"), entries)
    gt.write_pvd(os.path.join(staging, "amr.pvd"), [amr_entry])
    summary = {"variant": variant, "gmsh_size": spec["gmsh"], "near_body_cells": near_cells,
               "blocks": [name for name, _ in blocks], "amr_cells": amr_cells,
               "amr_patches": patches, "amr_levels": level_count,
               "range": [float(min(lo_value, amr_lo)), float(max(hi_value, amr_hi))],
               "make_s": time.perf_counter() - start}
    with open(os.path.join(staging, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    shutil.rmtree(series, ignore_errors=True)
    os.replace(staging, series)
    return summary


def hybrid_display_colors():
    return [(i / (HYBRID_COLOR_POINTS - 1), display_color(i / (HYBRID_COLOR_POINTS - 1)))
            for i in range(HYBRID_COLOR_POINTS)]


def write_hybrid_scene(path, camera, lo, hi, lighting, frames):
    colors = ", ".join(f"[{x:.9g}, {c[0]:.9g}, {c[1]:.9g}, {c[2]:.9g}]"
                       for x, c in hybrid_display_colors())
    opacity = ", ".join(f"[{x}, {a}]" for x, a in HYBRID_OPACITY)
    with open(path, "w") as out:
        out.write(f"""# written by bench/vtk_compare.py --case hybrid
field = "{HYBRID_FIELD}"
[image]
size = [256, 256]
background = [0, 0, 0, 1]
[camera]
position = {list(camera['position'])}
focal_point = {list(camera['focal_point'])}
up = {list(camera['up'])}
view_angle = {camera['view_angle']}
[transfer_function]
colors = [{colors}]
color_space = "RGB"
opacity = [{opacity}]
range = [{lo!r}, {hi!r}]
unit_distance = {HYBRID_UNIT_DISTANCE}
[lighting]
enabled = {'true' if lighting else 'false'}
ambient = {LIGHT['ambient']}
diffuse = {LIGHT['diffuse']}
specular = {LIGHT['specular']}
shininess = {LIGHT['shininess']}
[animation]
frames = {frames}
""")


def vtk_property(lo, hi, lighting):
    color = vtk.vtkColorTransferFunction()
    color.SetColorSpaceToRGB()
    for x, c in hybrid_display_colors():
        color.AddRGBPoint(lo + x * (hi - lo), *srgb_to_linear(np.array(c)))
    opacity = vtk.vtkPiecewiseFunction()
    for x, a in HYBRID_OPACITY:
        opacity.AddPoint(lo + x * (hi - lo), a)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(color)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(HYBRID_UNIT_DISTANCE)
    prop.SetInterpolationTypeToLinear()
    if lighting:
        prop.ShadeOn()
        prop.SetAmbient(LIGHT["ambient"])
        prop.SetDiffuse(LIGHT["diffuse"])
        prop.SetSpecular(LIGHT["specular"])
        prop.SetSpecularPower(LIGHT["shininess"])
    else:
        prop.ShadeOff()
    return prop


class VtkHybrid:
    """VTK's side: the near-body blocks appended and tetrahedralized for
    vtkUnstructuredGridVolumeRayCastMapper, and the AMR resampled once to a 256^3 image for
    vtkFixedPointVolumeRayCastMapper. For both grids at once the image's voxels inside a
    near-body cell are made transparent (hv integrates the AMR only outside the blocks)."""

    def __init__(self, series, lo, threads, dims):
        self.threads = threads
        append = vtk.vtkAppendFilter()
        for name in json.load(open(os.path.join(series, "summary.json")))["blocks"]:
            reader = vtk.vtkXMLUnstructuredGridReader()
            reader.SetFileName(os.path.join(series, f"{name}.vtu"))
            append.AddInputConnection(reader.GetOutputPort())
        tets = vtk.vtkDataSetTriangleFilter()
        tets.SetInputConnection(append.GetOutputPort())
        tets.Update()
        self.tets = tets.GetOutput()
        self.tets.GetPointData().SetActiveScalars(HYBRID_FIELD)

        start = time.perf_counter()
        reader = vtk.vtkXMLUniformGridAMRReader()
        reader.SetFileName(os.path.join(series, "amr.vthb"))
        reader.SetMaximumLevelsToReadByDefault(0)  # all levels
        reader.Update()
        amr = reader.GetOutput()
        # Each patch's cell values averaged to its points (vtkCellDataToPointData, as a
        # ParaView user would), so that the patches of a level meet without gaps; coarse to fine:
        # vtkResampleToImage keeps the last block that holds a point, so the finest level wins.
        blocks = vtk.vtkMultiBlockDataSet()
        count = 0
        for level in range(amr.GetNumberOfLevels()):
            for index in range(amr.GetNumberOfDataSets(level)):
                patch = vtk.vtkUniformGrid()
                patch.ShallowCopy(amr.GetDataSet(level, index))
                patch.GetCellData().SetActiveScalars(HYBRID_FIELD)
                to_points = vtk.vtkCellDataToPointData()
                to_points.SetInputData(patch)
                to_points.Update()
                blocks.SetBlock(count, to_points.GetOutput())
                count += 1
        resample = vtk.vtkResampleToImage()
        resample.SetInputDataObject(blocks)
        resample.UseInputBoundsOff()
        bounds = [AMR_ORIGIN[0], AMR_ORIGIN[0] + AMR_EXTENT[0], AMR_ORIGIN[1],
                  AMR_ORIGIN[1] + AMR_EXTENT[1], AMR_ORIGIN[2], AMR_ORIGIN[2] + AMR_EXTENT[2]]
        resample.SetSamplingBounds(*bounds)
        resample.SetSamplingDimensions(dims, dims, dims)
        resample.Update()
        self.image = self.scalar_image(resample.GetOutput(), lo)
        self.resample_s = time.perf_counter() - start

        start = time.perf_counter()
        inside = vtk.vtkResampleToImage()
        inside.SetInputDataObject(self.tets)
        inside.UseInputBoundsOff()
        inside.SetSamplingBounds(*bounds)
        inside.SetSamplingDimensions(dims, dims, dims)
        inside.Update()
        mask = numpy_support.vtk_to_numpy(
            inside.GetOutput().GetPointData().GetArray("vtkValidPointMask")) != 0
        values = numpy_support.vtk_to_numpy(self.image.GetPointData().GetScalars()).copy()
        values[mask] = lo
        self.masked = vtk.vtkImageData()
        self.masked.CopyStructure(self.image)
        array = numpy_support.numpy_to_vtk(values, deep=1)
        array.SetName(HYBRID_FIELD)
        self.masked.GetPointData().SetScalars(array)
        self.mask_s = time.perf_counter() - start
        self.masked_voxels = int(mask.sum())

    @staticmethod
    def scalar_image(resampled, lo):
        """The resampled values as the image's only array (points no patch covers: lo)."""
        values = numpy_support.vtk_to_numpy(
            resampled.GetPointData().GetArray(HYBRID_FIELD)).astype(np.float32)
        valid = numpy_support.vtk_to_numpy(
            resampled.GetPointData().GetArray("vtkValidPointMask")) != 0
        values = np.where(valid, values, np.float32(lo))
        image = vtk.vtkImageData()
        image.CopyStructure(resampled)
        array = numpy_support.numpy_to_vtk(values, deep=1)
        array.SetName(HYBRID_FIELD)
        image.GetPointData().SetScalars(array)
        return image

    def render(self, what, size, camera, lo, hi, lighting, repeat, out_png):
        """what: 'both', 'near_body' or 'amr'. Returns (linear RGB [h, w, 3], ms per frame
        after the first, first-frame ms)."""
        prop = vtk_property(lo, hi, lighting)
        renderer = vtk.vtkRenderer()
        renderer.SetBackground(0, 0, 0)
        if what in ("both", "near_body"):
            mapper = vtk.vtkUnstructuredGridVolumeRayCastMapper()
            mapper.SetInputData(self.tets)
            mapper.SetRayIntegrator(vtk.vtkUnstructuredGridPartialPreIntegration())
            mapper.SetNumberOfThreads(self.threads)
            volume = vtk.vtkVolume()
            volume.SetMapper(mapper)
            volume.SetProperty(prop)
            renderer.AddVolume(volume)
        if what in ("both", "amr"):
            mapper = vtk.vtkFixedPointVolumeRayCastMapper()
            mapper.SetInputData(self.masked if what == "both" else self.image)
            mapper.AutoAdjustSampleDistancesOff()
            mapper.LockSampleDistanceToInputSpacingOff()
            # Half the resampled voxel's smallest side: finer than the image, about the
            # finest AMR spacing of the small variant.
            mapper.SetSampleDistance(0.5 * min(self.image.GetSpacing()))
            mapper.SetImageSampleDistance(1.0)
            mapper.SetNumberOfThreads(self.threads)
            volume = vtk.vtkVolume()
            volume.SetMapper(mapper)
            volume.SetProperty(prop)
            renderer.AddVolume(volume)
        set_camera(renderer, camera)
        window = vtk.vtkRenderWindow()
        window.SetOffScreenRendering(1)
        window.SetSize(size, size)
        window.AddRenderer(renderer)
        start = time.perf_counter()
        window.Render()  # the first frame builds the mappers' structures
        first = (time.perf_counter() - start) * 1e3
        times = []
        for _ in range(repeat):
            for v in renderer.GetVolumes():
                v.Modified()
            start = time.perf_counter()
            window.Render()
            times.append((time.perf_counter() - start) * 1e3)
        rgb = grab_window(window, out_png)
        window.Finalize()
        return rgb, times, first


def srgb_encode(v):
    v = np.clip(v, 0.0, 1.0)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)


def write_display_png(path, linear_rgb):
    """Rows top to bottom, linear RGB in [0, 1], written sRGB-encoded."""
    pixels = np.round(srgb_encode(linear_rgb) * 255.0).astype(np.uint8)
    h, w, _ = pixels.shape
    image = vtk.vtkImageData()
    image.SetDimensions(w, h, 1)
    image.GetPointData().SetScalars(
        numpy_support.numpy_to_vtk(np.ascontiguousarray(np.flipud(pixels)).reshape(-1, 3), deep=1))
    writer = vtk.vtkPNGWriter()
    writer.SetFileName(path)
    writer.SetInputData(image)
    writer.Write()


def image_difference(a_lin, b_lin):
    """RMSE and PSNR over linear RGB, and the share of pixels whose sRGB 8-bit value differs
    by more than one level in a channel (bench/image_error.h's visible measure)."""
    diff = a_lin - b_lin
    rmse = float(np.sqrt(np.mean(diff ** 2)))
    psnr = 999.0 if rmse == 0 else 20.0 * math.log10(1.0 / rmse)

    visible = float(np.mean(np.abs(srgb_encode(a_lin) - srgb_encode(b_lin)).max(axis=2) >
                            1.0 / 255.0))
    return {"rmse": rmse, "psnr_db": psnr, "visible_share": visible}


# hv's rows: (name, store, extra hv-render arguments)
HV_ROWS = [
    ("hv multi-pass (defaults)", "both", ["--method", "multi"]),
    ("hv single-pass (defaults)", "both", ["--method", "single"]),
    ("hv multi-pass, pre-integration off", "both",
     ["--method", "multi", "--set", "sampling.preintegration=false"]),
    ("hv multi-pass, near-body blocks alone", "near_body", ["--method", "multi"]),
    ("hv multi-pass, off-body AMR alone", "amr", ["--method", "multi"]),
]
VTK_ROWS = [
    ("VTK both volumes (resampled AMR + unstructured ray cast)", "both"),
    ("VTK unstructured ray cast, near-body alone", "near_body"),
    ("VTK fixed-point ray cast of the resampled AMR", "amr"),
]
# Which hv image each VTK image is compared with.
VTK_PEER = {"both": "hv multi-pass (defaults)", "near_body": "hv multi-pass, near-body blocks alone",
            "amr": "hv multi-pass, off-body AMR alone"}


def hv_render(bin_dir, store, scene, out_dir, tag, size, extra, frames, threads):
    pattern = os.path.join(out_dir, f"{tag}.%04d.png")
    stats = os.path.join(out_dir, f"{tag}.json")
    cmd = [os.path.join(bin_dir, "hv-render"), store, "--scene", scene, "-o", pattern,
           "--size", f"{size}x{size}", "--frames", f"0-{frames - 1}", "--stats", stats,
           "--force", "--progress", "never", "-q", "-j", str(threads)] + extra
    subprocess.run(cmd, check=True)
    with open(stats) as f:
        frame_stats = json.load(f)["frames"]
    # Frame 0 also builds the per-step structures; the others render the same step again.
    times = [f["render_ms"] for f in frame_stats[1:]] or [frame_stats[0]["render_ms"]]
    last = pattern % (len(frame_stats) - 1)
    return srgb_to_linear(read_png_rgb(last)), times, frame_stats[0]["render_ms"]


def slug(name):
    return "".join(c if c.isalnum() else "_" for c in name.lower()).strip("_")


def hybrid_main(args):
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    threads = args.threads or os.cpu_count() or 1
    series = os.path.join(out, "series")
    summary_path = os.path.join(series, "summary.json")
    summary = None
    if args.reuse and os.path.exists(summary_path):
        summary = json.load(open(summary_path))
        if summary.get("variant") != args.variant:
            summary = None
    stores = {what: os.path.join(out, f"{what}.hvs") for what in ("both", "near_body", "amr")}
    if summary is None:
        summary = write_hybrid_series(out, args.variant)
        for what, store in stores.items():
            start = time.perf_counter()
            subprocess.run([os.path.join(args.bin, "hv-preprocess"),
                            os.path.join(series, f"{what}.pvd"), "-o", store, "--fields",
                            HYBRID_FIELD, "--force", "--progress", "never", "-q"], check=True)
            summary[f"preprocess_{what}_s"] = time.perf_counter() - start
        with open(summary_path, "w") as f:
            json.dump(summary, f, indent=2)
    lo, hi = summary["range"]
    print(f"hybrid step ({args.variant}): {summary['near_body_cells']} near-body cells in "
          f"{len(summary['blocks'])} GMSH blocks, {summary['amr_cells']} AMR cells in "
          f"{summary['amr_patches']} patches on {summary['amr_levels']} levels; "
          f"{HYBRID_FIELD} in [{lo:.4g}, {hi:.4g}]", flush=True)

    lightings = {"off": [False], "on": [True], "both": [False, True]}[args.lighting]
    frames = args.repeat + 1
    scenes = {}
    for lit in lightings:
        scenes[lit] = os.path.join(out, f"scene_{'lit' if lit else 'unlit'}.toml")
        write_hybrid_scene(scenes[lit], HYBRID_CAMERA, lo, hi, lit, frames)

    report = {"summary": summary, "cpus": os.cpu_count(), "threads": threads,
              "load_average_start": os.getloadavg(), "resample_dims": args.resample, "rows": []}
    vtk_side = None
    if any(wanted(args, name) for name, _ in VTK_ROWS):
        vtk_side = VtkHybrid(series, lo, threads, args.resample)
        report.update(vtk_resample_s=vtk_side.resample_s, vtk_mask_s=vtk_side.mask_s,
                      vtk_tets=vtk_side.tets.GetNumberOfCells())
        print(f"VTK: {report['vtk_tets']} tetrahedra, AMR resampled to {args.resample}^3 in "
              f"{vtk_side.resample_s:.1f} s, near-body mask in {vtk_side.mask_s:.1f} s",
              flush=True)

    # hv's reference (--method reference) of both grids, one frame at the reference size.
    references = {}
    if args.reference_size:
        for lit in lightings:
            rgb, _, first = hv_render(args.bin, stores["both"], scenes[lit], out,
                                      f"reference_{'lit' if lit else 'unlit'}_{args.reference_size}",
                                      args.reference_size, ["--method", "reference"], 1, threads)
            references[lit] = rgb
            print(f"hv reference, lighting {'on' if lit else 'off'}, {args.reference_size}^2: "
                  f"{first:.0f} ms", flush=True)

    at_reference = {}
    for size in args.size:
        for lit in lightings:
            light = "on" if lit else "off"
            hv_images = {}
            for name, store, extra in HV_ROWS:
                if not wanted(args, name):
                    hv_images[name] = None
                    continue
                tag = f"{slug(name)}_{'lit' if lit else 'unlit'}_{size}"
                try:
                    rgb, times, first = hv_render(args.bin, stores[store], scenes[lit], out, tag,
                                                  size, extra, frames, threads)
                except subprocess.CalledProcessError as error:
                    # Recorded, not fatal: the other rows still measure (the smoke check fails).
                    row = {"renderer": name, "size": size, "lighting": light,
                           "error": f"hv-render exit {error.returncode}"}
                    report["rows"].append(row)
                    print(json.dumps(row), flush=True)
                    hv_images[name] = None
                    continue
                hv_images[name] = rgb
                row = {"renderer": name, "size": size, "lighting": light,
                       "ms": float(np.median(times)), "first_ms": first, "times_ms": times}
                if store == "both" and lit in references:
                    # Against the reference at its size: this row's frame at that size.
                    key = (name, lit)
                    if size == args.reference_size:
                        at_reference[key] = rgb
                    elif key not in at_reference:
                        at_reference[key] = hv_render(
                            args.bin, stores[store], scenes[lit], out,
                            f"{slug(name)}_{'lit' if lit else 'unlit'}_{args.reference_size}",
                            args.reference_size, extra, 1, threads)[0]
                    row["vs_reference"] = image_difference(at_reference[key], references[lit])
                report["rows"].append(row)
                print(json.dumps(row), flush=True)
            montage = []
            for name, what in VTK_ROWS:
                if not wanted(args, name):
                    continue
                tag = f"vtk_{what}_{'lit' if lit else 'unlit'}_{size}"
                rgb, times, first = vtk_side.render(what, size, HYBRID_CAMERA, lo, hi, lit,
                                                    args.repeat, os.path.join(out, tag + ".png"))
                row = {"renderer": name, "size": size, "lighting": light,
                       "ms": float(np.median(times)), "first_ms": first, "times_ms": times}
                peer = hv_images[VTK_PEER[what]]
                if peer is not None:
                    row["vs_hv"] = image_difference(rgb, peer)
                report["rows"].append(row)
                print(json.dumps(row), flush=True)
                montage += [np.zeros_like(rgb) if peer is None else peer, rgb]
            write_report(out, report)
            # Each VTK image beside its hv peer: both grids, near-body, AMR (display colours).
            if montage:
                write_display_png(
                    os.path.join(out, f"montage_{'lit' if lit else 'unlit'}_{size}.png"),
                    np.concatenate(montage, axis=1))
    report["load_average_end"] = os.getloadavg()
    write_report(out, report)
    table = hybrid_table(report, args.size, lightings)
    with open(os.path.join(out, "table.md"), "w") as f:
        f.write(table)
    print(table)
    if args.smoke:
        return smoke_check(report, out, args.repeat)
    return 0


def smoke_check(report, out, last_frame):
    """Every row rendered; hv's frames of both grids within 40 dB of its reference; each VTK
    image nearer its hv peer than a black image is by 5 dB (so both show the same volumes
    from the same camera with the same transfer function)."""
    failures = []
    for row in report["rows"]:
        what = f"{row['renderer']}, {row['size']}^2, lighting {row['lighting']}"
        if "error" in row:
            failures.append(f"{what}: {row['error']}")
            continue
        if "vs_reference" in row and row["vs_reference"]["psnr_db"] < 40.0:
            failures.append(f"{what}: {row['vs_reference']['psnr_db']:.1f} dB against hv's "
                            "reference (< 40)")
        if row["renderer"].startswith("VTK"):
            peer = VTK_PEER[dict((n, w) for n, w in VTK_ROWS)[row["renderer"]]]
            light = "lit" if row["lighting"] == "on" else "unlit"
            hv_png = os.path.join(out, f"{slug(peer)}_{light}_{row['size']}.{last_frame:04d}.png")
            if not os.path.exists(hv_png):
                continue  # the peer's own row has failed (reported there)
            hv_rgb = srgb_to_linear(read_png_rgb(hv_png))
            black = image_difference(np.zeros_like(hv_rgb), hv_rgb)["psnr_db"]
            if "vs_hv" not in row or row["vs_hv"]["psnr_db"] < black + 5.0:
                got = row.get("vs_hv", {}).get("psnr_db", float("nan"))
                failures.append(f"{what}: {got:.1f} dB against hv, a black image {black:.1f} dB")
    for failure in failures:
        print(f"smoke: {failure}", file=sys.stderr)
    print("smoke: " + (f"{len(failures)} failure(s)" if failures else "ok"))
    return 1 if failures else 0


def wanted(args, name):
    return not args.rows or any(part.lower() in name.lower() for part in args.rows)


def write_report(out, report):
    with open(os.path.join(out, "report.json.tmp"), "w") as f:
        json.dump(report, f, indent=2)
    os.replace(os.path.join(out, "report.json.tmp"), os.path.join(out, "report.json"))


def hybrid_table(report, sizes, lightings):
    """Markdown: one row per renderer, ms per frame at each size and lighting, and the image
    differences at the largest size."""
    columns = [(size, "on" if lit else "off") for lit in lightings for size in sizes]
    rows = {}
    for row in report["rows"]:
        rows.setdefault(row["renderer"], {})[(row["size"], row["lighting"])] = row
    header = ["renderer"] + [f"{s}² light {l} ms" for s, l in columns] + [
        "vs hv reference (PSNR dB, visible %)", "VTK vs its hv peer (PSNR dB, visible %)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, cells in rows.items():
        out = [name]
        for key in columns:
            if key in cells:
                out.append(f"{cells[key]['ms']:,.0f}" if "ms" in cells[key] else cells[key]["error"])
            else:
                out.append("")
        for what in ("vs_reference", "vs_hv"):
            parts = []
            for l in [("on" if lit else "off") for lit in lightings]:
                key = (sizes[-1], l)
                if key in cells and what in cells[key]:
                    d = cells[key][what]
                    parts.append(f"{l}: {d['psnr_db']:.1f}, {100 * d['visible_share']:.1f}")
            out.append("; ".join(parts))
        lines.append("| " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def annulus_main(args):
    if len(args.size) != 1:
        raise SystemExit("--case annulus takes one --size")
    size = args.size[0]
    os.makedirs(args.out, exist_ok=True)
    series = os.path.join(args.out, "series")
    shutil.rmtree(series, ignore_errors=True)
    os.makedirs(series)
    cells, lo, hi = write_annulus(os.path.join(series, "annulus.vtu"), args.radial, args.around,
                                  args.axial)
    write_pvd(os.path.join(series, "series.pvd"), "annulus.vtu")
    camera = {"position": (3.2, -4.0, 3.0), "focal_point": (0.0, 0.0, 0.0), "up": (0, 0, 1),
              "view_angle": 35.0, "frames": args.repeat + 1}
    unit_distance = 0.1
    scene = os.path.join(args.out, "scene.toml")
    write_scene(scene, size, camera, lo, hi, unit_distance)
    store = os.path.join(args.out, "run.hvs")
    subprocess.run([os.path.join(args.bin, "hv-preprocess"), os.path.join(series, "series.pvd"),
                    "-o", store, "--force", "--progress", "never", "-q"], check=True)

    vtk_png = os.path.join(args.out, "vtk.png")
    vtk_rgb, vtk_times, tet_count = render_vtk(os.path.join(series, "annulus.vtu"), size,
                                               camera, lo, hi, unit_distance, args.repeat, vtk_png)
    vtk_lin = vtk_rgb  # VTK integrated the linear table: its buffer holds linear values
    report = {"cells": cells, "tets": tet_count, "size": size, "cpus": os.cpu_count(),
              "vtk_ms": float(np.median(vtk_times)), "methods": {}}
    for method in ("multi", "single"):
        png, times = run_hv(args.bin, store, scene, args.out, method)
        hv_lin = srgb_to_linear(read_png_rgb(png))
        diff = hv_lin - vtk_lin
        rmse = float(np.sqrt(np.mean(diff ** 2)))
        psnr = float("inf") if rmse == 0 else 20.0 * math.log10(1.0 / rmse)
        ms = float(np.median(times))
        report["methods"][method] = {"hv_ms": ms, "vtk_over_hv": report["vtk_ms"] / ms,
                                     "rmse": rmse, "psnr_db": psnr,
                                     "max_abs": float(np.max(np.abs(diff)))}
        scaled = np.clip(np.abs(diff) * 10.0 * 255.0, 0, 255).astype(np.uint8)
        diff_image = vtk.vtkImageData()
        diff_image.SetDimensions(size, size, 1)
        arr = numpy_support.numpy_to_vtk(np.flipud(scaled).reshape(-1, 3), deep=True)
        diff_image.GetPointData().SetScalars(arr)
        writer = vtk.vtkPNGWriter()
        writer.SetFileName(os.path.join(args.out, f"diff_{method}_x10.png"))
        writer.SetInputData(diff_image)
        writer.Write()
    with open(os.path.join(args.out, "report.json"), "w") as f:
        json.dump(report, f, indent=2)
    print(json.dumps(report, indent=2))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--case", choices=("annulus", "hybrid"), default="annulus",
                        help="annulus: one hexahedral block (issue 5); hybrid: GMSH blocks over "
                             "a tiled AMR (issue 17)")
    parser.add_argument("--bin", default="build/bin", help="directory with hv-preprocess, hv-render")
    parser.add_argument("--out", default="bench-out/vtk_compare")
    parser.add_argument("--size", type=int, nargs="+", default=None,
                        help="image side(s); default 512 (annulus), 512 1024 (hybrid)")
    parser.add_argument("--repeat", type=int, default=None,
                        help="timed frames after the first; default 3 (annulus), 1 (hybrid)")
    annulus = parser.add_argument_group("annulus")
    annulus.add_argument("--radial", type=int, default=8)
    annulus.add_argument("--around", type=int, default=96)
    annulus.add_argument("--axial", type=int, default=8)
    hybrid = parser.add_argument_group("hybrid")
    hybrid.add_argument("--variant", choices=sorted(HYBRID_VARIANTS), default="small",
                        help="tiny: GMSH 'test' blocks (6K cells) over 14K AMR cells (smoke); "
                             "small: GMSH 'small' (93K) over 1.3M AMR cells in 316 patches")
    hybrid.add_argument("--lighting", choices=("off", "on", "both"), default="both")
    hybrid.add_argument("--reference-size", type=int, default=256,
                        help="image side of hv's reference for the PSNR columns (0: none)")
    hybrid.add_argument("--resample", type=int, default=256,
                        help="side of the image VTK resamples the AMR to (default 256)")
    hybrid.add_argument("--threads", type=int, default=0, help="hv and VTK threads (0: all cores)")
    hybrid.add_argument("--rows", nargs="+", default=None, metavar="TEXT",
                        help="only the rows whose name contains one of these (e.g. 'AMR alone')")
    hybrid.add_argument("--smoke", action="store_true",
                        help="the CTest's quick check: --variant tiny --size 64 --reference-size 64 "
                             "--resample 64, both lightings, then check the images (exit 1)")
    hybrid.add_argument("--reuse", action="store_true",
                        help="keep OUT's series and stores when they are of this variant")
    args = parser.parse_args()
    if args.smoke:
        args.case, args.variant, args.lighting = "hybrid", "tiny", "both"
        args.size, args.reference_size, args.resample = args.size or [64], 64, 64
    if args.size is None:
        args.size = [512] if args.case == "annulus" else [512, 1024]
    if args.repeat is None:
        args.repeat = 3 if args.case == "annulus" else 1
    if args.repeat < 1 or min(args.size) < 8:
        parser.error("--repeat must be >= 1 and --size >= 8")
    if args.case == "annulus":
        return annulus_main(args)
    return hybrid_main(args)


if __name__ == "__main__":
    sys.exit(main())
