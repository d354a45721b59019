#!/usr/bin/env python3
"""Independent reference renders for radray, made with Mitsuba 3's path tracer.

Reads a radray scene (.glb, following ../shared/SCENES.md) with its own small GLB parser, so the
reference does not depend on radray's loader; converts each mesh to PLY; renders it with the
`path` integrator (unbounded depth, Russian roulette), a box pixel filter and the scene's glTF
camera; and writes a linear-RGB EXR plus a JSON file with the version, sample count and time.

Supported here: every SCENES.md material: one-sided or `twosided` Lambertian surfaces,
translucent diffuse (a diffuse-transmission BSDF defined below in Python, as Mitsuba 3 has none),
front-face area emitters,
mirrors (`conductor`, material none), glossy metals (`roughconductor`, GGX, alpha = roughness^2),
thin windows (`thindielectric`) and glass (`dielectric`); and `KHR_lights_punctual` lights:
`point` (intensity W/sr), `directional` (irradiance W/m^2) and `spot`, whose glTF falloff
(`a = clamp((cos - cos outer) / (cos inner - cos outer), 0, 1)`, intensity times a^2) is
reproduced exactly by Mitsuba's `spot` with its linear transition shrunk to nothing and a
projected texture of a^2 (`spot_falloff_texture`). `range` is refused (Mitsuba has no window).
A light behind a thin pane is reached only by particles (the path tracer's shadow rays stop
at a delta surface): render such scenes with `--ptracer-spp`. Shadow rays stop at alpha masks
too, so in a scene with one the path tracer sees point lights and suns as tiny area lights
(`for_path_tracer`).

Usage:
  python3 reference/mitsuba_reference.py scenes/cornell.glb reference/cornell.exr \
      --width 256 --height 256 --spp 8192
Fast variant: `llvm_ad_rgb` needs libLLVM >= 17 (Debian: apt-get install libllvm19; the script
finds /usr/lib/llvm-19/lib/libLLVM.so by itself); otherwise `--variant scalar_rgb`.
"""
import argparse
import json
import math
import os
import struct
import sys
import tempfile
import time

import numpy as np


def read_glb(path):
    data = open(path, "rb").read()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2, "not a GLB 2.0 file"
    offset, doc, binary = 12, None, b""
    while offset < length:
        chunk_len, chunk_type = struct.unpack_from("<I4s", data, offset)
        chunk = data[offset + 8: offset + 8 + chunk_len]
        if chunk_type == b"JSON":
            doc = json.loads(chunk)
        elif chunk_type == b"BIN\0":
            binary = chunk
        offset += 8 + chunk_len
    return doc, binary


COMPONENTS = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5122: np.int16, 5121: np.uint8, 5120: np.int8}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def view_bytes(doc, binary, view_index):
    view = doc["bufferViews"][view_index]
    if view.get("buffer", 0) != 0:
        sys.exit("reference: only the GLB's own buffer is read")
    start = view.get("byteOffset", 0)
    return binary[start:start + view["byteLength"]], view.get("byteStride")


def accessor_array(doc, binary, index):
    """An accessor as floats (normalized integers scaled as glTF says) or, for indices, ints:
    strided and sparse accessors included, as real files write them."""
    acc = doc["accessors"][index]
    dtype = np.dtype(COMPONENTS[acc["componentType"]]).newbyteorder("<")
    width = WIDTHS[acc["type"]]
    count = acc["count"]
    if "bufferView" in acc:
        data, stride = view_bytes(doc, binary, acc["bufferView"])
        offset = acc.get("byteOffset", 0)
        stride = stride or dtype.itemsize * width
        rows = np.ndarray((count, width), dtype=dtype, buffer=data, offset=offset, strides=(stride, dtype.itemsize))
        arr = np.array(rows)
    else:
        arr = np.zeros((count, width), dtype=dtype)
    sparse = acc.get("sparse")
    if sparse:
        idx_dtype = np.dtype(COMPONENTS[sparse["indices"]["componentType"]]).newbyteorder("<")
        idata, _ = view_bytes(doc, binary, sparse["indices"]["bufferView"])
        where = np.frombuffer(idata, dtype=idx_dtype, count=sparse["count"], offset=sparse["indices"].get("byteOffset", 0))
        vdata, _ = view_bytes(doc, binary, sparse["values"]["bufferView"])
        values = np.frombuffer(vdata, dtype=dtype, count=sparse["count"] * width, offset=sparse["values"].get("byteOffset", 0)).reshape(-1, width)
        arr = arr.copy()
        arr[where.astype(np.int64)] = values
    if acc.get("normalized"):
        info = np.iinfo(dtype)
        arr = np.maximum(arr.astype(np.float64) / info.max, -1.0)
    return arr if width > 1 else arr.reshape(-1)


def quat_to_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def node_matrix(node):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T
    m = np.eye(4)
    s = np.diag(node.get("scale", [1, 1, 1]))
    r = quat_to_matrix(node.get("rotation", [0, 0, 0, 1]))
    m[:3, :3] = r @ s
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def slerp(a, b, u):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    d = float(np.dot(a, b))
    if d < 0.0:  # the short way round, as radray and glTF's viewers turn
        b, d = -b, -d
    if d > 0.9995:
        q = a + u * (b - a)
    else:
        theta = math.acos(d)
        q = (math.sin((1 - u) * theta) * a + math.sin(u * theta) * b) / math.sin(theta)
    return q / np.linalg.norm(q)


def pose_at(doc, binary, t):
    """Sets every node the first animation moves to its pose at t seconds (step and linear
    channels: the ones radray's committed walks use; a cubic spline is refused)."""
    animations = doc.get("animations", [])
    if not animations:
        sys.exit("reference: --time needs an animation, and the scene has none")
    anim = animations[0]
    for ch in anim["channels"]:
        sampler = anim["samplers"][ch["sampler"]]
        kind = sampler.get("interpolation", "LINEAR")
        if kind not in ("LINEAR", "STEP"):
            sys.exit(f"reference: --time does not evaluate {kind} channels")
        path = ch["target"]["path"]
        if path not in ("translation", "rotation", "scale"):
            continue
        times = accessor_array(doc, binary, sampler["input"])
        values = accessor_array(doc, binary, sampler["output"])
        k = int(np.searchsorted(times, t, side="right")) - 1
        if k < 0:
            v = values[0]
        elif k >= len(times) - 1:
            v = values[-1]
        elif kind == "STEP":
            v = values[k]
        else:
            u = (t - times[k]) / (times[k + 1] - times[k])
            v = slerp(values[k], values[k + 1], u) if path == "rotation" else values[k] + u * (values[k + 1] - values[k])
        doc["nodes"][ch["target"]["node"]][path] = [float(c) for c in v]


def walk(doc, node_index, parent, out):
    node = doc["nodes"][node_index]
    world = parent @ node_matrix(node)
    out.append((node_index, world))
    for child in node.get("children", []):
        walk(doc, child, world, out)


def write_ply(path, positions, faces, normals=None, uvs=None):
    with open(path, "wb") as f:
        f.write(b"ply\nformat binary_little_endian 1.0\n")
        f.write(b"element vertex %d\nproperty float x\nproperty float y\nproperty float z\n" % len(positions))
        columns = [positions]
        if normals is not None:
            f.write(b"property float nx\nproperty float ny\nproperty float nz\n")
            columns.append(normals)
        if uvs is not None:
            f.write(b"property float u\nproperty float v\n")
            columns.append(uvs)
        f.write(b"element face %d\nproperty list uchar int vertex_indices\nend_header\n" % len(faces))
        f.write(np.hstack(columns).astype("<f4").tobytes())
        rows = np.empty(len(faces), dtype=[("n", "u1"), ("i", "<i4", 3)])
        rows["n"] = 3
        rows["i"] = faces
        f.write(rows.tobytes())


class Textures:
    """The glTF textures a material uses, as files Mitsuba reads: each image decoded once
    (sRGB to linear for colours, alpha as it is), multiplied by the material's factor and
    written as a linear EXR, so that Mitsuba's bilinear lookup filters linear values, as glTF
    says; an alpha mask as a binary opacity map, the cutoff applied to the bilinearly filtered
    alpha on a grid four times finer than the image's."""

    def __init__(self, doc, binary, workdir):
        self.doc, self.binary, self.workdir = doc, binary, workdir
        self.images = {}
        self.count = 0

    def image(self, texture_index):
        import mitsuba as mi
        if texture_index in self.images:
            return self.images[texture_index]
        source = self.doc["textures"][texture_index].get("source")
        if source is None:
            sys.exit(f"reference: textures[{texture_index}] has no source image")
        img = self.doc["images"][source]
        if "bufferView" in img:
            data, _ = view_bytes(self.doc, self.binary, img["bufferView"])
        elif img.get("uri", "").startswith("data:"):
            import base64
            data = base64.b64decode(img["uri"].split(",", 1)[1])
        else:
            sys.exit(f"reference: images[{source}] is an external file; pack the scene as a GLB")
        path = os.path.join(self.workdir, f"image{source}")
        with open(path, "wb") as f:
            f.write(bytes(data))
        bmp = mi.Bitmap(path)
        srgb = bmp.srgb_gamma()
        linear = bmp.convert(mi.Bitmap.PixelFormat.RGBA, mi.Struct.Type.Float32, srgb_gamma=False)
        pixels = np.array(linear, dtype=np.float64)
        self.images[texture_index] = (pixels, srgb)
        return self.images[texture_index]

    def wrap(self, texture_index):
        sampler = self.doc["textures"][texture_index].get("sampler")
        mode = self.doc["samplers"][sampler].get("wrapS", 10497) if sampler is not None else 10497
        return {10497: "repeat", 33648: "mirror", 33071: "clamp"}[mode]

    def write(self, pixels, name):
        import mitsuba as mi
        self.count += 1
        path = os.path.join(self.workdir, f"{name}{self.count}.exr")
        mi.Bitmap(pixels.astype(np.float32), pixel_format=mi.Bitmap.PixelFormat.RGB).write(path)
        return path

    def colour(self, info, factor):
        """`info` (a textureInfo) times the linear RGB `factor`, as a Mitsuba texture."""
        pixels, _ = self.image(info["index"])
        rgb = pixels[..., :3] * np.asarray(factor, dtype=np.float64)
        return {"type": "bitmap", "filename": self.write(rgb, "colour"), "raw": True, "filter_type": "bilinear", "wrap_mode": self.wrap(info["index"])}

    def opacity(self, info, alpha_factor, cutoff):
        """The mask of `info`'s alpha times `alpha_factor` at `cutoff`, as a binary texture."""
        pixels, _ = self.image(info["index"])
        alpha = pixels[..., 3] * alpha_factor
        h, w = alpha.shape
        k = 4
        # Bilinear lookup at the centres of a k-times finer grid (texel centres at (i + 0.5) / w),
        # with the texture's wrap, then the cutoff.
        ys = (np.arange(h * k) + 0.5) / (h * k) * h - 0.5
        xs = (np.arange(w * k) + 0.5) / (w * k) * w - 0.5
        y0, x0 = np.floor(ys).astype(int), np.floor(xs).astype(int)
        fy, fx = ys - y0, xs - x0
        mode = self.wrap(info["index"])
        def idx(i, n):
            if mode == "clamp":
                return np.clip(i, 0, n - 1)
            if mode == "mirror":
                i = np.mod(i, 2 * n)
                return np.where(i < n, i, 2 * n - 1 - i)
            return np.mod(i, n)
        a00 = alpha[idx(y0, h)][:, idx(x0, w)]
        a01 = alpha[idx(y0, h)][:, idx(x0 + 1, w)]
        a10 = alpha[idx(y0 + 1, h)][:, idx(x0, w)]
        a11 = alpha[idx(y0 + 1, h)][:, idx(x0 + 1, w)]
        fx2, fy2 = fx[None, :], fy[:, None]
        filtered = (a00 * (1 - fx2) + a01 * fx2) * (1 - fy2) + (a10 * (1 - fx2) + a11 * fx2) * fy2
        present = (filtered >= cutoff).astype(np.float64)
        rgb = np.repeat(present[..., None], 3, axis=2)
        return {"type": "bitmap", "filename": self.write(rgb, "mask"), "raw": True, "filter_type": "nearest", "wrap_mode": mode}


def texture_uvs(doc, binary, prim, info):
    """The primitive's texture coordinates for textureInfo `info` (its texCoord set), with
    KHR_texture_transform applied as glTF's sample model reads it (translation x rotation x
    scale, rotation counter-clockwise in UV space)."""
    transform = info.get("extensions", {}).get("KHR_texture_transform", {})
    set_index = transform.get("texCoord", info.get("texCoord", 0))
    key = f"TEXCOORD_{set_index}"
    if key not in prim["attributes"]:
        sys.exit(f"reference: a texture reads {key}, which the primitive lacks")
    uv = accessor_array(doc, binary, prim["attributes"][key]).astype(np.float64)
    if transform:
        ox, oy = transform.get("offset", [0.0, 0.0])
        r = transform.get("rotation", 0.0)
        sx, sy = transform.get("scale", [1.0, 1.0])
        c, s_ = math.cos(r), math.sin(r)
        u = uv[:, 0] * sx
        v = uv[:, 1] * sy
        uv = np.stack([c * u + s_ * v + ox, -s_ * u + c * v + oy], axis=1)
    return uv


def material_of(doc, index, textures=None):
    """The SCENES.md material table, in its order of precedence, as a Mitsuba BSDF dict, with
    the textureInfo objects whose coordinates the mesh must carry (`uv_info`)."""
    if index is None:
        return {"bsdf": {"type": "diffuse", "reflectance": rgb([0.8] * 3)}, "emission": [0.0] * 3, "two_sided": False, "uv_info": None}
    m = doc["materials"][index]
    ext = m.get("extensions", {})
    pbr = m.get("pbrMetallicRoughness", {})
    base_factor = pbr.get("baseColorFactor", [1, 1, 1, 1])
    base = base_factor[:3]
    strength = ext.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
    emission = [c * strength for c in m.get("emissiveFactor", [0, 0, 0])]
    metallic, roughness = pbr.get("metallicFactor", 1.0), pbr.get("roughnessFactor", 1.0)
    ior = ext.get("KHR_materials_ior", {}).get("ior", 1.5)
    two_sided = m.get("doubleSided", False)
    base_tex = pbr.get("baseColorTexture")
    emissive_tex = m.get("emissiveTexture") if max(emission) > 0 else None
    uv_info = base_tex or emissive_tex
    if base_tex and emissive_tex and json.dumps([base_tex.get("texCoord", 0), base_tex.get("extensions")]) != json.dumps([emissive_tex.get("texCoord", 0), emissive_tex.get("extensions")]):
        sys.exit(f"reference: materials[{index}]'s base-colour and emissive textures use different coordinates")
    reflectance = textures.colour(base_tex, base) if (base_tex and textures) else rgb(base)
    emitted = textures.colour(emissive_tex, emission) if (emissive_tex and textures) else rgb(emission)
    mode = m.get("alphaMode", "OPAQUE")
    cutoff = 0.5 if mode == "BLEND" else m.get("alphaCutoff", 0.5)
    opacity = None
    if mode in ("MASK", "BLEND"):
        if base_tex and textures:
            opacity = textures.opacity(base_tex, base_factor[3], cutoff)
        elif base_factor[3] < cutoff:
            opacity = rgb([0.0] * 3)
    out = {"emission": emission, "emitted": emitted, "two_sided": two_sided, "uv_info": uv_info, "opacity": opacity}
    if "KHR_materials_diffuse_transmission" in ext:
        d = ext["KHR_materials_diffuse_transmission"]
        t = d.get("diffuseTransmissionFactor", 0.0)
        c = d.get("diffuseTransmissionColorFactor", [1.0, 1.0, 1.0])
        if base_tex:
            sys.exit(f"reference: materials[{index}] is translucent and textured, which the script's BSDF does not read")
        name = register_diffuse_transmission(index, [b * (1 - t) for b in base], [k * t for k in c])
        return {**out, "bsdf": {"type": name}, "two_sided": False}
    if ext.get("KHR_materials_transmission", {}).get("transmissionFactor", 0.0) > 0.0:
        thick = ext.get("KHR_materials_volume", {}).get("thicknessFactor", 0.0)
        kind = "dielectric" if thick > 0 else "thindielectric"
        # Two-faced by nature: Mitsuba's dielectrics are.
        return {**out, "bsdf": {"type": kind, "int_ior": ior, "ext_ior": 1.0}, "two_sided": False}
    if metallic >= 1.0 and roughness == 0.0:
        bsdf = {"type": "conductor", "material": "none", "specular_reflectance": reflectance}
    elif metallic >= 1.0 and roughness < 0.5:
        bsdf = {"type": "roughconductor", "material": "none", "distribution": "ggx", "alpha": roughness * roughness, "specular_reflectance": reflectance}
    else:
        bsdf = {"type": "diffuse", "reflectance": reflectance}
    return {**out, "bsdf": bsdf}


def register_diffuse_transmission(index, reflect, transmit):
    """Mitsuba 3 has no diffuse transmission BSDF, so this script defines one in Python (traced
    by Dr.Jit like a built-in): Lambertian reflection `reflect` on the side light arrives from,
    Lambertian transmission `transmit` to the other side, both faces alike, exactly SCENES.md's
    `KHR_materials_diffuse_transmission` meaning. Sampled by choosing reflection or transmission
    in proportion to their mean albedos, then a cosine lobe."""
    import drjit as dr
    import mitsuba as mi

    class DiffuseTransmission(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.r, self.t = mi.Color3f(reflect), mi.Color3f(transmit)
            total = sum(reflect) + sum(transmit)
            self.pr = sum(reflect) / total if total > 0 else 0.5
            refl = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            tran = mi.BSDFFlags.DiffuseTransmission | mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            self.m_components = [refl, tran]
            self.m_flags = refl | tran

        def sample(self, ctx, si, sample1, sample2, active):
            side = dr.select(mi.Frame3f.cos_theta(si.wi) >= 0, 1.0, -1.0)
            reflect_ = sample1 < self.pr
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            wo = mi.Vector3f(wo.x, wo.y, dr.abs(wo.z) * side * dr.select(reflect_, 1.0, -1.0))
            bs = mi.BSDFSample3f()
            bs.wo = wo
            bs.pdf = dr.select(reflect_, self.pr, 1.0 - self.pr) * dr.abs(wo.z) / dr.pi
            bs.eta = 1.0
            bs.sampled_type = dr.select(reflect_, mi.UInt32(+mi.BSDFFlags.DiffuseReflection), mi.UInt32(+mi.BSDFFlags.DiffuseTransmission))
            bs.sampled_component = dr.select(reflect_, mi.UInt32(0), mi.UInt32(1))
            value = dr.select(reflect_, self.r / max(self.pr, 1e-12), self.t / max(1.0 - self.pr, 1e-12))
            return (bs, dr.select(active & (bs.pdf > 0), value, 0.0))

        def eval(self, ctx, si, wo, active):
            same = mi.Frame3f.cos_theta(si.wi) * mi.Frame3f.cos_theta(wo) > 0
            return dr.select(active, dr.select(same, self.r, self.t) * dr.abs(mi.Frame3f.cos_theta(wo)) / dr.pi, 0.0)

        def pdf(self, ctx, si, wo, active):
            same = mi.Frame3f.cos_theta(si.wi) * mi.Frame3f.cos_theta(wo) > 0
            return dr.select(active, dr.select(same, self.pr, 1.0 - self.pr) * dr.abs(mi.Frame3f.cos_theta(wo)) / dr.pi, 0.0)

        def eval_pdf(self, ctx, si, wo, active):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def to_string(self):
            return f"DiffuseTransmission[reflect={reflect}, transmit={transmit}]"

    name = f"radray_diffuse_transmission_{index}"
    mi.register_bsdf(name, lambda props: DiffuseTransmission(props))
    return name


def core_bsdf(bsdf):
    """The BSDF inside a shape's `mask` and `twosided` wrappers."""
    while bsdf["type"] in ("mask", "twosided"):
        bsdf = bsdf["bsdf"]
    return bsdf


def with_mask_of(bsdf, replacement):
    """`replacement` with `bsdf`'s alpha mask, if it has one (holes stay holes)."""
    if bsdf["type"] == "mask":
        return {"type": "mask", "opacity": bsdf["opacity"], "bsdf": replacement}
    return replacement


def rgb(v):
    return {"type": "rgb", "value": list(v)}


def spot_falloff_texture(inner, outer, workdir, name, size=2048):
    """glTF's spot falloff a^2 as the texture Mitsuba's `spot` projects over its cone: texel
    (u, v) looks along the direction whose tangent from the axis is (2u - 1, 2v - 1) times
    tan(outer), as Mitsuba's spot maps it (radially symmetric, so its axes' orientation does not
    matter). Written as a single-channel-per-RGB EXR, linear."""
    import mitsuba as mi
    t = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    x, y = np.meshgrid(t, t)
    tan = np.hypot(x, y) * math.tan(outer)
    c = 1.0 / np.sqrt(1.0 + tan * tan)
    a = np.clip((c - math.cos(outer)) / max(0.001, math.cos(inner) - math.cos(outer)), 0.0, 1.0)
    img = np.repeat((a * a)[..., None], 3, axis=2).astype(np.float32)
    path = os.path.join(workdir, name + "_falloff.exr")
    mi.Bitmap(img, pixel_format=mi.Bitmap.PixelFormat.RGB).write(path)
    return path


def light_dict(doc, index, world, workdir):
    """A KHR_lights_punctual light placed by `world`, as a Mitsuba emitter (SCENES.md units)."""
    import mitsuba as mi
    light = doc["extensions"]["KHR_lights_punctual"]["lights"][index]
    if "range" in light:
        sys.exit(f"reference: light {index} has a range, which Mitsuba's emitters cannot reproduce")
    colour = [c * light.get("intensity", 1.0) for c in light.get("color", [1.0, 1.0, 1.0])]
    origin = world[:3, 3]
    axis = -world[:3, 2] / np.linalg.norm(world[:3, 2])
    kind = light["type"]
    if kind == "point":
        return {"type": "point", "position": origin.tolist(), "intensity": rgb(colour)}
    if kind == "directional":
        return {"type": "directional", "direction": axis.tolist(), "irradiance": rgb(colour)}
    spot = light.get("spot", {})
    inner, outer = spot.get("innerConeAngle", 0.0), spot.get("outerConeAngle", math.pi / 4)
    up = [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0]
    return {
        "type": "spot",
        "to_world": mi.ScalarTransform4f().look_at(origin=origin.tolist(), target=(origin + axis).tolist(), up=up),
        "intensity": rgb(colour),
        "cutoff_angle": math.degrees(outer),
        # Mitsuba's own linear transition, from beam_width to the cutoff, shrunk to nothing:
        # the texture carries glTF's falloff.
        "beam_width": math.degrees(outer) * (1.0 - 1e-6),
        "texture": {"type": "bitmap", "filename": spot_falloff_texture(inner, outer, workdir, f"light{index}"), "raw": True, "filter_type": "bilinear", "wrap_mode": "clamp"},
    }


# The point light's sphere and the sun's disk, when a mask makes them area lights: small enough
# that the light they give differs from the delta light's by well under the references' noise
# (a sphere of radius r at distance d from a wall: about (r/d)^2, 1e-4 at 2 cm).
POINT_RADIUS = 2e-4
SUN_HALF_ANGLE = math.radians(0.05)


def for_path_tracer(scene):
    """`scene` as the path tracer renders it: its own if it has no alpha mask, else a copy with
    its point lights and suns replaced by a tiny emitting sphere and a far emitting
    disk of the same intensity and irradiance. Mitsuba's shadow rays do not pass through a `mask`
    BSDF: its path tracer's next-event estimate of a point light or a sun behind a cut-out is 0
    (measured: a sun over a mask of opacity 0 lights the floor below 0.159 without the mask, 0.0
    with it, while the ptracer gives 0.151). A path that passes the hole by BSDF sampling and meets
    an area light counts in full (the null vertex is a delta one, so its MIS weight is 1), so area
    lights are right through masks; delta lights can only be met that way as area lights. A spot
    has no area form here: its light through a mask reaches only the particle tracer's pixels,
    and the script says so. The particle tracer keeps the delta lights: it carries them through
    masks, and would waste nearly every particle of a far disk."""
    if not any(isinstance(v, dict) and v.get("bsdf", {}).get("type") == "mask" for v in scene.values()):
        return scene
    scene = dict(scene)
    meshes = [ply_positions(v["filename"]) for v in scene.values() if isinstance(v, dict) and v.get("type") == "ply"]
    lo, hi = np.min([m.min(axis=0) for m in meshes], axis=0), np.max([m.max(axis=0) for m in meshes], axis=0)
    lights = [k for k, v in scene.items() if isinstance(v, dict) and v.get("type") in ("point", "directional", "spot")]
    black = {"type": "diffuse", "reflectance": rgb([0.0] * 3)}
    centre, radius = (lo + hi) / 2.0, max(float(np.linalg.norm(hi - lo)) / 2.0, 1.0)
    for name in lights:
        light = scene[name]
        if light["type"] == "point":
            intensity = np.array(light["intensity"]["value"])
            scene[name] = {"type": "sphere", "center": light["position"], "radius": POINT_RADIUS, "bsdf": black,
                           "emitter": {"type": "area", "radiance": rgb(intensity / (math.pi * POINT_RADIUS ** 2))}}
        elif light["type"] == "directional":
            import mitsuba as mi
            axis = np.array(light["direction"], dtype=np.float64)
            axis /= np.linalg.norm(axis)
            distance = 1e3 * radius
            where = centre - axis * distance
            up = [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0]
            irradiance = np.array(light["irradiance"]["value"])
            # A disk of half-angle a seen face on gives E = L pi sin^2 a.
            size = distance * math.tan(SUN_HALF_ANGLE)
            scene[name] = {"type": "disk", "bsdf": black,
                           "to_world": mi.ScalarTransform4f().look_at(origin=where.tolist(), target=centre.tolist(), up=up) @ mi.ScalarTransform4f().scale([size, size, 1.0]),
                           "emitter": {"type": "area", "radiance": rgb(irradiance / (math.pi * math.sin(SUN_HALF_ANGLE) ** 2))}}
        else:
            print(f"reference: {name} is a spot light and the scene has an alpha mask: the path tracer does not carry its light through the mask's holes (the particle tracer's pixels do)", file=sys.stderr)
    return scene


def ply_positions(path):
    """The vertex positions of a PLY file written by `write_ply`."""
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().split("\n")
    count = int(next(line.split()[2] for line in header if line.startswith("element vertex")))
    columns = sum(1 for line in header if line.startswith("property float"))
    return np.frombuffer(data, dtype="<f4", count=count * columns, offset=end).reshape(count, columns)[:, :3].astype(np.float64)


def build_scene_dict(doc, binary, workdir, width, height, max_depth=-1, camera_name=None):
    import mitsuba as mi
    scene = {"type": "scene"}
    textures = Textures(doc, binary, workdir)
    placed = []
    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        walk(doc, root, np.eye(4), placed)
    camera = None
    for node_index, world in placed:
        node = doc["nodes"][node_index]
        if "camera" in node and camera is None and camera_name in (None, node.get("name")):
            camera = (doc["cameras"][node["camera"]], world)
        light = node.get("extensions", {}).get("KHR_lights_punctual", {}).get("light")
        if light is not None:
            scene[f"light{node_index}"] = light_dict(doc, light, world, workdir)
        if "mesh" not in node:
            continue
        for p_index, prim in enumerate(doc["meshes"][node["mesh"]]["primitives"]):
            pos = accessor_array(doc, binary, prim["attributes"]["POSITION"]).astype(np.float64)
            pos = (world[:3, :3] @ pos.T).T + world[:3, 3]
            if "indices" in prim:
                idx = accessor_array(doc, binary, prim["indices"]).astype(np.int64).reshape(-1, 3)
            else:
                idx = np.arange(len(pos)).reshape(-1, 3)
            if np.linalg.det(world[:3, :3]) < 0:
                idx = idx[:, ::-1]
            name = f"n{node_index}_p{p_index}"
            ply = os.path.join(workdir, name + ".ply")
            mat = material_of(doc, prim.get("material"), textures)
            if "COLOR_0" in prim["attributes"]:
                sys.exit(f"reference: meshes[{node['mesh']}].primitives[{p_index}] has COLOR_0, which this script does not read")
            # SCENES.md: a NORMAL shades specular surfaces (diffuse ones are shaded flat, as
            # radray's pass one sees them).
            normals = None
            if "NORMAL" in prim["attributes"] and mat["bsdf"]["type"] in ("dielectric", "thindielectric", "conductor", "roughconductor"):
                normals = accessor_array(doc, binary, prim["attributes"]["NORMAL"]).astype(np.float64)
                normals = (np.linalg.inv(world[:3, :3]).T @ normals.T).T
                normals /= np.linalg.norm(normals, axis=1, keepdims=True)
            uvs = texture_uvs(doc, binary, prim, mat["uv_info"]) if mat["uv_info"] else None
            write_ply(ply, pos, idx, normals, uvs)
            bsdf = mat["bsdf"]
            if mat["two_sided"]:
                bsdf = {"type": "twosided", "bsdf": bsdf}
            if mat["opacity"] is not None:
                bsdf = {"type": "mask", "opacity": mat["opacity"], "bsdf": bsdf}
            shape = {"type": "ply", "filename": ply, "face_normals": normals is None, "bsdf": bsdf}
            if max(mat["emission"]) > 0:
                shape["emitter"] = {"type": "area", "radiance": mat["emitted"]}
            scene[name] = shape
    if camera is None:
        sys.exit(f"reference: the scene has no camera named '{camera_name}'" if camera_name else "reference: the scene has no camera")
    cam, world = camera
    origin = world[:3, 3]
    forward = -world[:3, 2]
    up = world[:3, 1]
    persp = cam["perspective"]
    scene["sensor"] = {
        "type": "perspective",
        "fov_axis": "y",
        "fov": math.degrees(persp["yfov"]),
        "near_clip": 1e-3,
        "to_world": mi.ScalarTransform4f().look_at(origin=origin.tolist(), target=(origin + forward).tolist(), up=up.tolist()),
        "film": {"type": "hdrfilm", "width": width, "height": height, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        "sampler": {"type": "independent"},
    }
    scene["integrator"] = {"type": "path", "max_depth": max_depth}
    return scene


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("output")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--spp", type=int, default=4096)
    ap.add_argument("--passes", type=int, default=1, help="render in this many passes of spp/passes samples (bounds memory)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--camera", help="the camera node to render, by name (default: the first camera found, as radray does)")
    ap.add_argument("--time", type=float, help="pose the animated nodes (the camera of a walk) at this time in seconds; radray's frame k at --fps F is at k / F")
    ap.add_argument("--max-depth", type=int, default=-1, help="path length cap (-1 unbounded; 2 gives emitters and direct light only, to study the two separately)")
    ap.add_argument("--curve", help="instead: write CSV of error against time at --curve-spp sample counts, measured against OUTPUT (an existing reference)")
    ap.add_argument("--curve-spp", default="1,4,16,64,256,1024")
    ap.add_argument("--measure", help="with --curve: also measure this EXR (radray's render of the view) against OUTPUT, the same way, as the row spp 0")
    ap.add_argument("--ptracer-spp", type=int, default=0, help="also trace this many particles a pixel from the emitters (Mitsuba's ptracer) and take them for the pixels whose every camera sample first meets a non-specular surface: a caustic seen on a diffuse surface converges there without the path tracer's fireflies")
    ap.add_argument("--path-image", help="with --ptracer-spp: take the path-traced pixels from this earlier render of the same scene (its JSON beside it) instead of tracing them again")
    args = ap.parse_args()

    if args.variant.startswith("llvm") and "DRJIT_LIBLLVM_PATH" not in os.environ:
        for cand in ("/usr/lib/llvm-19/lib/libLLVM.so", "/usr/lib/llvm-19/lib/libLLVM-19.so", "/usr/lib/x86_64-linux-gnu/libLLVM-19.so.1", "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"):
            if os.path.exists(cand):
                os.environ["DRJIT_LIBLLVM_PATH"] = cand
                break
    import mitsuba as mi
    mi.set_variant(args.variant)

    doc, binary = read_glb(args.scene)
    if args.time is not None:
        pose_at(doc, binary, args.time)
    if args.curve:
        return error_curve(args, doc, binary)
    ptracer = None
    with tempfile.TemporaryDirectory() as workdir:
        scene_dict = build_scene_dict(doc, binary, workdir, args.width, args.height, args.max_depth, args.camera)
        per_pass = args.spp // args.passes
        start = time.time()
        if args.path_image:
            image, elapsed, noise, spp = reuse_path_image(mi, args.path_image)
            per_pass, args.passes = spp, 1
        else:
            image, halves = render_passes(mi, mi.load_dict(for_path_tracer(scene_dict)), per_pass, args.passes, args.seed, "path")
            elapsed = time.time() - start
            # The noise of the average on 4x4 blocks: half the relative difference of its two
            # independent halves (even and odd passes), directly seen emitters left out as the
            # tests do.
            noise = None
            if args.passes >= 2 and args.passes % 2 == 0:
                noise = relative_rmse(halves[0], halves[1]) / 2.0
        if args.ptracer_spp > 0:
            t = time.time()
            image, ptracer = with_particles(mi, scene_dict, image, args)
            ptracer["seconds"] = round(time.time() - t, 2)
    image = image.astype(np.float32)
    tmp = args.output + ".tmp.exr"
    mi.Bitmap(image, pixel_format=mi.Bitmap.PixelFormat.RGB).write(tmp)
    os.replace(tmp, args.output)
    meta = {
        "scene": os.path.basename(args.scene),
        "camera": args.camera,
        "time": args.time,
        "renderer": "Mitsuba " + mi.__version__,
        "variant": args.variant,
        "integrator": f"path, max_depth {args.max_depth} (Russian roulette from depth 5)",
        "pixel_filter": "box",
        "width": args.width,
        "height": args.height,
        "spp": per_pass * args.passes,
        "seconds": round(elapsed, 2),
        "cpu_count": os.cpu_count(),
        "mean_rgb": [float(c) for c in image.reshape(-1, 3).mean(axis=0)],
        "noise_4x4_relative_rmse": None if noise is None else round(float(noise), 5),
    }
    if args.path_image:
        meta["path_image"] = os.path.basename(args.path_image)
    if ptracer is not None:
        meta["ptracer"] = ptracer
    with open(os.path.splitext(args.output)[0] + ".json", "w") as f:
        json.dump(meta, f, indent=2)
    print(json.dumps(meta))


def render_passes(mi, scene, per_pass, passes, seed, what):
    """`passes` renders of `per_pass` samples: their mean and the means of the even and odd ones."""
    start = time.time()
    accum, halves = None, [None, None]
    for p in range(passes):
        img = np.array(mi.render(scene, spp=per_pass, seed=seed * 1000 + p), dtype=np.float64)
        accum = img if accum is None else accum + img
        halves[p % 2] = img if halves[p % 2] is None else halves[p % 2] + img
        print(f"{what} pass {p + 1}/{passes}: {time.time() - start:.0f} s", flush=True)
    halves = [h / max(passes // 2, 1) if h is not None else None for h in halves]
    return accum / passes, halves


def reuse_path_image(mi, path):
    """An earlier path-traced render: its pixels, seconds, noise and sample count (its JSON)."""
    meta = json.load(open(os.path.splitext(path)[0] + ".json"))
    image = np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]
    return image, meta["seconds"], meta.get("noise_4x4_relative_rmse"), meta["spp"]


def reversed_ply(mi, path):
    """The faces of the PLY mesh at `path`, each with its own vertices, wound the other way and
    moved 1e-5 of the mesh's size (at least 1e-6 m) behind its front: a copy whose front is
    the original's back. Written beside it; returns its path."""
    params = mi.traverse(mi.load_dict({"type": "ply", "filename": path, "face_normals": True}))
    positions = np.array(params["vertex_positions"], dtype=np.float64).reshape(-1, 3)
    faces = np.array(params["faces"], dtype=np.int64).reshape(-1, 3)
    corners = positions[faces]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
    offset = max(1e-5 * float(np.linalg.norm(positions.max(axis=0) - positions.min(axis=0))), 1e-6)
    moved = corners[:, [0, 2, 1]] - offset * normals[:, None, :]
    out = os.path.splitext(path)[0] + ".back.ply"
    write_ply(out, moved.reshape(-1, 3), np.arange(3 * len(faces)).reshape(-1, 3))
    return out


def specular_pixels(mi, scene_dict, seed=0):
    """The pixels that see a mirror, glass, metal or a surface with an alpha mask anywhere in
    them (directly or through one another): a render in which those surfaces emit 1 from both
    sides and nothing else emits or reflects, 256 samples a pixel, is not zero there."""
    specular = ("dielectric", "thindielectric", "conductor", "roughconductor")
    mask_dict = {"type": "scene", "sensor": scene_dict["sensor"], "integrator": {"type": "path", "max_depth": 1}}
    black = {"type": "diffuse", "reflectance": rgb([0.0] * 3)}
    for name, shape in scene_dict.items():
        if not isinstance(shape, dict) or shape.get("type") != "ply":
            continue
        inner = core_bsdf(shape["bsdf"])
        masked = {k: v for k, v in shape.items() if k not in ("bsdf", "emitter")}
        masked["bsdf"] = with_mask_of(shape["bsdf"], black)
        # A surface with an alpha mask counts as well, holes and all: a camera path through a
        # hole passes a null vertex, and the ptracer's connections to the camera (shadow rays)
        # stop at a mask, so what lies behind it would take the particle tracer's black.
        cut_out = shape["bsdf"]["type"] == "mask"
        if inner["type"] in specular or cut_out:
            masked["bsdf"] = black
            masked["emitter"] = {"type": "area", "radiance": rgb([1.0] * 3)}
            # Mitsuba's area lights emit from their front only: a specular surface seen from
            # behind (a pane's or a curved screen's back) must count too, so its faces emit
            # again, reversed, a hair behind it (the front is met first from the front).
            mask_dict[name + "_back"] = {"type": "ply", "filename": reversed_ply(mi, shape["filename"]), "face_normals": True, "bsdf": black, "emitter": {"type": "area", "radiance": rgb([1.0] * 3)}}
        mask_dict[name] = masked
    coverage = np.array(mi.render(mi.load_dict(mask_dict), spp=256, seed=seed), dtype=np.float64).max(axis=2)
    return coverage > 0.0


def with_particles(mi, scene_dict, image, args):
    """Replaces the pixels of `image` whose every camera sample first meets a non-specular
    surface by Mitsuba's particle tracer's (`ptracer`: light paths from the emitters, each
    vertex connected to the camera). For those pixels it estimates the same light as the path
    tracer, caustics included, but finds a caustic by following the light into it rather than
    by a camera path's chance hit on a small lamp through the glass, so it carries no fireflies.
    Pixels that see a mirror, glass, metal or a surface with an alpha mask anywhere in them keep
    the path tracer's value (a particle cannot reach the camera through a specular surface, nor
    through a mask's hole: Mitsuba's shadow rays stop at a mask). Which pixels: a render in which
    those surfaces emit 1 from both sides and nothing else emits or reflects, 256 samples a pixel,
    is exactly zero."""
    diffuse_first = ~specular_pixels(mi, scene_dict, args.seed)
    particles = dict(scene_dict)
    particles["integrator"] = {"type": "ptracer", "max_depth": args.max_depth}
    passes = max(2, args.passes)
    traced, halves = render_passes(mi, mi.load_dict(particles), args.ptracer_spp // passes, passes, args.seed + 7, "ptracer")
    out = image.copy()
    out[diffuse_first] = traced[diffuse_first]
    noise = relative_rmse(halves[0], halves[1]) / 2.0
    meta = {"spp": args.ptracer_spp // passes * passes, "pixels": int(diffuse_first.sum()), "noise_4x4_relative_rmse": round(float(noise), 5), "mean_rgb_where_taken": [float(c) for c in traced[diffuse_first].mean(axis=0)], "path_mean_rgb_where_taken": [float(c) for c in image[diffuse_first].mean(axis=0)]}
    return out, meta


def relative_rmse(test, reference, threshold=2.0, block=4, exclude=None):  # block=1: per pixel
    """radray's metric: RMSE over the reference's mean on block x block averages, leaving out
    blocks with a pixel in `exclude` (the pixels that show an emitter, by geometry: see
    `emitter_mask`), or where it is not given, near (3x3) a reference value above `threshold`
    (directly seen emitters, as radray_image::metrics::dim_mask does)."""
    if exclude is not None:
        near = exclude
    else:
        bright = reference.max(axis=2) > threshold
        near = np.zeros_like(bright)
        h, w = bright.shape
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                shifted = np.zeros_like(bright)
                shifted[max(0, -dy):h - max(0, dy), max(0, -dx):w - max(0, dx)] = bright[max(0, dy):h - max(0, -dy), max(0, dx):w - max(0, -dx)]
                near |= shifted
    h, w = near.shape
    bh, bw = h // block, w // block
    def blocks(a):
        return a[:bh * block, :bw * block].reshape(bh, block, bw, block, -1).mean(axis=(1, 3))
    keep = ~near[:bh * block, :bw * block].reshape(bh, block, bw, block).any(axis=(1, 3))
    t, r = blocks(test)[keep], blocks(reference)[keep]
    return float(np.sqrt(((t - r) ** 2).mean()) / r.mean())


def emitter_mask(mi, scene_dict, spp=256):
    """The pixels whose camera paths meet an emitter (and their 3x3 edge), directly or through mirrors, panes, glass
    and metals, as radray's tests leave them out (`Frame::emitter_seen`, by geometry): a render in
    which the emitters emit 1, the specular surfaces keep their BSDFs and the diffuse ones are
    black, lit anywhere. A sample's branch above 10% of it counts in radray; here any sample does
    (a mean cannot tell a weak branch from a partly covered pixel)."""
    specular = ("dielectric", "thindielectric", "conductor", "roughconductor")
    black = {"type": "diffuse", "reflectance": rgb([0.0] * 3)}
    masked = {"type": "scene", "sensor": scene_dict["sensor"], "integrator": {"type": "path", "max_depth": -1}}
    for name, shape in scene_dict.items():
        if not isinstance(shape, dict) or shape.get("type") != "ply":
            continue
        inner = core_bsdf(shape["bsdf"])
        m = {k: v for k, v in shape.items() if k not in ("bsdf", "emitter")}
        m["bsdf"] = shape["bsdf"] if inner["type"] in specular else with_mask_of(shape["bsdf"], black)
        if "emitter" in shape:
            m["emitter"] = {"type": "area", "radiance": rgb([1.0] * 3)}
        masked[name] = m
    seen = np.array(mi.render(mi.load_dict(masked), spp=spp, seed=1), dtype=np.float64).max(axis=2) > 0.1 / spp
    # And their edge (3x3), as radray's study leaves it out (radray_image::metrics::away_from).
    near = np.zeros_like(seen)
    h, w = seen.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near[max(0, -dy):h - max(0, dy), max(0, -dx):w - max(0, dx)] |= seen[max(0, dy):h - max(0, -dy), max(0, dx):w - max(0, -dx)]
    return near


def error_curve(args, doc, binary):
    import mitsuba as mi
    reference = np.array(mi.Bitmap(args.output), dtype=np.float64)[:, :, :3]
    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        scene_dict = build_scene_dict(doc, binary, workdir, reference.shape[1], reference.shape[0], camera_name=args.camera)
        exclude = emitter_mask(mi, scene_dict)
        scene = mi.load_dict(for_path_tracer(scene_dict))
        np.array(mi.render(scene, spp=1, seed=999))  # JIT warm-up, not timed
        if args.measure:
            test = np.array(mi.Bitmap(args.measure), dtype=np.float64)[:, :, :3]
            rows.append((0, 0.0, relative_rmse(test, reference, exclude=exclude), relative_rmse(test, reference, block=1, exclude=exclude)))
            print(f"{args.measure}: relative RMSE {rows[-1][2]:.4f} (per pixel {rows[-1][3]:.4f})", flush=True)
        for spp in [int(s) for s in args.curve_spp.split(",")]:
            start = time.time()
            img = np.array(mi.render(scene, spp=spp, seed=1000 + spp), dtype=np.float64)
            seconds = time.time() - start
            rows.append((spp, seconds, relative_rmse(img, reference, exclude=exclude), relative_rmse(img, reference, block=1, exclude=exclude)))
            print(f"spp {spp}: {seconds:.3f} s, relative RMSE {rows[-1][2]:.4f} (per pixel {rows[-1][3]:.4f})", flush=True)
    with open(args.curve, "w") as f:
        f.write("spp,seconds,relative_rmse,relative_rmse_pixel\n")
        for spp, seconds, err, err_px in rows:
            f.write(f"{spp},{seconds:.4f},{err:.5f},{err_px:.5f}\n")
    print(f"wrote {args.curve} ({args.variant}, {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
