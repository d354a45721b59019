#!/usr/bin/env python3
"""Differential harness: radray against Mitsuba 3 on rooms it did not design for itself.

For each seed, `radray-scenegen random SEED` builds a room of features drawn at random
(crates/scenegen/src/random.rs lists them: double-sided and duplicated geometry, pierced floors,
panes, glass, mirrors, suns, point and spot lights, slivers, thousands of tiny polygons, ...).
Each is rendered by radray with its defaults at 256x256 and by reference/mitsuba_reference.py
(Mitsuba's path tracer; its particle tracer too where a point, spot or sun reaches diffuse
surfaces through a specular one, which a path tracer cannot sample), and judged as the issue
says: relative RMSE of 4x4 blocks, the pixels that show an emitter (directly or through
specular surfaces, found by Mitsuba) left out, and the ratio of the means over the same pixels.

  scripts/differential.py --seeds 0:200 --dir target/differential --table docs/differential.md
  scripts/differential.py --seeds 17 --features pane,window_emitter   # one case, given features

References are cached beside the scenes (keyed by the scene file's SHA-256), so after a fix
`--stage radray` renders only radray again. Needs Mitsuba 3 (pip install mitsuba==3.9.1) and a
release build (cargo build --release --workspace).
"""
import argparse
import hashlib
import importlib.util
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DELTA_LIGHTS = {"sun", "point", "spot"}
SPECULAR = {"pane", "curved_pane", "glass_flat", "glass_smooth", "glass_panes", "mirror", "mirror_many", "glossy"}
TARGET_BLOCKS, TARGET_MEANS = 0.08, 0.03


def reference_module():
    spec = importlib.util.spec_from_file_location("mitsuba_reference", os.path.join(ROOT, "reference", "mitsuba_reference.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sha256(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def seeds_of(text):
    out = []
    for part in text.split(","):
        if ":" in part:
            a, b = part.split(":")
            out.extend(range(int(a), int(b)))
        else:
            out.append(int(part))
    return out


def generate(args, seed):
    path = os.path.join(args.dir, "scenes", f"{seed:04d}.glb")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    cmd = [args.scenegen, "random", str(seed), path] + ([args.features] if args.features else [])
    info = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    return path, info["features"]


def reference(args, seed, scene, features):
    """The Mitsuba reference of `scene` and its emitter mask, made once per scene file."""
    out = os.path.join(args.dir, "refs", f"{seed:04d}.exr")
    meta_path = os.path.splitext(out)[0] + ".json"
    mask_path = os.path.splitext(out)[0] + ".mask.npy"
    digest = sha256(scene)
    if os.path.exists(meta_path) and os.path.exists(mask_path):
        meta = json.load(open(meta_path))
        if meta.get("scene_sha256") == digest and meta.get("spp", 0) >= args.spp:
            return out, meta, np.load(mask_path)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    cmd = [sys.executable, os.path.join(ROOT, "reference", "mitsuba_reference.py"), scene, out, "--spp", str(args.spp), "--passes", "4"]
    if DELTA_LIGHTS & set(features) and SPECULAR & set(features):
        cmd += ["--ptracer-spp", str(args.spp)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    meta = json.load(open(meta_path))
    meta["scene_sha256"] = digest
    meta["features"] = features
    # The pixels that show an emitter, by Mitsuba's own geometry.
    ref = reference_module()
    import mitsuba as mi
    import tempfile
    doc, binary = ref.read_glb(scene)
    with tempfile.TemporaryDirectory() as work:
        scene_dict = ref.build_scene_dict(doc, binary, work, 256, 256)
        mask = ref.emitter_mask(mi, scene_dict)
    np.save(mask_path, mask)
    json.dump(meta, open(meta_path, "w"), indent=2)
    return out, meta, mask


def specular_mask(seed, scene, ref_path):
    """The pixels of `scene` that see a specular surface or a mask (the reference script's
    `specular_pixels`), cached beside its reference."""
    path = os.path.splitext(ref_path)[0] + ".specular.npy"
    if os.path.exists(path) and os.path.getmtime(path) >= os.path.getmtime(ref_path):
        return np.load(path)
    ref = reference_module()
    import mitsuba as mi
    import tempfile
    doc, binary = ref.read_glb(scene)
    with tempfile.TemporaryDirectory() as work:
        pixels = ref.specular_pixels(mi, ref.build_scene_dict(doc, binary, work, 256, 256))
    np.save(path, pixels)
    return pixels


def render(args, seed, scene):
    out = os.path.join(args.dir, "radray", f"{seed:04d}.exr")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    start = time.time()
    try:
        run = subprocess.run([args.radray, "render", scene, "--width", "256", "--height", "256", "-o", out], capture_output=True, text=True, timeout=args.timeout)
        code, log = run.returncode, run.stderr + run.stdout
    except subprocess.TimeoutExpired as e:
        code, log = "timeout", (e.stderr or b"").decode(errors="replace") if isinstance(e.stderr, bytes) else (e.stderr or "")
    seconds = time.time() - start
    open(os.path.splitext(out)[0] + ".log", "w").write(log)
    warnings = [line[len("warning: "):] for line in log.splitlines() if line.startswith("warning: ")]
    return out, code, seconds, warnings


def read_rgb(path):
    import mitsuba as mi
    bmp = mi.Bitmap(path)
    names = [bmp.struct_()[k].name for k in range(bmp.channel_count())]
    pixels = np.array(bmp, dtype=np.float64)
    return pixels[..., [names.index(c) for c in ("R", "G", "B")]]


def judge(test, reference, mask, block=4):
    """Relative RMSE of block x block means outside the emitters' blocks, per pixel likewise,
    and the ratio of the means (per channel) over the pixels kept."""
    h, w = mask.shape
    bh, bw = h // block, w // block
    blocks = lambda a: a[:bh * block, :bw * block].reshape(bh, block, bw, block, -1).mean(axis=(1, 3))
    keep = ~mask[:bh * block, :bw * block].reshape(bh, block, bw, block).any(axis=(1, 3))
    t, r = blocks(test)[keep], blocks(reference)[keep]
    scale = r.mean()
    err = float(np.sqrt(((t - r) ** 2).mean()) / scale) if scale > 0 else float("nan")
    pixels = np.repeat(np.repeat(keep, block, axis=0), block, axis=1)
    tm, rm = test[:bh * block, :bw * block][pixels].mean(axis=0), reference[:bh * block, :bw * block][pixels].mean(axis=0)
    ratio = [float(a / b) if b > 0 else float("nan") for a, b in zip(tm, rm)]
    return err, ratio, float(keep.mean())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0:200")
    ap.add_argument("--features", help="build every seed with exactly these features (comma-separated) instead of random ones")
    ap.add_argument("--dir", default=os.path.join(ROOT, "target", "differential"))
    ap.add_argument("--spp", type=int, default=2048, help="Mitsuba's samples a pixel (4 passes; the noise is measured from them)")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds radray may take on one scene")
    ap.add_argument("--stage", choices=["all", "refs", "radray"], default="all", help="refs: make the references only; radray: render and judge only where references exist")
    ap.add_argument("--radray", default=os.path.join(ROOT, "target", "release", "radray"))
    ap.add_argument("--scenegen", default=os.path.join(ROOT, "target", "release", "scenegen"))
    ap.add_argument("--table", help="write the table (Markdown) here")
    args = ap.parse_args()
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        for cand in ("/usr/lib/llvm-19/lib/libLLVM.so", "/usr/lib/x86_64-linux-gnu/libLLVM-19.so.1", "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"):
            if os.path.exists(cand):
                os.environ["DRJIT_LIBLLVM_PATH"] = cand
                break
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    results_path = os.path.join(args.dir, "results.json")
    results = json.load(open(results_path)) if os.path.exists(results_path) else {}
    for seed in seeds_of(args.seeds):
        scene, features = generate(args, seed)
        row = {"seed": seed, "features": features}
        if args.stage in ("all", "refs"):
            t = time.time()
            ref_path, meta, mask = reference(args, seed, scene, features)
            print(f"seed {seed}: reference in {time.time() - t:.0f} s", flush=True)
        else:
            ref_path = os.path.join(args.dir, "refs", f"{seed:04d}.exr")
            meta_path = os.path.splitext(ref_path)[0] + ".json"
            if not os.path.exists(meta_path) or json.load(open(meta_path)).get("scene_sha256") != sha256(scene):
                print(f"seed {seed}: no reference for this scene; skipped", flush=True)
                continue
            meta, mask = json.load(open(meta_path)), np.load(os.path.splitext(ref_path)[0] + ".mask.npy")
        if args.stage == "refs":
            continue
        out, code, seconds, warnings = render(args, seed, scene)
        noise = meta.get("noise_4x4_relative_rmse")
        if meta.get("ptracer"):
            noise = max(noise or 0.0, meta["ptracer"].get("noise_4x4_relative_rmse") or 0.0)
        row.update({"radray_seconds": round(seconds, 1), "exit": code, "warnings": warnings, "mitsuba_seconds": meta.get("seconds", 0) + (meta.get("ptracer") or {}).get("seconds", 0), "reference_noise": noise, "spp": meta.get("spp")})
        if DELTA_LIGHTS & set(features) and SPECULAR & set(features):
            # The reference cannot be trusted where a pixel sees a mirror, pane, glass or
            # metal here: what it shows may be lit by a point, spot or sun through a specular
            # surface (a caustic), which the path tracer cannot find and the particle tracer
            # cannot bring to the camera through the specular surface in front. Left out.
            mask = mask | specular_mask(seed, scene, ref_path)
        if code == 0:
            err, ratio, kept = judge(read_rgb(out), read_rgb(ref_path), mask)
            row.update({"blocks": round(err, 4), "means": [round(r, 4) for r in ratio], "kept": round(kept, 3)})
        results[str(seed)] = row
        json.dump(results, open(results_path, "w"), indent=1)
        print(f"seed {seed}: {', '.join(features)}: " + (f"blocks {row['blocks']:.3f}, means {row['means']}, radray {seconds:.1f} s" if code == 0 else f"radray exit {code} after {seconds:.0f} s"), flush=True)
    if args.table:
        write_table(results, args.table)


def verdict(row):
    if row.get("exit") != 0:
        return "no image"
    worst_mean = max(abs(m - 1.0) for m in row["means"])
    # The loader's geometry warnings (non-manifold edges, T-junctions, sheets) say what the
    # file holds, not why the image is off: a miss is a miss whatever the log said.
    if worst_mean > TARGET_MEANS:
        return "FAIL"
    if row["blocks"] <= TARGET_BLOCKS:
        return "ok"
    # The reference's own noise adds to the error in quadrature (they are independent): past
    # the target, what is left of it decides, and a reference noisier than the target cannot.
    noise = row.get("reference_noise") or 0.0
    if noise > TARGET_BLOCKS:
        return "reference too noisy"
    return "ok within noise" if less_noise(row) <= TARGET_BLOCKS else "FAIL"


def less_noise(row):
    """The blocks' error with the reference's own noise taken out in quadrature."""
    noise = row.get("reference_noise") or 0.0
    return math.sqrt(max(0.0, row["blocks"] ** 2 - noise ** 2))



def write_table(results, path):
    rows = sorted(results.values(), key=lambda r: r["seed"])
    judged = [r for r in rows if r.get("exit") == 0]
    lines = ["# radray against Mitsuba on generated rooms", "",
             "Made by `scripts/differential.py` (see its docstring): each row is one room of `radray-scenegen random SEED`, rendered by radray at its defaults (256x256) and by Mitsuba 3.9.1. `blocks`: relative RMSE of 4x4 blocks outside the emitters; `means`: radray's mean over Mitsuba's on the same pixels (worst channel); `noise`: the reference's own 4x4-block noise; `less noise`: the blocks' error with that noise taken out in quadrature (the two are independent), which judges a scene past 8% on blocks; a reference noisier than 8% cannot judge it. Where a point, spot or sun shares a room with a specular surface, the pixels that see a specular surface are left out (`kept`: the share of blocks judged): what they show may be lit through a specular surface, which neither of Mitsuba's tracers brings to the camera through the specular surface in front. Targets: blocks within 8%, means within 3%.", ""]
    counts = {}
    for r in rows:
        counts[verdict(r)] = counts.get(verdict(r), 0) + 1
    lines.append(f"{len(rows)} scenes: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + ".")
    if judged:
        errs = sorted(r["blocks"] for r in judged)
        lines.append(f"Blocks: median {errs[len(errs) // 2]:.1%}, 90th percentile {errs[int(len(errs) * 0.9)]:.1%}, worst {errs[-1]:.1%}. radray's time: median {sorted(r['radray_seconds'] for r in judged)[len(judged) // 2]:.1f} s; Mitsuba's median {sorted(r['mitsuba_seconds'] for r in judged)[len(judged) // 2]:.0f} s.")
    # Which features the misses have in common.
    misses = [r for r in rows if verdict(r) not in ("ok", "ok within noise")]
    if misses:
        freq = {}
        for r in misses:
            for f in r["features"]:
                freq[f] = freq.get(f, 0) + 1
        total = {}
        for r in rows:
            for f in r["features"]:
                total[f] = total.get(f, 0) + 1
        top = sorted(freq, key=lambda f: -freq[f] / total[f])[:8]
        lines.append("Features of the scenes outside the targets (misses / scenes with it): " + ", ".join(f"{f} {freq[f]}/{total[f]}" for f in top) + ".")
    lines += ["", "| seed | features | blocks | means (worst) | noise | less noise | kept | radray s | Mitsuba s | verdict | warnings |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("exit") == 0:
            worst = max(r["means"], key=lambda m: abs(m - 1.0))
            cells = [f"{r['blocks']:.1%}", f"{worst:.3f}", f"{less_noise(r):.1%}", f"{r.get('kept', 1.0):.0%}"]
        else:
            cells = [f"exit {r.get('exit')}", "", "", ""]
        noise = f"{r['reference_noise']:.1%}" if r.get("reference_noise") else ""
        warn = "; ".join(w[:80] for w in r.get("warnings", [])[:2])
        lines.append(f"| {r['seed']} | {', '.join(r['features'])} | {cells[0]} | {cells[1]} | {noise} | {cells[2]} | {cells[3]} | {r.get('radray_seconds', '')} | {r.get('mitsuba_seconds', 0):.0f} | {verdict(r)} | {warn} |")
    open(path, "w").write("\n".join(lines) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
