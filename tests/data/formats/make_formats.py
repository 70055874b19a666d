#!/usr/bin/python3
"""Write the format test volumes with the tools users have: VTK's own writers (MetaImage,
VTK XML ImageData in every data layout) and NiBabel (NIfTI-1, NIfTI-2, gzip). Every volume is
the same 5x4x3 grid, sample(i, j, k) = i + 5 j + 20 k, spacing (0.5, 1, 2); only the element
type varies. tests/test_formats.cpp reads the shipped copies always, and when python3-vtk9
and python3-nibabel are installed, runs this script into a scratch directory and reads
freshly written ones too.

usage: make_formats.py OUTDIR
"""
import os
import sys

import numpy as np

DIMS = (5, 4, 3)
SPACING = (0.5, 1.0, 2.0)


def grid(dtype):
    k, j, i = np.meshgrid(range(DIMS[2]), range(DIMS[1]), range(DIMS[0]), indexing="ij")
    return (i + 5 * j + 20 * k).astype(dtype)  # shape (z, y, x): x fastest in memory


def vtk_image(dtype):
    import vtk
    from vtk.util import numpy_support
    img = vtk.vtkImageData()
    img.SetDimensions(*DIMS)
    img.SetSpacing(*SPACING)
    arr = numpy_support.numpy_to_vtk(grid(dtype).ravel(), deep=True)
    arr.SetName("density")
    img.GetPointData().SetScalars(arr)
    return img


def write_vtk(out):
    import vtk
    for name, dtype, compressed in [("mha_uint8.mha", np.uint8, False), ("mha_int16_z.mha", np.int16, True),
                                    ("mhd_float.mhd", np.float32, False), ("mhd_uint16_z.mhd", np.uint16, True)]:
        w = vtk.vtkMetaImageWriter()
        w.SetFileName(os.path.join(out, name))
        if name.endswith(".mhd"):
            w.SetRAWFileName(os.path.join(out, name[:-4] + (".zraw" if compressed else ".raw")))
        w.SetCompression(compressed)
        w.SetInputData(vtk_image(dtype))
        w.Write()
    layouts = [("vti_ascii.vti", "ascii", None, np.float32), ("vti_binary.vti", "binary", None, np.int16),
               ("vti_binary_z.vti", "binary", "zlib", np.uint16), ("vti_appended_raw.vti", "appended-raw", None, np.uint8),
               ("vti_appended_raw_z.vti", "appended-raw", "zlib", np.float32),
               ("vti_appended_b64_z.vti", "appended-base64", "zlib", np.int16)]
    for name, mode, comp, dtype in layouts:
        w = vtk.vtkXMLImageDataWriter()
        w.SetFileName(os.path.join(out, name))
        w.SetInputData(vtk_image(dtype))
        if mode == "ascii":
            w.SetDataModeToAscii()
        elif mode == "binary":
            w.SetDataModeToBinary()
        else:
            w.SetDataModeToAppended()
            w.SetEncodeAppendedData(mode == "appended-base64")
        if comp:
            w.SetCompressorTypeToZLib()
        else:
            w.SetCompressorTypeToNone()
        w.Write()


def write_nibabel(out):
    import nibabel as nib
    affine = np.diag([SPACING[0], SPACING[1], SPACING[2], 1.0])
    for name, cls, dtype in [("nifti1_uint8.nii", nib.Nifti1Image, np.uint8), ("nifti1_int16.nii.gz", nib.Nifti1Image, np.int16),
                             ("nifti2_float.nii", nib.Nifti2Image, np.float32), ("nifti1_uint16.nii.gz", nib.Nifti1Image, np.uint16)]:
        data = np.transpose(grid(dtype), (2, 1, 0))  # nibabel indexes [x, y, z]
        img = cls(data, affine)
        img.header.set_data_dtype(dtype)
        nib.save(img, os.path.join(out, name))
    # scaled: stored int16 values v with slope 0.5, intercept 1 -> 0.5 v + 1
    data = np.transpose(grid(np.int16), (2, 1, 0))
    img = nib.Nifti1Image(data, affine)
    img.header.set_data_dtype(np.int16)
    img.header.set_slope_inter(0.5, 1.0)
    nib.save(img, os.path.join(out, "nifti1_scaled.nii"))


if __name__ == "__main__":
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    write_vtk(out)
    write_nibabel(out)
