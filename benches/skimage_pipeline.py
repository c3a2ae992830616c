#!/usr/bin/env python3
"""The image pipeline's steps written the way a careful scientist would in
scikit-image, to measure the speed floor: `rouleau analyze` stays at least
20x faster than this on the same files (docs/performance.md).

Steps per page (as docs/design.md, "The image side"): read; a least-squares
background plane removed; Gaussian blur; percentile stretch; Otsu threshold;
small objects and holes cleaned; skeletonize; cells as the labelled holes of
the membrane mask; interface pixels = skeleton pixels next to two different
cells; per interface a sine fit y = A sin(2 pi x / lam + phi) + c in its chord
frame (scipy curve_fit, lam free). Not a reference for the numbers, only for
the work.

usage: python3 benches/skimage_pipeline.py DIR [--rouleau target/release/rouleau]
prints seconds per image for both and the ratio.
"""
import glob
import os
import subprocess
import sys
import time

import numpy as np
import tifffile
from scipy import ndimage as ndi
from scipy.optimize import curve_fit
from skimage import filters, measure, morphology


def plane_removed(img):
    h, w = img.shape
    yy, xx = np.mgrid[0:h:4, 0:w:4]
    v = img[0:h:4, 0:w:4].ravel()
    a = np.c_[np.ones(v.size), xx.ravel(), yy.ravel()]
    coef, *_ = np.linalg.lstsq(a, v, rcond=None)
    below = v <= a @ coef
    coef, *_ = np.linalg.lstsq(a[below], v[below], rcond=None)
    y, x = np.mgrid[0:h, 0:w]
    return img - (coef[0] + coef[1] * x + coef[2] * y)


def sine(x, a, lam, phi, c):
    return a * np.sin(2 * np.pi * x / lam + phi) + c


def analyse(path):
    img = tifffile.imread(path).astype(np.float32)
    if img.ndim > 2:
        img = img.reshape(-1, *img.shape[-2:])
        img = img[np.argmax([ndi.laplace(p).var() for p in img])]
    img = filters.gaussian(plane_removed(img), sigma=1.0, preserve_range=True)
    lo, hi = np.percentile(img, [0.5, 99.9])
    img = np.clip((img - lo) / max(hi - lo, 1e-9), 0, 1)
    mask = img > filters.threshold_otsu(img)
    mask = morphology.remove_small_objects(mask, 20)
    skel = morphology.skeletonize(mask)
    cells = measure.label(~mask, connectivity=1)
    border = np.unique(np.r_[cells[0], cells[-1], cells[:, 0], cells[:, -1]])
    cells[np.isin(cells, border)] = 0
    fits = []
    ys, xs = np.nonzero(skel)
    pairs = {}
    for y, x in zip(ys, xs):
        win = cells[max(y - 2, 0) : y + 3, max(x - 2, 0) : x + 3]
        labs = np.unique(win[win > 0])
        if len(labs) == 2:
            pairs.setdefault(tuple(labs), []).append((x, y))
    for pts in pairs.values():
        p = np.array(pts, float)
        if len(p) < 8:
            continue
        d = p - p.mean(0)
        u, s, vt = np.linalg.svd(d, full_matrices=False)
        t = d @ vt[0]
        n = d @ vt[1]
        span = t.max() - t.min()
        try:
            popt, _ = curve_fit(sine, t, n, p0=[n.std() + 0.1, 2 * span, 0.0, 0.0], maxfev=2000)
            fits.append(abs(popt[0]))
        except RuntimeError:
            pass
    return fits


def main():
    args = sys.argv[1:]
    if not args:
        print(__doc__)
        sys.exit(2)
    folder = args[0]
    rouleau = args[args.index("--rouleau") + 1] if "--rouleau" in args else "target/release/rouleau"
    files = sorted(glob.glob(os.path.join(folder, "*.tif")))
    t0 = time.perf_counter()
    for f in files:
        analyse(f)
    py = (time.perf_counter() - t0) / len(files)
    def run(paths):
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([rouleau, "analyze", *paths, "--quiet", "--threads", "1", "--out", os.devnull],
                           check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            best = min(best, time.perf_counter() - t0)
        return best

    # The process's start and the first file's set-up, timed alone and
    # taken off, so the figure is the analysis of one more image.
    rs = (run(files) - run(files[:1])) / (len(files) - 1)
    print(f"{len(files)} files: scikit-image {py * 1e3:.1f} ms/image, rouleau (1 thread) "
          f"{rs * 1e3:.2f} ms/image, ratio {py / rs:.0f}x")


if __name__ == "__main__":
    main()
