#!/usr/bin/python3
"""Side-by-side: hv-render against VTK's software unstructured ray caster.

Issue 5's last benchmark: the same near-body mesh, camera, transfer function and image size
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
    cam = renderer.GetActiveCamera()
    cam.SetPosition(*camera["position"])
    cam.SetFocalPoint(*camera["focal_point"])
    cam.SetViewUp(*camera["up"])
    cam.SetViewAngle(camera["view_angle"])
    renderer.ResetCameraClippingRange()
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
    return np.flipud(pixels[:, :, :3]).astype(np.float64) / 255.0, times, tets.GetOutput().GetNumberOfCells()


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


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--bin", default="build/bin", help="directory with hv-preprocess, hv-render")
    parser.add_argument("--out", default="bench-out/vtk_compare")
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--radial", type=int, default=8)
    parser.add_argument("--around", type=int, default=96)
    parser.add_argument("--axial", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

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
    write_scene(scene, args.size, camera, lo, hi, unit_distance)

    store = os.path.join(args.out, "run.hvs")
    subprocess.run([os.path.join(args.bin, "hv-preprocess"), os.path.join(series, "series.pvd"),
                    "-o", store, "--force", "--progress", "never", "-q"], check=True)

    vtk_png = os.path.join(args.out, "vtk.png")
    vtk_rgb, vtk_times, tet_count = render_vtk(os.path.join(series, "annulus.vtu"), args.size,
                                               camera, lo, hi, unit_distance, args.repeat, vtk_png)
    vtk_lin = vtk_rgb  # VTK integrated the linear table: its buffer holds linear values
    report = {"cells": cells, "tets": tet_count, "size": args.size, "cpus": os.cpu_count(),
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
        diff_image.SetDimensions(args.size, args.size, 1)
        arr = numpy_support.numpy_to_vtk(np.flipud(scaled).reshape(-1, 3), deep=True)
        diff_image.GetPointData().SetScalars(arr)
        writer = vtk.vtkPNGWriter()
        writer.SetFileName(os.path.join(args.out, f"diff_{method}_x10.png"))
        writer.SetInputData(diff_image)
        writer.Write()
    with open(os.path.join(args.out, "report.json"), "w") as f:
        json.dump(report, f, indent=2)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    sys.exit(main())
