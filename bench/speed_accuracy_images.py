"""Image error against the reference for bench/speed_accuracy (system python: /usr/bin/python3).

Frames are hv-render's EXRs: linear, premultiplied, half RGBA. The error of an image against the
reference image of the same view and size is measured three ways:
  - RMSE over the four linear premultiplied RGBA channels of every pixel (the renderer's own
    quantity, DESIGN.md decision 9), and the PSNR it gives with peak 1: 20 log10(1 / RMSE);
  - the share of pixels with a visible difference: a pixel differs visibly when, composited over
    black and encoded to sRGB as a PNG frame is, one of its R, G, B or its alpha differs by more
    than VISIBLE_THRESHOLD (1/255, one 8-bit level) from the reference's.
"""

import math

import numpy as np
import OpenImageIO as oiio

VISIBLE_THRESHOLD = 1.0 / 255.0
PSNR_CAP_DB = 100.0  # identical images (RMSE 0) are reported at this value


def read_rgba(path):
    """The RGBA channels of an EXR as a float64 array (height, width, 4)."""
    image = oiio.ImageInput.open(str(path))
    if image is None:
        raise RuntimeError(f"{path}: cannot open: {oiio.geterror()}")
    try:
        spec = image.spec()
        names = list(spec.channelnames)
        pixels = image.read_image(format=oiio.FLOAT)
    finally:
        image.close()
    if pixels is None:
        raise RuntimeError(f"{path}: cannot read pixels")
    pixels = np.asarray(pixels, dtype=np.float64).reshape(spec.height, spec.width, spec.nchannels)
    try:
        order = [names.index(c) for c in ("R", "G", "B", "A")]
    except ValueError as err:
        raise RuntimeError(f"{path}: expected R, G, B, A channels, found {names}") from err
    return pixels[:, :, order]


def srgb_encode(linear):
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1.0 / 2.4) - 0.055)


def image_error(image, reference):
    """Dict of rmse, psnr_db, visible_share (0..1), nan_pixels for two RGBA arrays."""
    if image.shape != reference.shape:
        raise RuntimeError(f"image sizes differ: {image.shape} and {reference.shape}")
    nan_pixels = int(np.count_nonzero(~np.isfinite(image).all(axis=2)))
    image = np.nan_to_num(image, nan=1.0, posinf=1.0, neginf=1.0)
    diff = image - reference
    rmse = float(np.sqrt(np.mean(diff * diff)))
    psnr = PSNR_CAP_DB if rmse == 0.0 else min(PSNR_CAP_DB, 20.0 * math.log10(1.0 / rmse))
    # Premultiplied RGB is the colour over black; alpha is compared as it is stored.
    shown = np.concatenate([srgb_encode(image[:, :, :3]), np.clip(image[:, :, 3:], 0, 1)], axis=2)
    shown_ref = np.concatenate(
        [srgb_encode(reference[:, :, :3]), np.clip(reference[:, :, 3:], 0, 1)], axis=2)
    visible = np.abs(shown - shown_ref).max(axis=2) > VISIBLE_THRESHOLD
    return {
        "rmse": rmse,
        "psnr_db": psnr,
        "visible_share": float(np.mean(visible)),
        "nan_pixels": nan_pixels,
        "coverage": float(np.mean(reference[:, :, 3])),
    }


def under_count_share(image, reference, margin=0.02):
    """Share of covered reference pixels (alpha > 0.01) that the image leaves more transparent
    than the reference by more than `margin` in alpha: what a missed cell location loses."""
    covered = reference[:, :, 3] > 0.01
    if not covered.any():
        return 0.0
    under = (reference[:, :, 3] - image[:, :, 3]) > margin
    return float(np.count_nonzero(under & covered)) / float(np.count_nonzero(covered))
