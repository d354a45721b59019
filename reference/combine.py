#!/usr/bin/env python3
"""Averages independent Mitsuba references of one scene (made by mitsuba_reference.py with
different seeds), weighted by their sample counts, into one EXR and JSON; the combined 4x4-block
noise follows from each run's own estimate (independent runs: the weighted squares add).

Usage: python3 reference/combine.py OUT.exr RUN1.exr RUN2.exr ...   (each with its .json beside it)
"""
import json
import math
import os
import sys

import numpy as np


def main():
    out, runs = sys.argv[1], sys.argv[2:]
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    metas = [json.load(open(os.path.splitext(r)[0] + ".json")) for r in runs]
    total = sum(m["spp"] for m in metas)
    image = sum(np.array(mi.Bitmap(r), dtype=np.float64) * (m["spp"] / total) for r, m in zip(runs, metas))
    noise = math.sqrt(sum((m["spp"] / total * m["noise_4x4_relative_rmse"]) ** 2 for m in metas))
    tmp = out + ".tmp.exr"
    mi.Bitmap(image.astype(np.float32), pixel_format=mi.Bitmap.PixelFormat.RGB).write(tmp)
    os.replace(tmp, out)
    meta = dict(metas[0])
    meta.update({
        "spp": total,
        "seconds": round(sum(m["seconds"] for m in metas), 2),
        "seeds_combined": len(runs),
        "mean_rgb": [float(c) for c in image.reshape(-1, 3).mean(axis=0)],
        "noise_4x4_relative_rmse": round(noise, 5),
    })
    json.dump(meta, open(os.path.splitext(out)[0] + ".json", "w"), indent=2)
    print(json.dumps(meta))


if __name__ == "__main__":
    main()
