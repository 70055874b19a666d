#!/usr/bin/python3
"""Render a threshold scene with one of VTK's exact-class (cell-projection / unstructured)
volume mappers, for bench/error_time: the renderers in RZSweep's own class, not samplers.

VTK's unstructured mappers take tetrahedra, so the grid is first cut down to the cells that
can show anything (a cell whose eight samples all lie at or below the threshold is transparent
under the threshold preset: parzsweep skips the same cells) and those cells are cut into
tetrahedra (vtkDataSetTriangleFilter). The field is then linear per tetrahedron, not
trilinear per cell: part of these mappers' error against the trilinear reference is that.

The scene conventions (camera, transfer function, the extinction-linear opacity model) are
those of design.md section 3.8, as ../shared/peers/vtk_render.py applies them to VTK.

  xvfb-run -a -s '-screen 0 1280x1024x24' /usr/bin/python3 bench/vtk_exact.py SCENE.json \
      --mapper zsweep|projected-tetrahedra|ray-cast [--size 512] [--frames 1] [--out IMAGE.png]

Prints one JSON line: the mapper, tetrahedra, set-up (threshold and tetrahedralisation), the
first frame and the median of the timed frames, in seconds.
"""
import argparse
import json
import math
import os
import statistics
import sys
import time

MAPPERS = ('zsweep', 'projected-tetrahedra', 'ray-cast')


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('scene')
    ap.add_argument('--mapper', choices=MAPPERS, required=True)
    ap.add_argument('--size', type=int, default=0, help='square image side (default: the scene\'s image size)')
    ap.add_argument('--frames', type=int, default=1, help='timed frames after the first (default 1)')
    ap.add_argument('--out', default='', help='write the last frame as 8-bit PNG')
    ap.add_argument('--all-cells', action='store_true',
                    help='tetrahedralise every cell, not only those that can show anything')
    ap.add_argument('--integrator', choices=('default', 'linear', 'partial-pre', 'pre', 'homogeneous'), default='default',
                    help='ray integrator of the zsweep and ray-cast mappers (default: VTK\'s choice)')
    return ap.parse_args()


def read_nhdr(path):
    """The NRRD header keys this bench needs (the shared data's detached headers)."""
    import numpy as np
    hdr = {}
    with open(path) as f:
        for line in f:
            if ':' in line and not line.startswith('#'):
                k, _, v = line.partition(':')
                hdr[k.strip()] = v.strip()
    types = {'uint8': 'u1', 'unsigned char': 'u1', 'uchar': 'u1', 'uint16': 'u2', 'ushort': 'u2',
             'unsigned short': 'u2', 'int16': 'i2', 'short': 'i2', 'float': 'f4', 'float32': 'f4'}
    if hdr.get('type') not in types:
        sys.exit(f'vtk_exact: {path}: unsupported type {hdr.get("type")!r}')
    order = '>' if hdr.get('endian', 'little') == 'big' else '<'
    dims = [int(x) for x in hdr['sizes'].split()]
    spacing = [float(x) for x in hdr['spacings'].split()] if 'spacings' in hdr else [1.0, 1.0, 1.0]
    raw = os.path.join(os.path.dirname(path), hdr['data file'])
    data = np.fromfile(raw, dtype=order + types[hdr['type']])
    if data.size != dims[0] * dims[1] * dims[2]:
        sys.exit(f'vtk_exact: {raw}: expected {dims[0] * dims[1] * dims[2]} samples, found {data.size}')
    return data.astype(data.dtype.newbyteorder('=')), dims, spacing


def main():
    args = parse_args()
    scene_path = os.path.abspath(args.scene)
    scene = json.load(open(scene_path))
    vol = scene['volume']
    if not vol.get('path', '').endswith('.nhdr'):
        sys.exit('vtk_exact: only scenes with a volume.path .nhdr file are supported')
    tf = scene.get('transfer_function', {})
    if tf.get('preset') != 'threshold':
        sys.exit('vtk_exact: only the threshold transfer-function preset is supported')

    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonCore import vtkUnsignedCharArray, vtkVersion
    from vtkmodules.vtkCommonDataModel import vtkDataObject, vtkImageData, vtkPiecewiseFunction
    from vtkmodules.vtkFiltersCore import vtkThreshold
    from vtkmodules.vtkFiltersGeneral import vtkDataSetTriangleFilter
    from vtkmodules.vtkIOImage import vtkPNGWriter
    from vtkmodules.vtkRenderingCore import (vtkColorTransferFunction, vtkRenderer, vtkRenderWindow, vtkVolume,
                                             vtkVolumeProperty, vtkWindowToImageFilter)
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (the render window)
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401  (vtkProjectedTetrahedraMapper's OpenGL side)
    from vtkmodules.vtkRenderingVolume import (vtkProjectedTetrahedraMapper, vtkUnstructuredGridVolumeRayCastMapper,
                                               vtkUnstructuredGridVolumeZSweepMapper)

    data, dims, spacing = read_nhdr(os.path.join(os.path.dirname(scene_path), vol['path']))
    spacing = vol.get('spacing', spacing)
    img = vtkImageData()
    img.SetDimensions(*dims)
    img.SetSpacing(*spacing)
    scalars = numpy_support.numpy_to_vtk(data, deep=True)
    scalars.SetName('scalars')
    img.GetPointData().SetScalars(scalars)

    lo, hi = float(data.min()), float(data.max())
    t = float(tf['threshold'])
    t0 = time.perf_counter()
    # keep a cell when any of its samples lies above the threshold: the others are transparent
    thr = vtkThreshold()
    thr.SetInputData(img)
    thr.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, 'scalars')
    thr.SetAllScalars(0)
    thr.SetLowerThreshold(math.nextafter(t, math.inf))
    thr.SetUpperThreshold(hi + 1)
    thr.SetThresholdFunction(vtkThreshold.THRESHOLD_BETWEEN)
    tets = vtkDataSetTriangleFilter()
    if args.all_cells:
        tets.SetInputData(img)
    else:
        tets.SetInputConnection(thr.GetOutputPort())
    tets.TetrahedraOnlyOn()
    tets.Update()
    grid = tets.GetOutput()
    setup_s = time.perf_counter() - t0

    # the transfer function in parzsweep's model: extinction linear between control points
    opacity = [[lo, 0.0], [t, 0.0], [hi, min(float(tf.get('max_opacity', 0.5)), 1 - 2 ** -40)]]
    otf, ctf = vtkPiecewiseFunction(), vtkColorTransferFunction()
    for (s0, a0), (s1, a1) in zip(opacity, opacity[1:]):
        e0, e1 = -math.log1p(-a0), -math.log1p(-a1)
        for i in range(64):
            u = i / 64
            otf.AddPoint(s0 + u * (s1 - s0), -math.expm1(-(e0 + u * (e1 - e0))))
    otf.AddPoint(*opacity[-1])
    ctf.AddRGBPoint(lo, 0, 0, 0)
    ctf.AddRGBPoint(hi, 1, 1, 1)
    prop = vtkVolumeProperty()
    prop.SetScalarOpacity(otf)
    prop.SetColor(ctf)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOff()
    prop.SetScalarOpacityUnitDistance(float(tf.get('unit_distance', 1.0)))

    mapper = {'zsweep': vtkUnstructuredGridVolumeZSweepMapper, 'projected-tetrahedra': vtkProjectedTetrahedraMapper,
              'ray-cast': vtkUnstructuredGridVolumeRayCastMapper}[args.mapper]()
    mapper.SetInputData(grid)
    if args.integrator != 'default' and args.mapper != 'projected-tetrahedra':
        from vtkmodules import vtkRenderingVolume as rv
        mapper.SetRayIntegrator({'linear': rv.vtkUnstructuredGridLinearRayIntegrator,
                                 'partial-pre': rv.vtkUnstructuredGridPartialPreIntegration,
                                 'pre': rv.vtkUnstructuredGridPreIntegration,
                                 'homogeneous': rv.vtkUnstructuredGridHomogeneousRayIntegrator}[args.integrator]())
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)
    ren = vtkRenderer()
    ren.AddVolume(volume)
    ren.SetBackground(0, 0, 0)
    W = H = args.size
    if not W:
        W, H = int(scene.get('image', {}).get('width', 512)), int(scene.get('image', {}).get('height', 512))
    win = vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(W, H)
    win.AddRenderer(ren)

    # camera: design.md section 3.8 (vtkCamera's conventions, orthographic scale = bounding radius)
    cs = scene.get('camera', {})
    b = img.GetBounds()
    centre = [(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2]
    radius = 0.5 * math.sqrt((b[1] - b[0]) ** 2 + (b[3] - b[2]) ** 2 + (b[5] - b[4]) ** 2)
    if cs.get('projection', 'orthographic') != 'orthographic':
        sys.exit('vtk_exact: only orthographic scenes are supported')
    cam = ren.GetActiveCamera()
    cam.SetFocalPoint(*centre)
    cam.SetPosition(centre[0], centre[1], centre[2] + 4 * radius)
    cam.SetViewUp(0, 1, 0)
    cam.Azimuth(float(cs.get('azimuth', 0.0)))
    cam.Elevation(float(cs.get('elevation', 0.0)))
    cam.OrthogonalizeViewUp()
    cam.Roll(float(cs.get('roll', 0.0)))
    cam.ParallelProjectionOn()
    cam.SetParallelScale(radius / float(cs.get('zoom', 1.0)))
    ren.ResetCameraClippingRange()

    px = vtkUnsignedCharArray()

    def render():
        win.Render()
        win.GetPixelData(0, 0, 0, 0, 0, px, 0)  # a 1-pixel read-back waits for the frame

    t0 = time.perf_counter()
    render()
    first_s = time.perf_counter() - t0
    walls = []
    for _ in range(args.frames):
        mapper.Modified()
        t0 = time.perf_counter()
        render()
        walls.append(time.perf_counter() - t0)
    if args.out:
        w2i = vtkWindowToImageFilter()
        w2i.SetInput(win)
        w2i.ReadFrontBufferOff()
        w2i.Update()
        pw = vtkPNGWriter()
        pw.SetFileName(args.out)
        pw.SetInputConnection(w2i.GetOutputPort())
        pw.Write()
    print(json.dumps(dict(peer='vtk-' + args.mapper, vtk=vtkVersion.GetVTKVersion(), scene=args.scene,
                          image=[W, H], integrator=args.integrator, all_cells=args.all_cells, tetrahedra=grid.GetNumberOfCells(), setup_s=round(setup_s, 4),
                          first_s=round(first_s, 4),
                          median_s=round(statistics.median(walls), 4) if walls else round(first_s, 4),
                          out=args.out or None)))


if __name__ == '__main__':
    main()
